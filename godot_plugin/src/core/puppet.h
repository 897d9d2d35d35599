// A kinematic fighter for the player: motion clips chosen by commands, blended, written into
// MuJoCo as that fighter's qpos and qvel every physics step, so that the AI sees it as a boxer in
// the same world, moving like the data its discriminators were trained on.
//
// Clip library file (text, written by `python -m aip.motion puppet`):
//   aip-puppet-clips 1
//   clip <name> <command> <fps> <frames> <nq> <loop:0|1>
//   <nq numbers>            one line per frame: root pos (3), root quat wxyz (4), hinges
//   ...
// Each clip starts at its own root; when played, it is moved so that its first frame stands
// where the puppet stands and faces where it faces.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

namespace aip {

struct PuppetClip {
  std::string name;
  std::string command;  // guard, step_forward, step_back, step_left, step_right, jab, cross, hook, dodge
  double fps = 30;
  bool loop = false;
  int nq = 0;
  std::vector<double> frames;  // frame-major, nq per frame
  int frame_count() const { return nq ? int(frames.size() / nq) : 0; }
};

// Reads a clip library; null and r_error ("file:line: expected ..., found ...") on bad input.
std::unique_ptr<std::vector<PuppetClip>> load_puppet_clips(const std::string& p_path, std::string* r_error);

class Puppet {
 public:
  // p_nq: the fighter's qpos size (7 + hinges); clips with another nq are refused.
  Puppet(std::vector<PuppetClip> p_clips, int p_nq);

  // Names the command to play next (unknown commands are refused with the list of known ones).
  // One-shot moves (punches, dodges) play once, then the puppet returns to guard.
  bool command(const std::string& p_command, std::string* r_error);
  std::vector<std::string> commands() const;
  const std::string& current_command() const { return current_command_; }
  // Extra turn applied to the root while clips play (radians per second, + = left).
  double turn_rate = 0.0;
  double blend_s = 0.2;

  // Starts from the given qpos (where the fighter stands now).
  void reset(const double* p_qpos);
  // Advances p_dt seconds; writes qpos and qvel (nq and nq - 1 values) of the pose reached.
  void advance(double p_dt, double* r_qpos, double* r_qvel);
  // The pose last reached (nq values): where the clips want the fighter.
  const double* pose() const { return pose_.data(); }
  // Moves the clips along the floor, if need be, so that the pose's root stands at most p_max_m
  // from p_xy (where a physically driven body actually is). Returns whether it moved them.
  bool hold_within(const double* p_xy, double p_max_m);

 private:
  struct Playing {
    int clip = -1;
    double time = 0;
    double anchor_xy[2] = {0, 0};  // where the clip's first frame root is placed
    double anchor_yaw = 0;          // yaw added to the clip
  };
  void sample(const Playing& p_play, double* r_qpos) const;
  void start(int p_clip, const double* p_from_qpos);
  int find_clip(const std::string& p_command) const;

  std::vector<PuppetClip> clips_;
  int nq_;
  std::string current_command_ = "guard";
  Playing now_, before_;
  double blend_left_ = 0;
  std::vector<double> pose_, last_pose_;
  unsigned counter_ = 0;  // picks among clips of one command
};

}  // namespace aip
