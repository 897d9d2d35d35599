// An exported commander: the policy of a commanded fighter (the trainer's env.fighter_drive =
// "commanded", aip.commanded_fighters). An ONNX graph from the raw state of the fighter and its
// opponent (a fighter policy's six inputs) to the logits of its K actions; every
// decision_steps() policy steps the arena issues the chosen action's command to the fighter's
// clip player (Puppet), whose clips its Tracker then follows (ControlMode::kCommanded).
//
// Output logits [1, K]. Action 0 issues no new command; action k issues command_of(k), the word k
// of metadata aip/commands (word 0 is "keep"). Metadata: a fighter policy's keys with aip/kind =
// commander, aip/commands, aip/decision_steps, aip/commit_moves (optional) and the tracker it was trained with
// (aip/tracker_run_id, aip/tracker_iteration, aip/tracker_sha256). docs/policy_format.md.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "arena.h"
#include "onnx_model.h"

namespace aip {

class Tracker;

class Commander {
 public:
  static constexpr int kKeep = 0;              // the action that issues no new command
  static constexpr int kMaxDecisionSteps = 300;  // 10 s at 30 Hz

  // Loads p_path and checks it against p_contract; null with the reason otherwise.
  static std::unique_ptr<Commander> load(const std::string& p_path, const PolicyContract& p_contract, std::string* r_error);
  // The same from the file's bytes (p_name names it in errors): what the Godot glue reads
  // through its file API, so that res:// works from a .pck.
  static std::unique_ptr<Commander> load_bytes(const std::string& p_name, const std::string& p_bytes,
                                               const PolicyContract& p_contract, std::string* r_error);

  // The action for one fighter from its state and its opponent's: the argmax of the logits (the
  // first of equal maxima, as the trainer's deterministic action), or a draw from their softmax
  // when sampling is on. -1 and r_error on a failed run or non-finite logits.
  int decide(const RawState& p_self, const RawState& p_opponent, std::string* r_error);
  // Draw actions from the softmax with this seed instead of taking the argmax (p_on false: argmax).
  void set_sampling(bool p_on, uint64_t p_seed);
  bool sampling() const { return sampling_; }

  int action_count() const { return int(commands_.size()); }
  // The clip-player command of action p_action ("" for kKeep or out of range).
  std::string command_of(int p_action) const;
  // Every command it may issue (aip/commands without "keep").
  std::vector<std::string> commands() const { return {commands_.begin() + 1, commands_.end()}; }
  int decision_steps() const { return decision_steps_; }
  // Whether it decides only while its clip player plays the looping guard (metadata
  // aip/commit_moves "1"), so that a move it chose plays to its end; commanders exported
  // before the key decide at every decision step.
  bool commit_moves() const { return commit_moves_; }
  const std::vector<float>& last_logits() const;

  const std::string& path() const { return model_->path(); }
  const std::map<std::string, std::string>& metadata() const { return model_->metadata(); }
  // The fighter it was trained as, and whether it may command p_fighter (exported_model.h fits_role).
  std::string role() const;
  bool fits(const std::string& p_fighter, std::string* r_error) const;
  // Whether p_tracker is the one it was trained with (aip/tracker_run_id and aip/tracker_iteration
  // against the tracker's aip/run_id and aip/iteration); false with the difference in words.
  bool trained_with(const Tracker& p_tracker, std::string* r_why) const;
  double policy_hz() const { return policy_hz_; }
  int decimation() const { return decimation_; }
  double last_run_usec() const { return last_usec_; }

 private:
  // The kind, metadata and signature checks shared by load and load_bytes.
  static std::unique_ptr<Commander> checked(std::unique_ptr<OnnxModel> p_model, const PolicyContract& p_contract,
                                            std::string* r_error);
  Commander() = default;
  std::unique_ptr<OnnxModel> model_;
  int in_[6] = {};
  int out_ = 0;
  std::vector<std::string> commands_;  // aip/commands: "keep", then the commands in action order
  int decision_steps_ = 1;
  bool commit_moves_ = false;
  double policy_hz_ = 0;
  int decimation_ = 1;
  double last_usec_ = 0;
  bool sampling_ = false;
  std::mt19937_64 rng_;
};

}  // namespace aip
