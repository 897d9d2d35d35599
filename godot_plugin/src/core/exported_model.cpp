#include "exported_model.h"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace aip {

const char* model_kind_name(ModelKind p_kind) {
  switch (p_kind) {
    case ModelKind::kFighter: return "fighter";
    case ModelKind::kTracker: return "tracker";
    case ModelKind::kCommander: return "commander";
  }
  return "?";
}

std::string metadata_value(const std::map<std::string, std::string>& p_metadata, const char* p_key) {
  auto it = p_metadata.find(p_key);
  return it == p_metadata.end() ? std::string() : it->second;
}

std::vector<std::string> split_words(const std::string& p_text) {
  std::istringstream in(p_text);
  std::vector<std::string> out;
  std::string w;
  while (in >> w) out.push_back(w);
  return out;
}

std::string join_words(const std::vector<std::string>& p_words) {
  std::string s;
  for (const std::string& w : p_words) s += (s.empty() ? "" : " ") + w;
  return s;
}

// Why a model of kind p_have cannot be loaded as p_want, in words.
static std::string wrong_kind(ModelKind p_have, bool p_key_present, ModelKind p_want) {
  if (p_have == ModelKind::kTracker)
    return "it is a tracker (aip/kind = tracker): load it as the fighter's tracker, not its policy";
  if (p_have == ModelKind::kCommander)
    return std::string("it is a commander (aip/kind = commander): load it as the policy of a fighter in commanded control mode, "
                       "not ") + (p_want == ModelKind::kTracker ? "its tracker" : "as a fighter policy");
  const std::string what = std::string("it is a fighter policy (") +
                           (p_key_present ? "aip/kind = fighter" : "no aip/kind, as in older exports") + ")";
  if (p_want == ModelKind::kCommander) return what + ": load it in policy control mode, not as a commander";
  return what + ": load it as the fighter's policy, not its " + model_kind_name(p_want);
}

std::string check_exported_metadata(const OnnxModel& p_model, ModelKind p_kind, const PolicyContract& p_contract,
                                    ModelRates* r_rates) {
  const auto& meta = p_model.metadata();
  auto get = [&](const char* p_key) { return metadata_value(meta, p_key); };

  // Format and kind first: a model of the other kind is told apart from a mismatched one.
  if (get("aip/format_version") != kPolicyFormatVersion)
    return "metadata aip/format_version is '" + get("aip/format_version") + "', expected '" + kPolicyFormatVersion +
           "' (not a model written by export/?)";
  const std::string kind = get("aip/kind");
  ModelKind have = ModelKind::kFighter;
  if (kind == "tracker") {
    have = ModelKind::kTracker;
  } else if (kind == "commander") {
    have = ModelKind::kCommander;
  } else if (!kind.empty() && kind != "fighter") {
    return "metadata aip/kind is '" + kind.substr(0, 40) + "', expected 'fighter', 'tracker' or 'commander'";
  }
  if (have != p_kind) return wrong_kind(have, !kind.empty(), p_kind);

  // The arena it was trained on, its names and rates.
  if (get("aip/arena_sha256") != p_contract.arena_sha256)
    return "it was trained on another arena model (aip/arena_sha256 " + get("aip/arena_sha256").substr(0, 12) + ", this arena " +
           p_contract.arena_sha256.substr(0, 12) + ")";
  const struct { const char* key; const std::vector<std::string>* want; } lists[] = {
      {"aip/bodies", &p_contract.bodies}, {"aip/joints", &p_contract.joints}, {"aip/actuators", &p_contract.actuators}};
  for (const auto& l : lists)
    if (split_words(get(l.key)) != *l.want)
      return std::string(l.key) + " is '" + get(l.key).substr(0, 80) + "', the arena has '" + join_words(*l.want).substr(0, 80) + "'";
  const double dt = std::atof(get("aip/sim_dt_s").c_str());
  if (std::fabs(dt - p_contract.timestep_s) > 1e-9)
    return "trained with a physics step of " + get("aip/sim_dt_s") + " s, the arena steps " + std::to_string(p_contract.timestep_s) + " s";
  const double hz = std::atof(get("aip/policy_hz").c_str());
  const double ratio = hz > 0 ? 1.0 / (dt * hz) : 0.0;
  if (hz <= 0 || std::fabs(ratio - std::round(ratio)) > 1e-6)
    return "aip/policy_hz '" + get("aip/policy_hz") + "' is not a whole fraction of the physics rate";
  r_rates->policy_hz = hz;
  r_rates->decimation = int(std::lround(ratio));
  return "";
}

bool run_for_ctrl(OnnxModel& p_model, int p_output, const char* p_what, double* r_usec, std::vector<double>* r_ctrl,
                  std::string* r_error) {
  const auto t0 = std::chrono::steady_clock::now();
  const bool ok = p_model.run(r_error);
  *r_usec = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  if (!ok) return false;
  const std::vector<float>& ctrl = p_model.output(p_output);
  r_ctrl->assign(ctrl.begin(), ctrl.end());
  for (double v : *r_ctrl)
    if (!std::isfinite(v)) {
      if (r_error) *r_error = std::string(p_what) + " '" + p_model.path() + "' returned a non-finite " + p_model.outputs()[size_t(p_output)].name;
      return false;
    }
  return true;
}

bool fits_role(const std::map<std::string, std::string>& p_metadata, const std::string& p_what, const std::string& p_fighter,
               std::string* r_error) {
  const std::string trained = metadata_value(p_metadata, "aip/fighter");
  if (trained.empty() || trained == p_fighter) return true;
  if (r_error)
    *r_error = p_what + " refused for fighter '" + p_fighter + "': it was trained as " + trained + " (aip/fighter = " + trained +
               "): give it to the " + trained + " fighter";
  return false;
}

}  // namespace aip
