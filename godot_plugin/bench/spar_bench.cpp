// Spar benchmark: the red boxer on its ONNX policy against the blue boxer as the player's puppet,
// played by a fixed script of steps and punches (the demo's `--autoplay` script, turning toward
// the opponent as the demo's auto-face does), once for each puppet drive; and, for comparison,
// against blue on its own policy (watch mode) and against a puppet that only stands in guard.
// Prints `name: value` lines per case: knockdowns (and those within 1 s of a hit taken) and hits
// landed per minute for each boxer, how far apart they stand and, for the physical drive, how
// far the puppet's body trails its clip.
//
//   spar_bench ARENA_XML POLICY_DIR PUPPET_CLIPS [SECONDS] [SEEDS] [--assist S,S,...] [--spar-red ONNX]
//
// --assist repeats the spar cases (not watch mode) with the red AI's balance assist at each
// strength S (Arena::set_balance_assist); the demo's spar mode uses one of them. --spar-red
// repeats the assisted cases once more with red on that policy (the demo's policies/spar/red.onnx).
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
#include "core/policy.h"
#include "core/puppet.h"

namespace {

struct Entry {
  const char* command;
  double hold_s;  // a step is repeated while held; 0: one tap
  double next_s;  // until the next entry starts
};

// The demo's autoplay script (demo_project/scenes/autoplay.gd), as puppet commands.
const Entry kScript[] = {
    {"step_forward", 0.7, 0.8}, {"jab", 0, 0.5},         {"cross", 0, 0.8}, {"step_back", 0.5, 0.6},
    {"hook", 0, 0.9},           {"step_left", 0.6, 0.7}, {"jab", 0, 0.45},  {"jab", 0, 0.7},
    {"dodge", 0, 0.9},          {"step_right", 0.6, 0.7}, {"step_forward", 0.4, 0.5}, {"cross", 0, 1.0},
};
constexpr int kScriptSize = int(sizeof(kScript) / sizeof(kScript[0]));

bool is_strike(const std::string& p_command) {
  return p_command == "jab" || p_command == "cross" || p_command == "hook" || p_command == "dodge";
}

double heading(const double* p_quat) {
  const double w = p_quat[0], x = p_quat[1], y = p_quat[2], z = p_quat[3];
  return std::atan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z));
}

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

// One bout sequence of p_seconds.
void spar(aip::Arena& p_arena, Opponent p_opponent, aip::PuppetDrive p_drive, double p_seconds, int p_seed, Figures* r_out) {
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
  const int substeps = 2;  // a 60 Hz game tick of 120 Hz physics
  const double tick_s = substeps * p_arena.world().timestep();
  int index = p_seed % kScriptSize;
  double t = 0, next = 0.5, release = -1;
  double last_hit_taken[2] = {-1e9, -1e9};
  std::string held;
  while (t < p_seconds) {
    // The player's input, as PlayerInput turns it into commands.
    if (t >= release) held.clear();
    if (scripted && t >= next) {
      const Entry& e = kScript[index];
      index = (index + 1) % kScriptSize;
      if (is_strike(e.command)) {
        P.command(e.command, &error);
      } else {
        held = e.command;
      }
      release = t + std::max(e.hold_s, tick_s * 0.5);
      next = t + e.next_s;
    }
    if (!held.empty() && !is_strike(P.current_command()) && P.current_command() != held) P.command(held, &error);
    const double* qp = d->qpos + Lp.qpos_index[0];
    const double* qa = d->qpos + La.qpos_index[0];
    const double wanted = std::atan2(qa[1] - qp[1], qa[0] - qp[0]);
    const double err = std::remainder(wanted - heading(d->qpos + Lp.qpos_index[3]), 2 * M_PI);
    P.turn_rate = std::clamp(err * 3.0, -2.5, 2.5);

    p_arena.tick(substeps, &error);
    t += tick_s;
    for (const aip::HitEvent& h : p_arena.hits()) {
      r_out->hits[h.attacker] += 1;
      last_hit_taken[h.target] = t;
    }
    const double* rp = d->qpos + Lp.qpos_index[0];
    const double* ra = d->qpos + La.qpos_index[0];
    r_out->distance_sum += std::hypot(rp[0] - ra[0], rp[1] - ra[1]);
    const double lag = std::hypot(P.pose()[0] - rp[0], P.pose()[1] - rp[1]);
    r_out->lag_sum += lag;
    r_out->lag_max = std::max(r_out->lag_max, lag);
    r_out->samples += 1;
    bool down = false;
    for (int f = 0; f < 2; ++f)
      if (p_arena.fallen(f)) {
        r_out->falls[f] += 1;
        if (t - last_hit_taken[f] <= kAfterHitS) r_out->falls_after_hit[f] += 1;
        down = true;
      }
    if (down) {
      new_bout(p_arena, &rng);
      last_hit_taken[0] = last_hit_taken[1] = -1e9;
    }
  }
  r_out->seconds += t;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args;
  std::vector<double> assists;
  std::string spar_red;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--spar-red" && i + 1 < argc) {
      spar_red = argv[++i];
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
    std::fprintf(stderr, "usage: %s ARENA_XML POLICY_DIR PUPPET_CLIPS [SECONDS] [SEEDS] [--assist S,S,...] [--spar-red ONNX]\n", argv[0]);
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
  if (!clips) {
    std::fprintf(stderr, "spar_bench: %s\n", error.c_str());
    return 1;
  }
  arena->set_puppet(1, std::make_unique<aip::Puppet>(std::move(*clips), int(arena->layout(1).qpos_index.size())));
  std::printf("spar_seconds_per_drive: %.0f (%d spars of %.0f s)\n", seconds * seeds, seeds, seconds);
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
  // The demo's spar policy for red, where given: the assisted cases use it.
  std::unique_ptr<aip::Policy> spar_policy;
  if (!spar_red.empty()) {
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
    const bool scripted = c.opponent == Opponent::kScripted;
    arena->set_balance_assist(0, aip::BalanceAssist{c.assist});
    Figures fig;
    for (int s = 0; s < seeds; ++s) spar(*arena, c.opponent, drive, seconds, s * 5, &fig);
    const double minutes = fig.seconds / 60.0;
    const std::string label = c.label;
    const char* name = label.c_str();
    std::printf("%s_red_knockdowns_per_min: %.2f\n", name, fig.falls[0] / minutes);
    std::printf("%s_red_knockdowns_after_a_hit_per_min: %.2f\n", name, fig.falls_after_hit[0] / minutes);
    std::printf("%s_blue_knockdowns_per_min: %.2f\n", name, fig.falls[1] / minutes);
    std::printf("%s_red_hits_per_min: %.1f\n", name, fig.hits[0] / minutes);
    std::printf("%s_blue_hits_per_min: %.1f\n", name, fig.hits[1] / minutes);
    std::printf("%s_mean_distance_m: %.2f\n", name, fig.distance_sum / double(fig.samples));
    if (drive == aip::PuppetDrive::kPhysical && scripted)
      std::printf("%s_puppet_lag_cm: mean %.1f, max %.1f\n", name, 100 * fig.lag_sum / double(fig.samples),
                  100 * fig.lag_max);
  }
  return 0;
}
