// An exported fighter policy: an ONNX graph from raw MuJoCo state to actuator targets, accepted
// only when its metadata and signature match the arena it is asked to drive.
//
// Inputs (float32, batch 1): self_qpos [1, nq], self_qvel [1, nv], self_xpos [1, nbody, 3] and the
// same three for the opponent (opp_*); output ctrl [1, nu]. Metadata keys (aip/...) are listed in
// docs/policy_format.md; a tracker (aip/kind = tracker, see tracker.h) is refused.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "arena.h"
#include "exported_model.h"
#include "onnx_model.h"

namespace aip {

class Policy {
 public:
  // Loads p_path and checks it against p_contract; null with the reason otherwise.
  static std::unique_ptr<Policy> load(const std::string& p_path, const PolicyContract& p_contract, std::string* r_error);
  // The same from the file's bytes (Godot's file API); p_name stands for the file in messages.
  static std::unique_ptr<Policy> load_bytes(const std::string& p_name, const std::string& p_bytes, const PolicyContract& p_contract,
                                        std::string* r_error);

  // ctrl for one fighter from its state and its opponent's.
  bool act(const RawState& p_self, const RawState& p_opponent, std::vector<double>* r_ctrl, std::string* r_error);

  const std::string& path() const { return model_->path(); }
  const std::map<std::string, std::string>& metadata() const { return model_->metadata(); }
  std::string role() const;       // the fighter it was trained as ("" in exports without aip/fighter)
  // Whether it may drive fighter p_fighter: a policy trained as one role drives that role only
  // (an export without the role drives any); false with the reason otherwise.
  bool fits(const std::string& p_fighter, std::string* r_error) const;
  double policy_hz() const { return policy_hz_; }
  int decimation() const { return decimation_; }
  double last_run_usec() const { return last_usec_; }

 private:
  // The checks of an exported policy on a loaded model (metadata, signature).
  static std::unique_ptr<Policy> checked(std::unique_ptr<OnnxModel> p_model, const PolicyContract& p_contract, std::string* r_error);
  Policy() = default;
  std::unique_ptr<OnnxModel> model_;
  int in_[6] = {};   // input indices: self qpos, qvel, xpos, opp qpos, qvel, xpos
  int out_ = 0;
  double policy_hz_ = 0;
  int decimation_ = 1;
  double last_usec_ = 0;
};

}  // namespace aip
