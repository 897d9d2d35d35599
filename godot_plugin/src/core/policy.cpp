#include "policy.h"

#include <chrono>
#include <cmath>
#include <sstream>

namespace aip {

std::vector<std::string> split_words(const std::string& p_text) {
  std::istringstream in(p_text);
  std::vector<std::string> out;
  std::string w;
  while (in >> w) out.push_back(w);
  return out;
}

static std::string join(const std::vector<std::string>& p_words) {
  std::string s;
  for (const std::string& w : p_words) s += (s.empty() ? "" : " ") + w;
  return s;
}

std::unique_ptr<Policy> Policy::load(const std::string& p_path, const PolicyContract& p_contract, std::string* r_error) {
  std::string error;
  std::unique_ptr<OnnxModel> model = OnnxModel::load(p_path, &error);
  auto refuse = [&](const std::string& p_why) -> std::unique_ptr<Policy> {
    if (r_error) *r_error = "policy '" + p_path + "' refused: " + p_why;
    return nullptr;
  };
  if (!model) {
    if (r_error) *r_error = error;
    return nullptr;
  }
  const auto& meta = model->metadata();
  auto get = [&](const char* p_key) -> std::string {
    auto it = meta.find(p_key);
    return it == meta.end() ? std::string() : it->second;
  };

  // Metadata: format, the arena it was trained on, names, rates.
  if (get("aip/format_version") != kPolicyFormatVersion)
    return refuse("metadata aip/format_version is '" + get("aip/format_version") + "', expected '" + kPolicyFormatVersion +
                  "' (not a policy written by export/export_onnx.py?)");
  if (get("aip/arena_sha256") != p_contract.arena_sha256)
    return refuse("it was trained on another arena model (aip/arena_sha256 " + get("aip/arena_sha256").substr(0, 12) +
                  ", this arena " + p_contract.arena_sha256.substr(0, 12) + ")");
  const struct { const char* key; const std::vector<std::string>* want; } lists[] = {
      {"aip/bodies", &p_contract.bodies}, {"aip/joints", &p_contract.joints}, {"aip/actuators", &p_contract.actuators}};
  for (const auto& l : lists)
    if (split_words(get(l.key)) != *l.want)
      return refuse(std::string(l.key) + " is '" + get(l.key).substr(0, 80) + "', the arena has '" + join(*l.want).substr(0, 80) + "'");
  const double dt = std::atof(get("aip/sim_dt_s").c_str());
  if (std::fabs(dt - p_contract.timestep_s) > 1e-9)
    return refuse("trained with a physics step of " + get("aip/sim_dt_s") + " s, the arena steps " + std::to_string(p_contract.timestep_s) + " s");
  const double hz = std::atof(get("aip/policy_hz").c_str());
  const double ratio = hz > 0 ? 1.0 / (dt * hz) : 0.0;
  if (hz <= 0 || std::fabs(ratio - std::round(ratio)) > 1e-6)
    return refuse("aip/policy_hz '" + get("aip/policy_hz") + "' is not a whole fraction of the physics rate");

  // Signature: raw state in, ctrl out.
  const int64_t nq = p_contract.nq, nv = p_contract.nv, nb = p_contract.nbody, nu = p_contract.nu;
  const std::vector<TensorSpec> inputs = {{"self_qpos", {1, nq}}, {"self_qvel", {1, nv}}, {"self_xpos", {1, nb, 3}},
                                          {"opp_qpos", {1, nq}},  {"opp_qvel", {1, nv}},  {"opp_xpos", {1, nb, 3}}};
  error = model->check_signature(inputs, {{"ctrl", {1, nu}}});
  if (!error.empty()) return refuse(error);

  std::unique_ptr<Policy> policy(new Policy());
  for (int i = 0; i < 6; ++i) policy->in_[i] = model->input_index(inputs[size_t(i)].name);
  policy->out_ = model->output_index("ctrl");
  policy->policy_hz_ = hz;
  policy->decimation_ = int(std::lround(ratio));
  policy->model_ = std::move(model);
  return policy;
}

std::string Policy::role() const {
  auto it = model_->metadata().find("aip/fighter");
  return it == model_->metadata().end() ? "" : it->second;
}

bool Policy::act(const RawState& p_self, const RawState& p_opponent, std::vector<double>* r_ctrl, std::string* r_error) {
  const std::vector<float>* sources[6] = {&p_self.qpos, &p_self.qvel, &p_self.xpos,
                                          &p_opponent.qpos, &p_opponent.qvel, &p_opponent.xpos};
  for (int i = 0; i < 6; ++i) {
    std::vector<float>& buffer = model_->input(in_[i]);
    if (sources[i]->size() != buffer.size()) {
      if (r_error) *r_error = "policy input " + model_->inputs()[size_t(in_[i])].name + " got " + std::to_string(sources[i]->size()) + " values";
      return false;
    }
    std::copy(sources[i]->begin(), sources[i]->end(), buffer.begin());
  }
  const auto t0 = std::chrono::steady_clock::now();
  const bool ok = model_->run(r_error);
  last_usec_ = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  if (!ok) return false;
  const std::vector<float>& ctrl = model_->output(out_);
  r_ctrl->assign(ctrl.begin(), ctrl.end());
  for (double v : *r_ctrl)
    if (!std::isfinite(v)) {
      if (r_error) *r_error = "policy '" + path() + "' returned a non-finite ctrl";
      return false;
    }
  return true;
}

}  // namespace aip
