#include "policy.h"

#include <chrono>
#include <cmath>
#include <utility>

namespace aip {

std::unique_ptr<Policy> Policy::load(const std::string& p_path, const PolicyContract& p_contract, std::string* r_error) {
  std::unique_ptr<OnnxModel> model = OnnxModel::load(p_path, r_error);
  return model ? checked(std::move(model), p_contract, r_error) : nullptr;
}

std::unique_ptr<Policy> Policy::load_bytes(const std::string& p_name, const std::string& p_bytes, const PolicyContract& p_contract,
                                        std::string* r_error) {
  std::unique_ptr<OnnxModel> model = OnnxModel::load_bytes(p_name, p_bytes, r_error);
  return model ? checked(std::move(model), p_contract, r_error) : nullptr;
}

std::unique_ptr<Policy> Policy::checked(std::unique_ptr<OnnxModel> p_model, const PolicyContract& p_contract, std::string* r_error) {
  std::unique_ptr<OnnxModel> model = std::move(p_model);
  std::string error;
  auto refuse = [&](const std::string& p_why) -> std::unique_ptr<Policy> {
    if (r_error) *r_error = "policy '" + model->path() + "' refused: " + p_why;
    return nullptr;
  };
  ModelRates rates;
  error = check_exported_metadata(*model, ModelKind::kFighter, p_contract, &rates);
  if (!error.empty()) return refuse(error);

  // Signature: raw state in, ctrl out.
  const int64_t nq = p_contract.nq, nv = p_contract.nv, nb = p_contract.nbody, nu = p_contract.nu;
  const std::vector<TensorSpec> inputs = {{"self_qpos", {1, nq}}, {"self_qvel", {1, nv}}, {"self_xpos", {1, nb, 3}},
                                          {"opp_qpos", {1, nq}},  {"opp_qvel", {1, nv}},  {"opp_xpos", {1, nb, 3}}};
  error = model->check_signature(inputs, {{"ctrl", {1, nu}}});
  if (!error.empty()) return refuse(error);

  std::unique_ptr<Policy> policy(new Policy());
  for (int i = 0; i < 6; ++i) policy->in_[i] = model->input_index(inputs[size_t(i)].name);
  policy->out_ = model->output_index("ctrl");
  policy->policy_hz_ = rates.policy_hz;
  policy->decimation_ = rates.decimation;
  policy->model_ = std::move(model);
  return policy;
}

std::string Policy::role() const { return metadata_value(model_->metadata(), "aip/fighter"); }

bool Policy::fits(const std::string& p_fighter, std::string* r_error) const {
  return fits_role(model_->metadata(), "policy '" + path() + "'", p_fighter, r_error);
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
  return run_for_ctrl(*model_, out_, "policy", &last_usec_, r_ctrl, r_error);
}

}  // namespace aip
