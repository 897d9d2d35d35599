// Runtime benchmark: the cost of one physics tick of the arena, MuJoCo substeps alone against the
// full tick with both fighters on their ONNX policies, on one core. Prints `name: value` lines.
//
//   runtime_bench ARENA_XML POLICY_DIR [TICKS] [SUBSTEPS]
//
// POLICY_DIR holds red.onnx and blue.onnx from export/export_onnx.py.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "core/arena.h"
#include "core/policy.h"

namespace {

double time_ticks(aip::Arena& p_arena, int p_ticks, int p_substeps, double* r_policy_us) {
  std::string error;
  p_arena.reset_bout();
  double policy = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < p_ticks; ++i) {
    const aip::TickStats s = p_arena.tick(p_substeps, &error);
    policy += s.policy_usec;
    if (p_arena.fallen(0) || p_arena.fallen(1)) p_arena.reset_bout();  // keep measuring standing boxers
  }
  const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  if (r_policy_us) *r_policy_us = policy / p_ticks;
  return us / p_ticks;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s ARENA_XML POLICY_DIR [TICKS] [SUBSTEPS]\n", argv[0]);
    return 2;
  }
  const int ticks = argc > 3 ? std::atoi(argv[3]) : 3000;
  const int substeps = argc > 4 ? std::atoi(argv[4]) : 2;  // 60 Hz game tick, 120 Hz physics
  std::string error;
  auto arena = aip::Arena::load_file(argv[1], &error);
  if (!arena) {
    std::fprintf(stderr, "runtime_bench: %s\n", error.c_str());
    return 1;
  }
  for (int f = 0; f < arena->fighter_count(); ++f) {
    auto policy = aip::Policy::load(std::string(argv[2]) + "/" + arena->layout(f).name + ".onnx", arena->contract(), &error);
    if (!policy) {
      std::fprintf(stderr, "runtime_bench: %s\n", error.c_str());
      return 1;
    }
    arena->set_policy(f, std::move(policy));
  }
  // Warm-up, then MuJoCo alone (passive fighters hold their pose targets).
  time_ticks(*arena, 200, substeps, nullptr);
  const double physics_us = time_ticks(*arena, ticks, substeps, nullptr);
  for (int f = 0; f < arena->fighter_count(); ++f) arena->set_mode(f, aip::ControlMode::kPolicy, &error);
  time_ticks(*arena, 200, substeps, nullptr);
  double policy_us = 0;
  const double full_us = time_ticks(*arena, ticks, substeps, &policy_us);
  const int boxers = arena->fighter_count();
  const double budget_us = 1e6 / 60.0;
  std::printf("runtime_tick_substeps: %d\n", substeps);
  std::printf("runtime_physics_only_us_per_tick: %.1f\n", physics_us);
  std::printf("runtime_full_tick_us_per_tick: %.1f\n", full_us);
  std::printf("runtime_policy_us_per_tick: %.1f\n", policy_us);
  std::printf("runtime_full_over_physics: %.2f\n", full_us / physics_us);
  std::printf("runtime_boxers_per_60fps_tick_one_core: %d\n", int(budget_us / (full_us / boxers)));
  return 0;
}
