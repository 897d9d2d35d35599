// Players that drive the player's boxer by commands, as a person at the controls would: the demo's
// autoplay script, scripts from files or drawn at random, a pressing player, and the demo's
// auto-face. Used by spar_bench and the core tests; the trainer's partners play by the same rules
// (trainer/aip/command_player.py, held equal by the TrackedPartnerParity test). Plain C++.
//
// Rules:
//  - a script is entries `<command> <hold_s> <next_s>`: the first starts kPlayerStartS into the
//    bout, each next one next_s after the last; a punch or dodge is one tap (the command once); a
//    step is held for hold_s and commanded again whenever the step before it has ended while it is
//    still held; the script loops;
//  - auto-face turns the clips toward a point: turn rate = clip(3 x heading error, +-2.5 rad/s),
//    the error from the clips' own pose.
//
// Script file: one entry a line, `<command> <hold_s> <next_s>`, '#' starts a comment.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "aip_rules.gen.h"

namespace aip {

class Puppet;

struct ScriptEntry {
  std::string command;
  double hold_s = 0;  // a step is repeated while held; 0: one tap
  double next_s = 0;  // until the next entry starts
};
using Script = std::vector<ScriptEntry>;

// The demo's autoplay script (demo_project/scenes/autoplay.gd) as clip commands; a Python test holds
// it equal to autoplay.gd and to aip.command_player.DEMO_SCRIPT.
extern const Script kDemoScript;

constexpr double kPlayerStartS = 0.5;  // nothing is commanded before the bout has settled
// Times are compared with this slack, so that clocks summed in other steps (the trainer sums physics
// steps, spar_bench game ticks, the demo frame deltas) fire an entry on the same tick
// (aip.command_player.CLOCK_TOL_S).
constexpr double kClockTolS = 1e-9;
constexpr double kFaceGain = rules::kFaceGain;        // turn rate per radian of heading error (trainer/aip/rules.py)
constexpr double kFaceMaxRadS = rules::kFaceMaxRadS;

// Punches and the dodge are tapped; the other commands are steps, held.
bool is_strike(const std::string& p_command);

// A script file; empty and r_error ("file:line: ...", naming what is allowed) on bad input.
Script load_script(const std::string& p_path, const std::vector<std::string>& p_commands, std::string* r_error);
// p_count entries drawn from p_commands (seeded): steps held 0.3-0.8 s, punches tapped, 0.4-1.0 s apart.
Script random_script(const std::vector<std::string>& p_commands, unsigned p_seed, int p_count);

// Something that plays commands into a Puppet, one game tick at a time: p_t is the bout's clock
// at this tick, p_tick_s the tick's length, p_distance_m how far the opponent's root is.
class CommandPlayer {
 public:
  virtual ~CommandPlayer() = default;
  virtual void play(Puppet& p_puppet, double p_t, double p_tick_s, double p_distance_m) = 0;
};

// Plays a script (looping) from entry p_start_index, the first at p_first_s of the bout's clock.
class ScriptPlayer : public CommandPlayer {
 public:
  explicit ScriptPlayer(Script p_script, size_t p_start_index = 0, double p_first_s = kPlayerStartS);
  void play(Puppet& p_puppet, double p_t, double p_tick_s);
  void play(Puppet& p_puppet, double p_t, double p_tick_s, double) override { play(p_puppet, p_t, p_tick_s); }

 private:
  Script script_;
  size_t index_ = 0;
  double next_s_, release_s_ = -1;
  std::string held_;  // the step held now ("" when none)
};

// Walks in (step_forward) while the opponent is farther than reach_m, then throws kCombo (timed
// from the tick the combination starts), steps back for kBackS, and comes again.
class PressingPlayer : public CommandPlayer {
 public:
  static const Script kCombo;  // jab 0.35 s, jab 0.4 s, cross 0.5 s, hook 0.7 s
  static constexpr double kBackS = 0.6;
  explicit PressingPlayer(double p_reach_m = 1.1, size_t p_start_index = 0);
  void play(Puppet& p_puppet, double p_t, double p_tick_s, double p_distance_m) override;
  double reach_m;

 private:
  size_t start_index_;
  std::optional<ScriptPlayer> combo_;  // the combination under way
  double combo_end_s_ = -1, back_until_s_ = -1;
};

// Auto-face: the turn rate (radians per second, + = left) toward p_target_xy of a boxer standing at
// p_xy and facing p_facing: clip(kFaceGain x heading error, +-kFaceMaxRadS).
double face_turn_rate(double p_facing, const double* p_xy, const double* p_target_xy);
// The same for a root pose p_root_qpos (pos 3, quat wxyz 4), facing where its root heads.
double face_turn_rate(const double* p_root_qpos, const double* p_target_xy);
// Turns the puppet's clips at that rate, from where the clip playing faces (Puppet::facing), not
// the body's heading (a tracked body that lags would keep the clips turning past the target) nor
// the pose's (a punch turns the pelvis, and the clips would turn against it, feet and all).
void face(Puppet& p_puppet, const double* p_target_xy);

}  // namespace aip
