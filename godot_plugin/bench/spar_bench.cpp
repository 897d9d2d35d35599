// Spar benchmark: the red boxer on its ONNX policy against the blue boxer as the player's puppet,
// played by a fixed script of steps and punches (the demo's `--autoplay` script, turning toward
// the opponent as the demo's auto-face does), once for each puppet drive; and, for comparison,
// against blue on its own policy (watch mode) and against a puppet that only stands in guard.
// Prints `name: value` lines per case: knockdowns (and those within 1 s of a hit taken) and hits
// landed per minute for each boxer, how far apart they stand and, for the drives that keep a body
// (physical, tracked), how far the puppet's body trails its clip.
//
//   spar_bench ARENA_XML POLICY_DIR PUPPET_CLIPS [SECONDS] [SEEDS] [--assist S,S,...] [--spar-red ONNX]
//              [--tracker ONNX] [--script FILE] [--player random:SEED|pressing] [--commanders DIR]
//              [--spar-commander ONNX]
//
// --assist repeats the spar cases (not watch mode) with the red AI's balance assist at each
// strength S (Arena::set_balance_assist); the demo's spar mode uses one of them. --spar-red
// repeats the assisted cases once more with red on that policy (the demo's policies/spar/red.onnx).
//
// --tracker adds the tracked drive (PuppetDrive::kTracked, the player's boxer moved by that
// tracker): the `tracked` spar case against red, and two figures of the player's boxer alone:
//   tracked_player_falls_per_min      under the script, unhit: the AI is taken out of the arena
//                                     (passive, 20 m away, its falls not counted) so that nothing
//                                     but the floor touches the player, nothing blocks or pushes it;
//                                     auto-face turns it toward where the AI stands at the bout start
//   tracked_player_punch_latency_ms   from command("jab") to the glove starting to move: two copies
//                                     of one bout run in lockstep, one jabs, the other does not; the
//                                     glove has started once its speed relative to the pelvis differs
//                                     between them by more than 0.5 m/s (..._ctrl_latency_ms: the
//                                     first policy step whose ctrl differs)
//   tracked_player_step_latency_ms    the same for command("step_forward") and a foot's speed in the
//                                     world: from input to the body starting a step
// --script FILE replaces the autoplay script: one entry a line, `<command> <hold_s> <next_s>`
// (steps repeat while held; a punch is one tap), '#' starts a comment. --player random:SEED plays
// entries drawn at random (seeded) from the clip library's commands instead, and --player pressing
// the pressing player (core/command_player.h: walks in to 1.1 m, throws jab jab cross hook, steps
// back for 0.6 s, and again; alone, it measures its distance to where the AI stood at the start).
// The players and auto-face are the core's (core/command_player.h), as the trainer's partners'.
//
// --player-only (with --tracker) runs the player's boxer alone and nothing else: its falls and
// latency, for comparing trackers.
//
// --commanders DIR (with --tracker) adds the `commanded_watch` case last: both boxers in
// ControlMode::kCommanded, each on DIR/<fighter>_commander.onnx (export/export_commander.py; the
// argmax), its own clips of PUPPET_CLIPS and the tracker, from the same bout starts as watch; the
// watch figures under the prefix commanded_watch_, and commanded_watch_<fighter>_commands_per_min
// (decisions that issued a command, per minute).
//
// --spar-commander ONNX (with --tracker) adds the commanded spar cases after all others: red in
// ControlMode::kCommanded on that commander (argmax), the tracker and its own clips of PUPPET_CLIPS,
// no balance help (the demo's --spar-ai), against blue on the tracked drive driven by each player
// in turn: the script (autoplay or --script FILE), random:SEED (--player's seed, else 0), pressing.
// Per player, under commanded_spar_<player>_: the spar figures, red_knockdowns_unhit_per_min (falls
// not within 1 s of a hit taken) and red_commands_per_min.
//
// POLICY_DIR holds red.onnx and blue.onnx. A knockdown (a fall, the training's rule) resets the
// bout, as the demo does after its count. Bouts start from the stand keyframe with joint-velocity
// noise of 0.05 (seeded); each seed also starts the script at another entry.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "core/arena.h"
#include "core/command_player.h"
#include "core/commander.h"
#include "core/policy.h"
#include "core/puppet.h"
#include "core/tracker.h"

