#include "tracker.h"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <utility>

#include "exported_model.h"

namespace aip {

// "1 2 8" -> {1, 2, 8}; false unless every word is a whole number in [0, p_max].
static bool parse_offsets(const std::string& p_text, int p_max, std::vector<int>* r_offsets) {
  r_offsets->clear();
  for (const std::string& w : split_words(p_text)) {
    char* end = nullptr;
    const long v = std::strtol(w.c_str(), &end, 10);
    if (end == w.c_str() || *end != '\0' || v < 0 || v > p_max) return false;
    r_offsets->push_back(int(v));
  }
  return !r_offsets->empty();
}

std::unique_ptr<Tracker> Tracker::load(const std::string& p_path, const PolicyContract& p_contract, std::string* r_error) {
  std::unique_ptr<OnnxModel> model = OnnxModel::load(p_path, r_error);
  return model ? checked(std::move(model), p_contract, r_error) : nullptr;
}

std::unique_ptr<Tracker> Tracker::load_bytes(const std::string& p_name, const std::string& p_bytes, const PolicyContract& p_contract,
                                        std::string* r_error) {
  std::unique_ptr<OnnxModel> model = OnnxModel::load_bytes(p_name, p_bytes, r_error);
  return model ? checked(std::move(model), p_contract, r_error) : nullptr;
}

std::unique_ptr<Tracker> Tracker::checked(std::unique_ptr<OnnxModel> p_model, const PolicyContract& p_contract, std::string* r_error) {
  std::unique_ptr<OnnxModel> model = std::move(p_model);
  std::string error;
  auto refuse = [&](const std::string& p_why) -> std::unique_ptr<Tracker> {
    if (r_error) *r_error = "tracker '" + model->path() + "' refused: " + p_why;
    return nullptr;
  };
  ModelRates rates;
  error = check_exported_metadata(*model, ModelKind::kTracker, p_contract, &rates);
  if (!error.empty()) return refuse(error);
  const std::string offsets_text = metadata_value(model->metadata(), "aip/ref_offsets");
  std::vector<int> offsets;
  if (!parse_offsets(offsets_text, kMaxRefOffset, &offsets))
    return refuse("metadata aip/ref_offsets is '" + offsets_text.substr(0, 60) + "', expected policy steps ahead, whole numbers from 0 to " +
                  std::to_string(kMaxRefOffset) + " separated by spaces (e.g. '1 2 8')");

  // Signature: own raw state and R reference frames in, ctrl out.
  const int64_t nq = p_contract.nq, nv = p_contract.nv, nb = p_contract.nbody, nu = p_contract.nu;
  const int64_t frames = int64_t(offsets.size());
  const std::vector<TensorSpec> inputs = {
      {"self_qpos", {1, nq}}, {"self_qvel", {1, nv}}, {"self_xpos", {1, nb, 3}}, {"ref_qpos", {1, frames, nq}}};
  error = model->check_signature(inputs, {{"ctrl", {1, nu}}});
  if (!error.empty()) {
    if (error.find("'ref_qpos'") != std::string::npos)
      error += " (one frame of " + std::to_string(nq) + " per aip/ref_offsets entry: '" + offsets_text + "')";
    return refuse(error);
  }

  std::unique_ptr<Tracker> tracker(new Tracker());
  for (int i = 0; i < 4; ++i) tracker->in_[i] = model->input_index(inputs[size_t(i)].name);
  tracker->out_ = model->output_index("ctrl");
  tracker->ref_offsets_ = offsets;
  tracker->policy_hz_ = rates.policy_hz;
  tracker->decimation_ = rates.decimation;
  tracker->model_ = std::move(model);
  return tracker;
}

bool Tracker::act(const RawState& p_self, const std::vector<double>& p_ref_frames, std::vector<double>* r_ctrl, std::string* r_error) {
  const std::vector<float>* sources[3] = {&p_self.qpos, &p_self.qvel, &p_self.xpos};
  auto wrong_size = [&](int p_input, size_t p_got) {
    if (r_error) *r_error = "tracker input " + model_->inputs()[size_t(in_[p_input])].name + " got " + std::to_string(p_got) + " values";
    return false;
  };
  for (int i = 0; i < 3; ++i) {
    std::vector<float>& buffer = model_->input(in_[i]);
    if (sources[i]->size() != buffer.size()) return wrong_size(i, sources[i]->size());
    std::copy(sources[i]->begin(), sources[i]->end(), buffer.begin());
  }
  std::vector<float>& ref = model_->input(in_[3]);
  if (p_ref_frames.size() != ref.size()) return wrong_size(3, p_ref_frames.size());
  for (size_t i = 0; i < ref.size(); ++i) ref[i] = float(p_ref_frames[i]);
  return run_for_ctrl(*model_, out_, "tracker", &last_usec_, r_ctrl, r_error);
}

}  // namespace aip
