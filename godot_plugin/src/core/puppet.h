// The player's clip player: motion clips chosen by commands and blended into one pose per physics
// step, which the arena writes into MuJoCo or has the fighter's body follow (PuppetDrive), so that
// the AI sees a boxer of its world, moving like the data its discriminators were trained on.
// The trainer's partners play clips by the same rules (trainer/aip/clip_player.py, held equal by
// the ClipPlayerParity test).
//
// Clip library file (text, written by `python -m aip.motion puppet`):
//   aip-puppet-clips 1
//   clip <name> <command> <fps> <frames> <nq> <loop:0|1>
//   <nq numbers>            one line per frame: root pos (3), root quat wxyz (4), hinges
//   ...
// Each clip starts at its own root; when played, it is moved so that its first frame stands
// where the puppet stands and faces where it faces. Over blend_s the pose blends from the clip
// before (playing on) into the new one; a clip started mid-blend blends from the pose reached.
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
  int first_line = 0;          // line of its first frame in the library (0: not read from one)
  int frame_count() const { return nq ? int(frames.size() / nq) : 0; }
};

// A hinge of the fighter a clip is played on: its name and model range (radians).
struct HingeRange {
  std::string name;
  double low, high;
};

// Reads a clip library; null and r_error ("file:line: expected ..., found ...") on bad input.
std::unique_ptr<std::vector<PuppetClip>> load_puppet_clips(const std::string& p_path, std::string* r_error);
// The same from the library's text, read by the caller (Godot's file API); p_source names it.
std::unique_ptr<std::vector<PuppetClip>> parse_puppet_clips(const std::string& p_text, const std::string& p_source,
                                                            std::string* r_error);
// Refuses a library with a clip a tracker must not be asked to follow (docs/rules.md "Reference
// clips"; the trainer's aip.tracker.reference.check_clip): a hinge beyond its range by more than
// rules::kReferenceRangeToleranceRad, or a root moving farther than rules::kReferenceMaxRootJumpM
// between two frames. p_hinges: the fighter's, in qpos order after the root's 7 values; clips of
// another nq are not played on it and not checked. r_error names the source, line, clip and frame.
bool check_reference_clips(const std::vector<PuppetClip>& p_clips, const std::vector<HingeRange>& p_hinges,
                           const std::string& p_source, std::string* r_error);

class Puppet {
 public:
  // p_nq: the fighter's qpos size (7 + hinges); clips with another nq are left out.
  Puppet(std::vector<PuppetClip> p_clips, int p_nq);

  // Names the command to play next (unknown commands are refused with the list of known ones).
  // One-shot moves (punches, dodges) play once, then the puppet returns to guard.
  bool command(const std::string& p_command, std::string* r_error);
  std::vector<std::string> commands() const;
  const std::string& current_command() const { return current_command_; }
  // Whether a one-shot move (punch, step, dodge) plays, not the looping guard.
  bool moving() const { return now_.clip >= 0 && !(*clips_)[size_t(now_.clip)].loop; }
  // Extra turn applied to the root while clips play (radians per second, + = left).
  double turn_rate = 0.0;
  double blend_s = 0.2;

  // Starts from the given qpos (where the fighter stands now), blending into the guard clip over
  // blend_s as it blends between clips.
  void reset(const double* p_qpos);
  // Advances p_dt seconds; writes qpos and qvel (nq and nq - 1 values) of the pose reached.
  void advance(double p_dt, double* r_qpos, double* r_qvel);
  // The pose (nq values) it will reach p_ahead_s from now if no other command comes: the same
  // state machine (blends, one-shot moves handing back to guard, turn_rate) run on a copy in
  // advance() calls of p_step_s (then one shorter call for what is left), so it equals what
  // advancing by p_step_s would give. The puppet itself does not change.
  void peek(double p_ahead_s, double p_step_s, double* r_qpos) const;
  // The same for several times ahead in one pass: r_frames holds nq values per entry of p_ahead_s.
  void peek_frames(const std::vector<double>& p_ahead_s, double p_step_s, double* r_frames) const;
  // The pose last reached (nq values): where the clips want the fighter.
  const double* pose() const { return pose_.data(); }
  // Where the clip playing faces (radians about +z): its first frame's heading as it was placed,
  // steady while a punch turns the pelvis; the pose's heading when no clip plays.
  double facing() const;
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
  // One advance() of the state machine: pose_ and last_pose_ move on by p_dt.
  void step(double p_dt);
  void sample(const Playing& p_play, double* r_qpos) const;
  void start(int p_clip, const double* p_from_qpos);
  int find_clip(const std::string& p_command) const;

  std::shared_ptr<const std::vector<PuppetClip>> clips_;  // shared with copies (peek)
  int nq_;
  std::string current_command_ = "guard";
  Playing now_, before_;
  double blend_left_ = 0;
  std::vector<double> start_pose_;  // a held blend source: reset()'s pose, or the pose reached when a clip started mid-blend
  std::vector<double> pose_, last_pose_;
  unsigned counter_ = 0;  // picks among clips of one command
};

}  // namespace aip