namespace {

using aip::Script;

// A knockdown this soon after a hit taken is counted as the hit's.
constexpr double kAfterHitS = 1.0;

struct Figures {
  double seconds = 0;
  int falls[2] = {0, 0};
  int hits[2] = {0, 0};
  int falls_after_hit[2] = {0, 0};  // within kAfterHitS of a hit taken
  double distance_sum = 0;
  double lag_sum = 0, lag_max = 0;
  long samples = 0;
};

// What blue (1) is against red (0) on its policy.
enum class Opponent { kPolicy, kStanding, kScripted };

// A bout from the stand keyframe with a little joint-velocity noise (as the trainer's evaluation
// starts its bouts), so that each seed's bouts differ.
void new_bout(aip::Arena& p_arena, std::mt19937* p_rng) {
  p_arena.reset_bout();
  std::normal_distribution<double> noise(0.0, 0.05);
  mjData* d = p_arena.world().data();
  for (int f = 0; f < p_arena.fighter_count(); ++f)
    for (int i : p_arena.layout(f).qvel_index) d->qvel[i] += noise(*p_rng);
}

// The player at the controls: the script (or the pressing player) and auto-face (core/command_player.h).
struct PlayerKind {
  const Script* script = nullptr;  // null: the pressing player
  std::unique_ptr<aip::CommandPlayer> make(int p_seed) const {
    if (!script) return std::make_unique<aip::PressingPlayer>(1.1, size_t(p_seed));
    return std::make_unique<aip::ScriptPlayer>(*script, size_t(p_seed) % script->size());
  }
};

constexpr int kSubsteps = 2;  // a 60 Hz game tick of 120 Hz physics

// The player's part of a game tick on its boxer p_puppet: its commands for the distance to
// p_target_xy, then auto-face toward it.
void play_tick(aip::Arena& p_arena, int p_puppet, aip::CommandPlayer& p_player, const double* p_target_xy, double p_t,
               double p_tick_s) {
  aip::Puppet& P = *p_arena.puppet(p_puppet);
  const double* me = p_arena.world().data()->qpos + p_arena.layout(p_puppet).qpos_index[0];
  p_player.play(P, p_t, p_tick_s, std::hypot(p_target_xy[0] - me[0], p_target_xy[1] - me[1]));
  aip::face(P, p_target_xy);
}

// After a game tick ending at p_t of the bout sequence: its hits, the boxers' distance and their
// falls (a fall within kAfterHitS of a hit taken also as the hit's) into r_out. True if a boxer
// fell: the caller starts a new bout (p_last_hit_taken is cleared for it).
bool score_tick(aip::Arena& p_arena, double p_t, double* p_last_hit_taken, Figures* r_out) {
  for (const aip::HitEvent& h : p_arena.hits()) {
    r_out->hits[h.attacker] += 1;
    p_last_hit_taken[h.target] = p_t;
  }
  const mjData* d = p_arena.world().data();
  const double* r0 = d->qpos + p_arena.layout(0).qpos_index[0];
  const double* r1 = d->qpos + p_arena.layout(1).qpos_index[0];
  r_out->distance_sum += std::hypot(r0[0] - r1[0], r0[1] - r1[1]);
  r_out->samples += 1;
  bool down = false;
  for (int f = 0; f < 2; ++f)
    if (p_arena.fallen(f)) {
      r_out->falls[f] += 1;
      if (p_t - p_last_hit_taken[f] <= kAfterHitS) r_out->falls_after_hit[f] += 1;
      down = true;
    }
  if (down) p_last_hit_taken[0] = p_last_hit_taken[1] = -1e9;
  return down;
}

// The figures every case prints, per minute of its bouts, under p_prefix.
void print_figures(const std::string& p_prefix, const Figures& p_fig) {
  const double minutes = p_fig.seconds / 60.0;
  const char* name = p_prefix.c_str();
  std::printf("%s_red_knockdowns_per_min: %.2f\n", name, p_fig.falls[0] / minutes);
  std::printf("%s_red_knockdowns_after_a_hit_per_min: %.2f\n", name, p_fig.falls_after_hit[0] / minutes);
  std::printf("%s_blue_knockdowns_per_min: %.2f\n", name, p_fig.falls[1] / minutes);
  std::printf("%s_red_hits_per_min: %.1f\n", name, p_fig.hits[0] / minutes);
  std::printf("%s_blue_hits_per_min: %.1f\n", name, p_fig.hits[1] / minutes);
  std::printf("%s_mean_distance_m: %.2f\n", name, p_fig.distance_sum / double(p_fig.samples));
}

// One bout sequence of p_seconds.
void spar(aip::Arena& p_arena, Opponent p_opponent, aip::PuppetDrive p_drive, const PlayerKind& p_player, double p_seconds,
          int p_seed, Figures* r_out) {
  std::string error;
  const int puppet = 1, ai = 0;
  const bool scripted = p_opponent == Opponent::kScripted;
  p_arena.set_puppet_drive(puppet, p_drive);
  p_arena.set_mode(ai, aip::ControlMode::kPolicy, &error);
  p_arena.set_mode(puppet, p_opponent == Opponent::kPolicy ? aip::ControlMode::kPolicy : aip::ControlMode::kPuppet, &error);
  std::mt19937 rng(unsigned(p_seed) + 1);
  new_bout(p_arena, &rng);
  aip::Puppet& P = *p_arena.puppet(puppet);
  const mjData* d = p_arena.world().data();
  const auto& Lp = p_arena.layout(puppet);
  const auto& La = p_arena.layout(ai);
  const double tick_s = kSubsteps * p_arena.world().timestep();
  std::unique_ptr<aip::CommandPlayer> player = p_player.make(p_seed);
  double t = 0;
  double last_hit_taken[2] = {-1e9, -1e9};
  while (t < p_seconds) {
    const double* opp = d->qpos + La.qpos_index[0];
    if (scripted) {
      play_tick(p_arena, puppet, *player, opp, t, tick_s);
    } else {
      aip::face(P, opp);
    }
    p_arena.tick(kSubsteps, &error);
    t += tick_s;
    const double* rp = d->qpos + Lp.qpos_index[0];
    const double lag = std::hypot(P.pose()[0] - rp[0], P.pose()[1] - rp[1]);
    r_out->lag_sum += lag;
    r_out->lag_max = std::max(r_out->lag_max, lag);
    if (score_tick(p_arena, t, last_hit_taken, r_out)) new_bout(p_arena, &rng);
  }
  r_out->seconds += t;
}

// --- commanded fighters (--commanders, --spar-commander) ------------------------------------------

// One bout sequence of p_seconds with red (and blue, without a player) in kCommanded, set up by the
// caller; with p_player, blue is the player's boxer (its puppet on the caller's drive) that the
// player drives toward red. The commands issued per fighter go to r_commands.
void commanded_bouts(aip::Arena& p_arena, const PlayerKind* p_player, double p_seconds, int p_seed, Figures* r_out,
                     int* r_commands) {
  std::mt19937 rng(unsigned(p_seed) + 1);
  new_bout(p_arena, &rng);
  const mjData* d = p_arena.world().data();
  const double tick_s = kSubsteps * p_arena.world().timestep();
  std::unique_ptr<aip::CommandPlayer> player = p_player ? p_player->make(p_seed) : nullptr;
  double t = 0;
  double last_hit_taken[2] = {-1e9, -1e9};
  std::string error;
  while (t < p_seconds) {
    if (player) play_tick(p_arena, 1, *player, d->qpos + p_arena.layout(0).qpos_index[0], t, tick_s);
    // a decision of the tick (Arena::decides) shows in the commander's decision count
    int decisions[2];
    for (int f = 0; f < 2; ++f) decisions[f] = p_arena.decision_count(f);
    p_arena.tick(kSubsteps, &error);
    t += tick_s;
    for (int f = 0; f < 2; ++f)
      if (p_arena.decision_count(f) > decisions[f]) r_commands[f] += p_arena.last_action(f) > aip::Commander::kKeep;
    if (score_tick(p_arena, t, last_hit_taken, r_out)) new_bout(p_arena, &rng);
  }
  r_out->seconds += t;
}

// --- the player's boxer alone on the tracked drive ----------------------------------------------

// The AI out of the way: passive, 20 m to the side, so that nothing but the floor touches blue.
void take_out_ai(aip::Arena& p_arena) {
  std::string error;
  p_arena.set_mode(0, aip::ControlMode::kPassive, &error);
  p_arena.world().data()->qpos[p_arena.layout(0).qpos_index[1]] += 20.0;
  p_arena.world().forward_kinematics();
}

struct PlayerFigures {
  double seconds = 0;
  int falls = 0;
};

// Blue alone under the script for p_seconds; a fall is a knockdown and starts a new bout. The
// pressing player measures its distance to where the AI stood at the bout's start, as auto-face aims.
void player_alone(aip::Arena& p_arena, const PlayerKind& p_player, double p_seconds, int p_seed, PlayerFigures* r_out) {
  std::string error;
  const int puppet = 1;
  p_arena.set_puppet_drive(puppet, aip::PuppetDrive::kTracked, &error);
  p_arena.set_mode(puppet, aip::ControlMode::kPuppet, &error);
  std::mt19937 rng(unsigned(p_seed) + 1);
  new_bout(p_arena, &rng);
  // Auto-face aims where the AI stands at the start of a bout.
  const mjData* d = p_arena.world().data();
  const double face_xy[2] = {d->qpos[p_arena.layout(0).qpos_index[0]], d->qpos[p_arena.layout(0).qpos_index[1]]};
  take_out_ai(p_arena);
  const double tick_s = kSubsteps * p_arena.world().timestep();
  std::unique_ptr<aip::CommandPlayer> player = p_player.make(p_seed);
  double t = 0;
  while (t < p_seconds) {
    play_tick(p_arena, puppet, *player, face_xy, t, tick_s);
    p_arena.tick(kSubsteps, &error);
    t += tick_s;
    if (p_arena.fallen(puppet)) {
      r_out->falls += 1;
      new_bout(p_arena, &rng);
      take_out_ai(p_arena);
    }
  }
  r_out->seconds += t;
}

struct Latency {
  std::vector<double> moved_ms, ctrl_ms;
  int no_start = 0;  // commands whose body part did not start within the window
};

// What a command's latency watches: the gloves relative to the pelvis for a punch, the feet in
// the world for a step.
enum class Watch { kGloves, kFeet };

// Blue alone on the tracked drive, in guard from the stand keyframe, told p_command at p_at_s in
// one of two lockstep copies of the same bout; how long until its ctrl and the watched parts part
// ways with the copy that was not told (to the end of the physics step where it is first seen):
// a part has started once its speed differs between the copies by more than 0.5 m/s.
void command_latency(const std::string& p_arena_xml, const std::string& p_tracker, const std::vector<aip::PuppetClip>& p_clips,
                     const char* p_command, Watch p_watch, double p_at_s, int p_seed, Latency* r_out) {
  std::string error;
  std::unique_ptr<aip::Arena> copies[2];
  for (auto& arena : copies) {
    arena = aip::Arena::load_file(p_arena_xml, &error);
    arena->set_puppet(1, std::make_unique<aip::Puppet>(p_clips, int(arena->layout(1).qpos_index.size())));
    arena->set_tracker(1, aip::Tracker::load(p_tracker, arena->contract(), &error));
    arena->set_puppet_drive(1, aip::PuppetDrive::kTracked, &error);
    arena->set_mode(1, aip::ControlMode::kPuppet, &error);
    std::mt19937 rng(unsigned(p_seed) + 1);
    new_bout(*arena, &rng);
    take_out_ai(*arena);
  }
  const auto& L = copies[0]->layout(1);
  const std::vector<int>& parts = p_watch == Watch::kGloves ? L.glove_geom_ids : L.foot_body_ids;
  const double tick_s = copies[0]->world().timestep();  // looked at after every physics step
  const double window_s = 0.5;
  double t = 0, moved_s = -1, ctrl_s = -1;
  double before[2][6] = {};  // the parts' positions (gloves: relative to the pelvis), last tick, per copy
  bool told = false;
  for (int tick = 0; t < p_at_s + window_s && (moved_s < 0 || ctrl_s < 0); ++tick) {
    if (!told && t >= p_at_s - 1e-9) {
      copies[0]->puppet(1)->command(p_command, &error);
      told = true;
    }
    for (auto& arena : copies) arena->tick(1, &error);
    t += tick_s;
    const mjData* d[2] = {copies[0]->world().data(), copies[1]->world().data()};
    bool ctrl_differs = false;
    for (int id : L.actuator_ids) ctrl_differs = ctrl_differs || std::fabs(d[0]->ctrl[id] - d[1]->ctrl[id]) > 1e-6;
    if (told && ctrl_differs && ctrl_s < 0) ctrl_s = t - p_at_s;
    double worst = 0;
    for (size_t g = 0; g < parts.size() && g < 2; ++g) {
      double vel[2][3];
      for (int c = 0; c < 2; ++c)
        for (int k = 0; k < 3; ++k) {
          const double pos = p_watch == Watch::kGloves
                                 ? d[c]->geom_xpos[3 * parts[g] + k] - d[c]->xpos[3 * L.body_ids[0] + k]
                                 : d[c]->xpos[3 * parts[g] + k];
          vel[c][k] = (pos - before[c][3 * g + k]) / tick_s;
          before[c][3 * g + k] = pos;
        }
      if (told && tick > 0) worst = std::max(worst, std::hypot(vel[0][0] - vel[1][0], vel[0][1] - vel[1][1], vel[0][2] - vel[1][2]));
    }
    if (told && worst > 0.5 && moved_s < 0) moved_s = t - p_at_s;
  }
  if (moved_s < 0) {
    r_out->no_start += 1;
  } else {
    r_out->moved_ms.push_back(1000 * moved_s);
  }
  if (ctrl_s >= 0) r_out->ctrl_ms.push_back(1000 * ctrl_s);
}

void print_spread(const char* p_name, const std::vector<double>& p_ms, const char* p_what) {
  if (p_ms.empty()) {
    std::printf("%s: none (%s)\n", p_name, p_what);
    return;
  }
  double sum = 0, most = 0;
  for (double v : p_ms) {
    sum += v;
    most = std::max(most, v);
  }
  std::printf("%s: %.0f (mean of %zu commands, max %.0f; %s)\n", p_name, sum / double(p_ms.size()), p_ms.size(), most, p_what);
}

// A commander for fighter p_f (loaded, checked against the arena and the fighter); null with the reason.
std::unique_ptr<aip::Commander> load_commander(aip::Arena& p_arena, int p_f, const std::string& p_path, std::string* r_error) {
  auto commander = aip::Commander::load(p_path, p_arena.contract(), r_error);
  if (commander && !commander->fits(p_arena.layout(p_f).name, r_error)) commander.reset();
  return commander;
}

// Fighter p_f in ControlMode::kCommanded: p_commander (its argmax), the tracker p_tracker, its own
// clips of p_clips, no balance help. False with the reason.
bool set_commanded(aip::Arena& p_arena, int p_f, std::unique_ptr<aip::Commander> p_commander, const std::string& p_tracker,
                   const std::vector<aip::PuppetClip>& p_clips, std::string* r_error) {
  auto tracker = aip::Tracker::load(p_tracker, p_arena.contract(), r_error);
  if (!tracker) return false;
  p_arena.set_balance_assist(p_f, aip::BalanceAssist{0.0});
  p_arena.set_commander(p_f, std::move(p_commander));
  p_arena.set_tracker(p_f, std::move(tracker));
  p_arena.set_puppet(p_f, std::make_unique<aip::Puppet>(p_clips, int(p_arena.layout(p_f).qpos_index.size())));
  return p_arena.set_mode(p_f, aip::ControlMode::kCommanded, r_error);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args;
  std::vector<double> assists;
  std::string spar_red, tracker_path, script_path, player, commanders_dir, spar_commander_path;
  bool player_only = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--spar-red" && i + 1 < argc) {
      spar_red = argv[++i];
    } else if (a == "--tracker" && i + 1 < argc) {
      tracker_path = argv[++i];
    } else if (a == "--player-only") {
      player_only = true;
    } else if (a == "--commanders" && i + 1 < argc) {
      commanders_dir = argv[++i];
    } else if (a == "--spar-commander" && i + 1 < argc) {
      spar_commander_path = argv[++i];
    } else if (a == "--script" && i + 1 < argc) {
      script_path = argv[++i];
    } else if (a == "--player" && i + 1 < argc) {
      player = argv[++i];
    } else if (a == "--assist" && i + 1 < argc) {
      for (char* p = argv[++i]; *p;) {
        char* end = p;
        assists.push_back(std::strtod(p, &end));
        if (end == p) break;
        p = *end == ',' ? end + 1 : end;
      }
    } else {
      args.push_back(a);
    }
  }
  if (args.size() < 3) {
    std::fprintf(stderr,
                 "usage: %s ARENA_XML POLICY_DIR PUPPET_CLIPS [SECONDS] [SEEDS] [--assist S,S,...] [--spar-red ONNX]\n"
                 "       [--tracker ONNX [--player-only]] [--script FILE] [--player random:SEED|pressing] [--commanders DIR]\n"
                 "       [--spar-commander ONNX]\n",
                 argv[0]);
    return 2;
  }
  if (player_only && tracker_path.empty()) {
    std::fprintf(stderr, "spar_bench: --player-only needs --tracker ONNX: it prints the tracked player's figures only\n");
    return 2;
  }
  if (!commanders_dir.empty() && tracker_path.empty()) {
    std::fprintf(stderr, "spar_bench: --commanders %s needs --tracker ONNX: commanded fighters follow their clips by it\n",
                 commanders_dir.c_str());
    return 2;
  }
  if (!spar_commander_path.empty() && tracker_path.empty()) {
    std::fprintf(stderr,
                 "spar_bench: --spar-commander %s needs --tracker ONNX: the commanded red and the player's boxer follow "
                 "their clips by it\n",
                 spar_commander_path.c_str());
    return 2;
  }
  const double seconds = args.size() > 3 ? std::atof(args[3].c_str()) : 60.0;
  const int seeds = args.size() > 4 ? std::atoi(args[4].c_str()) : 4;
  std::string error;
  auto arena = aip::Arena::load_file(args[0], &error);
  if (!arena) {
    std::fprintf(stderr, "spar_bench: %s\n", error.c_str());
    return 1;
  }
  for (int f = 0; f < 2; ++f) {
    auto policy = aip::Policy::load(args[1] + "/" + arena->layout(f).name + ".onnx", arena->contract(), &error);
    if (!policy) {
      std::fprintf(stderr, "spar_bench: %s\n", error.c_str());
      return 1;
    }
    arena->set_policy(f, std::move(policy));
  }
  auto clips = aip::load_puppet_clips(args[2], &error);
  if (clips && !aip::check_reference_clips(*clips, arena->layout(1).hinges, args[2], &error)) clips.reset();
  if (!clips) {
    std::fprintf(stderr, "spar_bench: %s\n", error.c_str());
    return 1;
  }
  const std::vector<aip::PuppetClip> clip_library = *clips;
  arena->set_puppet(1, std::make_unique<aip::Puppet>(std::move(*clips), int(arena->layout(1).qpos_index.size())));
  if (!tracker_path.empty()) {
    auto tracker = aip::Tracker::load(tracker_path, arena->contract(), &error);
    if (!tracker) {
      std::fprintf(stderr, "spar_bench: %s\n", error.c_str());
      return 1;
    }
    arena->set_tracker(1, std::move(tracker));
  }
  // The commanders, checked before any case runs.
  std::unique_ptr<aip::Commander> watch_commanders[2], spar_commander;
  for (int f = 0; f < 2 && !commanders_dir.empty() && !player_only; ++f) {
    watch_commanders[f] = load_commander(*arena, f, commanders_dir + "/" + arena->layout(f).name + "_commander.onnx", &error);
    if (!watch_commanders[f]) {
      std::fprintf(stderr, "spar_bench: %s\n", error.c_str());
      return 1;
    }
  }
  if (!spar_commander_path.empty() && !player_only) {
    spar_commander = load_commander(*arena, 0, spar_commander_path, &error);
    if (!spar_commander) {
      std::fprintf(stderr, "spar_bench: %s\n", error.c_str());
      return 1;
    }
  }
  // The players: the autoplay script or a script file, random entries, the pressing player; the
  // spar cases take the one --script / --player names, the commanded spar cases each in turn.
  Script scripted = aip::kDemoScript;
  const std::vector<std::string> commands = arena->puppet(1)->commands();
  if (!script_path.empty()) {
    scripted = aip::load_script(script_path, commands, &error);
    if (scripted.empty()) {
      std::fprintf(stderr, "spar_bench: %s\n", error.c_str());
      return 1;
    }
  }
  const bool random_asked = player.rfind("random:", 0) == 0;
  const unsigned random_seed = random_asked ? unsigned(std::strtoul(player.c_str() + 7, nullptr, 10)) : 0;
  if (!random_asked && !player.empty() && player != "pressing") {
    std::fprintf(stderr, "spar_bench: --player '%s': expected random:SEED or pressing\n", player.c_str());
    return 2;
  }
  const Script random_entries = aip::random_script(commands, random_seed, 500);
  const std::string script_name = !script_path.empty() ? script_path : "autoplay";
  const std::string random_name = "random:" + std::to_string(random_seed);
  const PlayerKind script_player{&scripted}, random_player{&random_entries}, pressing_player{nullptr};
  const bool pressing = player == "pressing" && script_path.empty();
  const bool random = random_asked && script_path.empty();
  const PlayerKind kind = pressing ? pressing_player : random ? random_player : script_player;
  std::printf("spar_seconds_per_drive: %.0f (%d spars of %.0f s)\n", seconds * seeds, seeds, seconds);
  if (pressing) {
    std::printf("player_script: pressing (steps in to 1.1 m, jab jab cross hook, steps back 0.6 s)\n");
  } else {
    const Script& s = *kind.script;
    std::printf("player_script: %s (%zu entries)\n", (random ? random_name : script_name).c_str(), s.size());
  }
  // Blue on its own policy (watch mode, the pair the policies were trained as), a puppet that
  // stands in guard (turning to face the AI), then the script on each drive.
  struct Case {
    std::string label;
    Opponent opponent;
    aip::PuppetDrive drive;
    double assist;
  };
  std::vector<Case> cases = {{"watch", Opponent::kPolicy, aip::PuppetDrive::kPhysical, 0.0},
                             {"standing_physical", Opponent::kStanding, aip::PuppetDrive::kPhysical, 0.0},
                             {"kinematic", Opponent::kScripted, aip::PuppetDrive::kKinematic, 0.0},
                             {"physical", Opponent::kScripted, aip::PuppetDrive::kPhysical, 0.0}};
  if (!tracker_path.empty()) cases.push_back({"tracked", Opponent::kScripted, aip::PuppetDrive::kTracked, 0.0});
  // The puppet cases again with red's balance assist at each strength, labelled by a prefix.
  const auto add_assisted = [&](const std::string& p_prefix) {
    for (double a : assists) {
      char tag[32];
      std::snprintf(tag, sizeof(tag), "_assist%02d", int(std::lround(100 * a)));
      cases.push_back({p_prefix + "standing_physical" + tag, Opponent::kStanding, aip::PuppetDrive::kPhysical, a});
      cases.push_back({p_prefix + "physical" + tag, Opponent::kScripted, aip::PuppetDrive::kPhysical, a});
    }
  };
  add_assisted("");
  if (player_only) cases.clear();
  // The demo's spar policy for red, where given: the assisted cases use it.
  std::unique_ptr<aip::Policy> spar_policy;
  if (!spar_red.empty() && !player_only) {
    spar_policy = aip::Policy::load(spar_red, arena->contract(), &error);
    if (!spar_policy) {
      std::fprintf(stderr, "spar_bench: %s\n", error.c_str());
      return 1;
    }
    add_assisted("spar_red_");
  }
  for (const Case& c : cases) {
    if (c.label.rfind("spar_red_", 0) == 0 && spar_policy) {
      arena->set_policy(0, std::move(spar_policy));  // from here on red is the spar policy
      std::printf("spar_red_policy: %s\n", spar_red.c_str());
    }
    const aip::PuppetDrive drive = c.drive;
    const bool scripted_case = c.opponent == Opponent::kScripted;
    arena->set_balance_assist(0, aip::BalanceAssist{c.assist});
    Figures fig;
    for (int s = 0; s < seeds; ++s) spar(*arena, c.opponent, drive, kind, seconds, s * 5, &fig);
    print_figures(c.label, fig);
    if (drive != aip::PuppetDrive::kKinematic && scripted_case)
      std::printf("%s_puppet_lag_cm: mean %.1f, max %.1f\n", c.label.c_str(), 100 * fig.lag_sum / double(fig.samples),
                  100 * fig.lag_max);
  }
  // The player's boxer alone on the tracked drive: falls under the script, and the jab's latency
  // (told at each of the 4 physics steps of a policy step, per seed).
  if (!tracker_path.empty()) {
    arena->set_balance_assist(0, aip::BalanceAssist{0.0});
    PlayerFigures alone;
    for (int s = 0; s < seeds; ++s) player_alone(*arena, kind, seconds, s * 5, &alone);
    std::printf("tracked_player_falls_per_min: %.2f (alone, unhit, %.0f s)\n", alone.falls / (alone.seconds / 60.0), alone.seconds);
    Latency punch, step;
    for (int s = 0; s < seeds; ++s)
      for (int phase = 0; phase < 4; ++phase) {
        command_latency(args[0], tracker_path, clip_library, "jab", Watch::kGloves, 0.5 + phase / 120.0, s * 5, &punch);
        command_latency(args[0], tracker_path, clip_library, "step_forward", Watch::kFeet, 0.5 + phase / 120.0, s * 5, &step);
      }
    print_spread("tracked_player_punch_latency_ms", punch.moved_ms, "jab: glove 0.5 m/s off the copy not told, relative to the pelvis");
    if (punch.no_start > 0) std::printf("tracked_player_punch_no_start: %d jabs (glove not started within 0.5 s)\n", punch.no_start);
    print_spread("tracked_player_punch_ctrl_latency_ms", punch.ctrl_ms, "jab: first policy step whose ctrl differs");
    print_spread("tracked_player_step_latency_ms", step.moved_ms, "step_forward: a foot 0.5 m/s off the copy not told");
    if (step.no_start > 0) std::printf("tracked_player_step_no_start: %d steps (no foot started within 0.5 s)\n", step.no_start);
    print_spread("tracked_player_step_ctrl_latency_ms", step.ctrl_ms, "step_forward: first policy step whose ctrl differs");
  }
  // Both boxers commanded, each with its own clips and a tracker: it changes both boxers' setup.
  if (watch_commanders[0]) {
    for (int f = 0; f < 2; ++f)
      if (!set_commanded(*arena, f, std::move(watch_commanders[f]), tracker_path, clip_library, &error)) {
        std::fprintf(stderr, "spar_bench: %s\n", error.c_str());
        return 1;
      }
    Figures fig;
    int issued[2] = {0, 0};
    for (int s = 0; s < seeds; ++s) commanded_bouts(*arena, nullptr, seconds, s * 5, &fig, issued);
    const double minutes = fig.seconds / 60.0;
    std::printf("commanded_watch_commanders: %s (argmax)\n", commanders_dir.c_str());
    print_figures("commanded_watch", fig);
    std::printf("commanded_watch_red_commands_per_min: %.1f\n", issued[0] / minutes);
    std::printf("commanded_watch_blue_commands_per_min: %.1f\n", issued[1] / minutes);
  }
  // Red commanded by the spar commander against the player's boxer on the tracked drive, under each
  // player in turn: last, as the demo's spar mode with --spar-ai.
  if (spar_commander) {
    if (!set_commanded(*arena, 0, std::move(spar_commander), tracker_path, clip_library, &error) ||
        !arena->set_puppet_drive(1, aip::PuppetDrive::kTracked, &error) ||
        !arena->set_mode(1, aip::ControlMode::kPuppet, &error)) {
      std::fprintf(stderr, "spar_bench: %s\n", error.c_str());
      return 1;
    }
    std::printf("commanded_spar_commander: %s (argmax, no balance help; players script %s, %s, pressing)\n",
                spar_commander_path.c_str(), script_name.c_str(), random_name.c_str());
    const std::pair<const char*, const PlayerKind*> players[] = {
        {"script", &script_player}, {"random", &random_player}, {"pressing", &pressing_player}};
    for (const auto& [label, who] : players) {
      Figures fig;
      int issued[2] = {0, 0};
      for (int s = 0; s < seeds; ++s) commanded_bouts(*arena, who, seconds, s * 5, &fig, issued);
      const double minutes = fig.seconds / 60.0;
      const std::string prefix = std::string("commanded_spar_") + label;
      print_figures(prefix, fig);
      std::printf("%s_red_knockdowns_unhit_per_min: %.2f\n", prefix.c_str(), (fig.falls[0] - fig.falls_after_hit[0]) / minutes);
      std::printf("%s_red_commands_per_min: %.1f\n", prefix.c_str(), issued[0] / minutes);
    }
  }
  return 0;
}
