#include "command_player.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include "puppet.h"

namespace aip {

const Script kDemoScript = {
    {"step_forward", 0.7, 0.8}, {"jab", 0, 0.5},         {"cross", 0, 0.8}, {"step_back", 0.5, 0.6},
    {"hook", 0, 0.9},           {"step_left", 0.6, 0.7}, {"jab", 0, 0.45},  {"jab", 0, 0.7},
    {"dodge", 0, 0.9},          {"step_right", 0.6, 0.7}, {"step_forward", 0.4, 0.5}, {"cross", 0, 1.0},
};

const Script PressingPlayer::kCombo = {{"jab", 0, 0.35}, {"jab", 0, 0.4}, {"cross", 0, 0.5}, {"hook", 0, 0.7}};

bool is_strike(const std::string& p_command) {
  return p_command == "jab" || p_command == "cross" || p_command == "hook" || p_command == "dodge";
}

Script load_script(const std::string& p_path, const std::vector<std::string>& p_commands, std::string* r_error) {
  std::ifstream in(p_path);
  if (!in) {
    *r_error = p_path + ": cannot open the script";
    return {};
  }
  Script out;
  std::string line;
  for (int line_no = 1; std::getline(in, line); ++line_no) {
    line = line.substr(0, line.find('#'));
    std::istringstream row(line);
    ScriptEntry e;
    if (!(row >> e.command)) continue;
    std::string rest;
    if (!(row >> e.hold_s >> e.next_s) || (row >> rest) || e.hold_s < 0 || e.next_s <= 0) {
      *r_error = p_path + ":" + std::to_string(line_no) + ": expected '<command> <hold_s >= 0> <next_s > 0>', found '" + line + "'";
      return {};
    }
    if (std::find(p_commands.begin(), p_commands.end(), e.command) == p_commands.end()) {
      std::string known;
      for (const std::string& c : p_commands) known += (known.empty() ? "" : ", ") + c;
      *r_error = p_path + ":" + std::to_string(line_no) + ": unknown command '" + e.command + "'; the clips know: " + known;
      return {};
    }
    out.push_back(e);
  }
  if (out.empty()) *r_error = p_path + ": no entries";
  return out;
}

Script random_script(const std::vector<std::string>& p_commands, unsigned p_seed, int p_count) {
  Script out;
  if (p_commands.empty()) return out;
  std::mt19937 rng(p_seed);
  std::uniform_int_distribution<size_t> pick(0, p_commands.size() - 1);
  std::uniform_real_distribution<double> hold(0.3, 0.8), next(0.4, 1.0);
  for (int i = 0; i < p_count; ++i) {
    const std::string& c = p_commands[pick(rng)];
    const double h = is_strike(c) ? 0.0 : hold(rng);
    out.push_back({c, h, std::max(h + 0.1, next(rng))});
  }
  return out;
}

ScriptPlayer::ScriptPlayer(Script p_script, size_t p_start_index, double p_first_s)
    : script_(std::move(p_script)), index_(script_.empty() ? 0 : p_start_index % script_.size()), next_s_(p_first_s) {}

void ScriptPlayer::play(Puppet& p_puppet, double p_t, double p_tick_s) {
  if (script_.empty()) return;
  std::string error;  // the commands come from the clips' own list or a checked script
  if (p_t >= release_s_ - kClockTolS) held_.clear();
  if (p_t >= next_s_ - kClockTolS) {
    const ScriptEntry& e = script_[index_];
    index_ = (index_ + 1) % script_.size();
    if (is_strike(e.command)) {
      p_puppet.command(e.command, &error);
    } else {
      held_ = e.command;
    }
    release_s_ = p_t + std::max(e.hold_s, p_tick_s * 0.5);
    next_s_ = p_t + e.next_s;
  }
  if (!held_.empty() && !is_strike(p_puppet.current_command()) && p_puppet.current_command() != held_)
    p_puppet.command(held_, &error);
}

PressingPlayer::PressingPlayer(double p_reach_m, size_t p_start_index) : reach_m(p_reach_m), start_index_(p_start_index) {}

void PressingPlayer::play(Puppet& p_puppet, double p_t, double p_tick_s, double p_distance_m) {
  if (p_t < kPlayerStartS - kClockTolS) return;
  std::string error;
  // A step is commanded again whenever the one before it has ended (a punch plays out first).
  const auto keep = [&](const char* p_step) {
    if (!is_strike(p_puppet.current_command()) && p_puppet.current_command() != p_step) p_puppet.command(p_step, &error);
  };
  if (combo_) {
    combo_->play(p_puppet, p_t, p_tick_s);
    if (p_t >= combo_end_s_ - kClockTolS) {
      combo_.reset();
      back_until_s_ = p_t + kBackS;
    }
    return;
  }
  if (p_t < back_until_s_ - kClockTolS) {
    keep("step_back");
    return;
  }
  if (p_distance_m > reach_m) {
    keep("step_forward");
    return;
  }
  // Within reach: the combination's first punch comes at the next tick.
  combo_.emplace(kCombo, start_index_, p_t);
  double length_s = 0;
  for (const ScriptEntry& e : kCombo) length_s += e.next_s;
  combo_end_s_ = p_t + length_s;
}

double face_turn_rate(const double* p_root_qpos, const double* p_target_xy) {
  const double* q = p_root_qpos + 3;
  const double heading = std::atan2(2 * (q[1] * q[2] + q[0] * q[3]), 1 - 2 * (q[2] * q[2] + q[3] * q[3]));
  return face_turn_rate(heading, p_root_qpos, p_target_xy);
}

double face_turn_rate(double p_facing, const double* p_xy, const double* p_target_xy) {
  const double wanted = std::atan2(p_target_xy[1] - p_xy[1], p_target_xy[0] - p_xy[0]);
  const double err = std::remainder(wanted - p_facing, 2 * M_PI);
  return std::clamp(err * kFaceGain, -kFaceMaxRadS, kFaceMaxRadS);
}

void face(Puppet& p_puppet, const double* p_target_xy) {
  p_puppet.turn_rate = face_turn_rate(p_puppet.facing(), p_puppet.pose(), p_target_xy);
}

}  // namespace aip
