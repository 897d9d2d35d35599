// An exported tracker (the motor skill layer): an ONNX graph that, given a fighter's raw state
// and a reference motion's next frames, gives the fighter's actuator targets so that its
// simulated body follows the reference. It drives any fighter of the arena (no aip/fighter), and
// is accepted only when its metadata and signature match the arena, as a Policy is.
//
// Inputs (float32, batch 1): self_qpos [1, nq], self_qvel [1, nv], self_xpos [1, nbody, 3] (as a
// policy's) and ref_qpos [1, R, nq]: the reference pose (root pos, root quat wxyz, hinges; world
// frame, as the clip player places it) at each of the R offsets of metadata aip/ref_offsets
// (policy steps ahead of now). Output ctrl [1, nu]. Metadata: a policy's keys with aip/kind =
// tracker; a fighter policy is refused. docs/godot_runtime.md, "The tracker".
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "arena.h"
#include "onnx_model.h"

namespace aip {

class Tracker {
 public:
  // Reference offsets a tracker may ask for, in policy steps (300: 10 s at 30 Hz).
  static constexpr int kMaxRefOffset = 300;

  // Loads p_path and checks it against p_contract; null with the reason otherwise.
  static std::unique_ptr<Tracker> load(const std::string& p_path, const PolicyContract& p_contract, std::string* r_error);
  // The same from the file's bytes (Godot's file API); p_name stands for the file in messages.
  static std::unique_ptr<Tracker> load_bytes(const std::string& p_name, const std::string& p_bytes, const PolicyContract& p_contract,
                                        std::string* r_error);

  // ctrl for one fighter from its state and the reference at ref_offsets() (R * nq values,
  // frame-major, world frame).
  bool act(const RawState& p_self, const std::vector<double>& p_ref_frames, std::vector<double>* r_ctrl, std::string* r_error);

  const std::string& path() const { return model_->path(); }
  const std::map<std::string, std::string>& metadata() const { return model_->metadata(); }
  // Policy steps ahead of now of each reference frame the graph takes (aip/ref_offsets).
  const std::vector<int>& ref_offsets() const { return ref_offsets_; }
  double policy_hz() const { return policy_hz_; }
  int decimation() const { return decimation_; }
  double last_run_usec() const { return last_usec_; }

 private:
  // The checks of an exported tracker on a loaded model (metadata, signature).
  static std::unique_ptr<Tracker> checked(std::unique_ptr<OnnxModel> p_model, const PolicyContract& p_contract, std::string* r_error);
  Tracker() = default;
  std::unique_ptr<OnnxModel> model_;
  int in_[4] = {};  // input indices: self qpos, qvel, xpos, ref qpos
  int out_ = 0;
  std::vector<int> ref_offsets_;
  double policy_hz_ = 0;
  int decimation_ = 1;
  double last_usec_ = 0;
};

}  // namespace aip
