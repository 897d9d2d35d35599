#include "commander.h"

#include <chrono>
#include <cmath>
#include <cstdlib>

#include "exported_model.h"
#include "tracker.h"

namespace aip {

std::unique_ptr<Commander> Commander::load(const std::string& p_path, const PolicyContract& p_contract, std::string* r_error) {
  std::unique_ptr<OnnxModel> model = OnnxModel::load(p_path, r_error);
  return model ? checked(std::move(model), p_contract, r_error) : nullptr;
}

std::unique_ptr<Commander> Commander::load_bytes(const std::string& p_name, const std::string& p_bytes,
                                                 const PolicyContract& p_contract, std::string* r_error) {
  std::unique_ptr<OnnxModel> model = OnnxModel::load_bytes(p_name, p_bytes, r_error);
  return model ? checked(std::move(model), p_contract, r_error) : nullptr;
}

std::unique_ptr<Commander> Commander::checked(std::unique_ptr<OnnxModel> p_model, const PolicyContract& p_contract,
                                              std::string* r_error) {
  std::unique_ptr<OnnxModel> model = std::move(p_model);
  const std::string path = model->path();
  std::string error;
  auto refuse = [&](const std::string& p_why) -> std::unique_ptr<Commander> {
    if (r_error) *r_error = "commander '" + path + "' refused: " + p_why;
    return nullptr;
  };
  ModelRates rates;
  error = check_exported_metadata(*model, ModelKind::kCommander, p_contract, &rates);
  if (!error.empty()) return refuse(error);
  const std::string commands_text = metadata_value(model->metadata(), "aip/commands");
  const std::vector<std::string> commands = split_words(commands_text);
  if (commands.size() < 2 || commands[0] != "keep")
    return refuse("metadata aip/commands is '" + commands_text.substr(0, 80) +
                  "', expected 'keep' (action 0) then at least one clip command, separated by spaces");
  const std::string steps_text = metadata_value(model->metadata(), "aip/decision_steps");
  char* end = nullptr;
  const long steps = std::strtol(steps_text.c_str(), &end, 10);
  if (end == steps_text.c_str() || *end != '\0' || steps < 1 || steps > kMaxDecisionSteps)
    return refuse("metadata aip/decision_steps is '" + steps_text.substr(0, 20) + "', expected a whole number from 1 to " +
                  std::to_string(kMaxDecisionSteps));
  const std::string commit_text = metadata_value(model->metadata(), "aip/commit_moves");
  if (!commit_text.empty() && commit_text != "0" && commit_text != "1")
    return refuse("metadata aip/commit_moves is '" + commit_text.substr(0, 20) + "', expected 0 or 1");

  // Signature: a fighter policy's raw state in, one logit per action out.
  const int64_t nq = p_contract.nq, nv = p_contract.nv, nb = p_contract.nbody, k = int64_t(commands.size());
  const std::vector<TensorSpec> inputs = {{"self_qpos", {1, nq}}, {"self_qvel", {1, nv}}, {"self_xpos", {1, nb, 3}},
                                          {"opp_qpos", {1, nq}},  {"opp_qvel", {1, nv}},  {"opp_xpos", {1, nb, 3}}};
  error = model->check_signature(inputs, {{"logits", {1, k}}});
  if (!error.empty()) {
    if (error.find("'logits'") != std::string::npos)
      error += " (one logit per aip/commands word: " + std::to_string(k) + ")";
    return refuse(error);
  }

  std::unique_ptr<Commander> commander(new Commander());
  for (int i = 0; i < 6; ++i) commander->in_[i] = model->input_index(inputs[size_t(i)].name);
  commander->out_ = model->output_index("logits");
  commander->commands_ = commands;
  commander->decision_steps_ = int(steps);
  commander->commit_moves_ = commit_text == "1";
  commander->policy_hz_ = rates.policy_hz;
  commander->decimation_ = rates.decimation;
  commander->model_ = std::move(model);
  return commander;
}

void Commander::set_sampling(bool p_on, uint64_t p_seed) {
  sampling_ = p_on;
  rng_.seed(p_seed);
}

std::string Commander::command_of(int p_action) const {
  if (p_action <= kKeep || p_action >= action_count()) return "";
  return commands_[size_t(p_action)];
}

const std::vector<float>& Commander::last_logits() const { return model_->output(out_); }

std::string Commander::role() const { return metadata_value(model_->metadata(), "aip/fighter"); }

bool Commander::fits(const std::string& p_fighter, std::string* r_error) const {
  return fits_role(model_->metadata(), "commander '" + path() + "'", p_fighter, r_error);
}

bool Commander::trained_with(const Tracker& p_tracker, std::string* r_why) const {
  const auto& mine = model_->metadata();
  const auto& theirs = p_tracker.metadata();
  const std::string run = metadata_value(mine, "aip/tracker_run_id"), iteration = metadata_value(mine, "aip/tracker_iteration");
  if (run.empty()) return true;  // exported without the tracker's provenance: nothing to compare
  const std::string have_run = metadata_value(theirs, "aip/run_id"), have_iteration = metadata_value(theirs, "aip/iteration");
  if (run == have_run && iteration == have_iteration) return true;
  if (r_why)
    *r_why = "commander '" + path() + "' was trained with tracker " + run + " iteration " + iteration + ", tracker '" +
             p_tracker.path() + "' is " + have_run + " iteration " + have_iteration;
  return false;
}

int Commander::decide(const RawState& p_self, const RawState& p_opponent, std::string* r_error) {
  const std::vector<float>* sources[6] = {&p_self.qpos, &p_self.qvel, &p_self.xpos,
                                          &p_opponent.qpos, &p_opponent.qvel, &p_opponent.xpos};
  for (int i = 0; i < 6; ++i) {
    std::vector<float>& buffer = model_->input(in_[i]);
    if (sources[i]->size() != buffer.size()) {
      if (r_error) *r_error = "commander input " + model_->inputs()[size_t(in_[i])].name + " got " + std::to_string(sources[i]->size()) + " values";
      return -1;
    }
    std::copy(sources[i]->begin(), sources[i]->end(), buffer.begin());
  }
  std::vector<double> logits;
  if (!run_for_ctrl(*model_, out_, "commander", &last_usec_, &logits, r_error)) return -1;
  int best = 0;
  for (int a = 1; a < int(logits.size()); ++a)
    if (logits[size_t(a)] > logits[size_t(best)]) best = a;
  if (!sampling_) return best;
  // softmax draw, shifted by the largest logit for range
  std::vector<double> weights(logits.size());
  for (size_t a = 0; a < logits.size(); ++a) weights[a] = std::exp(logits[a] - logits[size_t(best)]);
  std::discrete_distribution<int> draw(weights.begin(), weights.end());
  return draw(rng_);
}

}  // namespace aip
