// The checks every model written by export/ shares (fighter policies, trackers, commanders): its
// format, its kind, the arena it was trained on, the arena's names and rates. Policy, Tracker and
// Commander add their own signature checks on top. Keys and values: docs/policy_format.md.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "arena.h"
#include "onnx_model.h"

namespace aip {

constexpr const char* kPolicyFormatVersion = "1";  // aip/format_version (export/export_onnx.py FORMAT_VERSION)

// aip/kind: what the graph is. A model without the key is a fighter policy (older exports).
// fighter: raw state to ctrl; tracker: raw state and reference frames to ctrl; commander: raw
// state to the logits of clip-player commands (a commanded fighter's policy).
enum class ModelKind { kFighter, kTracker, kCommander };
const char* model_kind_name(ModelKind p_kind);

// The rates an accepted model runs at.
struct ModelRates {
  double policy_hz = 0;
  int decimation = 1;  // physics steps per policy step
};

// Empty string when p_model's metadata is of kind p_kind and matches p_contract (r_rates filled),
// otherwise the first mismatch in words (without the file name: the caller prefixes it).
std::string check_exported_metadata(const OnnxModel& p_model, ModelKind p_kind, const PolicyContract& p_contract,
                                    ModelRates* r_rates);

// Value of a metadata key, or "" when absent.
std::string metadata_value(const std::map<std::string, std::string>& p_metadata, const char* p_key);

// Runs p_model (inputs already written), times it into r_usec and copies output p_output into
// r_ctrl; false and r_error ("<p_what> '<path>' ...") on a failed run or a non-finite output.
bool run_for_ctrl(OnnxModel& p_model, int p_output, const char* p_what, double* r_usec, std::vector<double>* r_ctrl,
                  std::string* r_error);

// Whether a model trained as the role in metadata aip/fighter may drive fighter p_fighter (an
// export without the role drives any); false and r_error ("<p_what> refused for fighter ...").
bool fits_role(const std::map<std::string, std::string>& p_metadata, const std::string& p_what, const std::string& p_fighter,
               std::string* r_error);

// Splits "a b c" (custom text, metadata lists) into words, and joins them back.
std::vector<std::string> split_words(const std::string& p_text);
std::string join_words(const std::vector<std::string>& p_words);

}  // namespace aip
