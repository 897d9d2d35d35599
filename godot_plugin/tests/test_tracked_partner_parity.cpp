// Closed loop of the tracked drive, trainer against runtime: the trainer's tracked partner
// (trainer/aip/tracked_partner.py, its tracker in torch) played the demo's script from the stand
// keyframe and wrote every body position after each policy step
// (tests/python/tracked_partner_fixture.py: the setting and the file format); here the core's
// Arena plays the same bout with PuppetDrive::kTracked, the tracker's ONNX export and the core's
// command player, and must reproduce the positions. tests/python/test_tracked_partner_parity.py
// writes the fixture and runs this with AIP_TRACKED_PARTNER_DIR, AIP_ARENA_XML and AIP_PUPPET_CLIPS set.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "core/arena.h"
#include "core/command_player.h"
#include "core/puppet.h"
#include "core/tracker.h"

namespace {

std::string env(const char* p_name) {
  const char* v = std::getenv(p_name);
  return v ? v : "";
}

constexpr double kRedShiftYM = 20.0;  // red out of the way, as the fixture moves it
constexpr double kToleranceM = 1e-3;  // torch against ONNX Runtime: float32 differences only

TEST(TrackedPartnerParity, BodyPositionsMatchTheTrainersTrackedPartner) {
  const std::string dir = env("AIP_TRACKED_PARTNER_DIR");
  if (dir.empty() || env("AIP_ARENA_XML").empty() || env("AIP_PUPPET_CLIPS").empty())
    GTEST_SKIP() << "AIP_TRACKED_PARTNER_DIR / AIP_ARENA_XML / AIP_PUPPET_CLIPS not set (run through pytest)";
  std::string error;
  auto arena = aip::Arena::load_file(env("AIP_ARENA_XML"), &error);
  ASSERT_NE(arena, nullptr) << error;
  auto tracker = aip::Tracker::load(dir + "/tracker.onnx", arena->contract(), &error);
  ASSERT_NE(tracker, nullptr) << error;
  auto clips = aip::load_puppet_clips(env("AIP_PUPPET_CLIPS"), &error);
  ASSERT_NE(clips, nullptr) << error;

  std::ifstream in(dir + "/tracked_partner_rollout.txt");
  std::string header;
  ASSERT_TRUE(std::getline(in, header)) << dir << "/tracked_partner_rollout.txt missing";
  std::istringstream h(header);
  std::string magic;
  int version = 0, steps = 0, substeps = 0, nbody = 0, tick_substeps = 0;
  h >> magic >> version >> steps >> substeps >> nbody >> tick_substeps;
  ASSERT_EQ(magic, "aip-tracked-partner-rollout") << header;
  ASSERT_EQ(version, 1) << header;
  ASSERT_EQ(nbody, arena->world().body_count());
  ASSERT_EQ(substeps, tracker->decimation());
  ASSERT_GT(tick_substeps, 0);
  ASSERT_EQ(substeps % tick_substeps, 0) << "a policy step of whole game ticks";

  const int red = arena->fighter_index("red"), blue = arena->fighter_index("blue");
  ASSERT_GE(red, 0);
  ASSERT_GE(blue, 0);
  // Every body at the stand keyframe, at rest; red 20 m along +y and passive.
  arena->reset_bout();
  const mjModel* m = arena->world().model();
  mjData* d = arena->world().data();
  std::fill(d->qvel, d->qvel + m->nv, 0.0);
  d->qpos[arena->layout(red).qpos_index[1]] += kRedShiftYM;
  mj_forward(m, d);
  ASSERT_TRUE(arena->set_mode(red, aip::ControlMode::kPassive, &error));
  // Blue: the tracked partner, its clips reset to its own pose.
  const aip::FighterLayout& Lb = arena->layout(blue);
  const aip::FighterLayout& Lr = arena->layout(red);
  arena->set_puppet(blue, std::make_unique<aip::Puppet>(*clips, int(Lb.qpos_index.size())));
  arena->set_tracker(blue, std::move(tracker));
  ASSERT_TRUE(arena->set_puppet_drive(blue, aip::PuppetDrive::kTracked, &error)) << error;
  ASSERT_TRUE(arena->set_mode(blue, aip::ControlMode::kPuppet, &error)) << error;
  aip::Puppet& puppet = *arena->puppet(blue);

  aip::ScriptPlayer player(aip::kDemoScript, 0);
  const double dt = arena->world().timestep();
  const double tick_s = tick_substeps * dt;
  // The partner's clock, as the trainer keeps it: one physics step added at a time.
  double t = 0;
  double worst = 0, at_half = -1, at_one = -1, last = 0;
  int worst_step = -1;
  const int step_half = int(std::lround(0.5 / (substeps * dt))), step_one = int(std::lround(1.0 / (substeps * dt)));
  for (int s = 1; s <= steps; ++s) {
    for (int k = 0; k < substeps / tick_substeps; ++k) {
      const double* opp = d->qpos + Lr.qpos_index[0];
      player.play(puppet, t, tick_s);
      aip::face(puppet, opp);
      arena->tick(tick_substeps, &error);
      ASSERT_TRUE(error.empty()) << error;
      ASSERT_TRUE(arena->take_fighter_error(blue).empty());
      for (int p = 0; p < tick_substeps; ++p) t += dt;
    }
    std::string line;
    ASSERT_TRUE(std::getline(in, line)) << "the fixture ends after " << s - 1 << " of " << steps << " policy steps";
    std::istringstream row(line);
    double step_worst = 0;
    for (int i = 0; i < 3 * nbody; ++i) {
      double v = 0;
      ASSERT_TRUE(bool(row >> v)) << "short fixture line " << s;
      step_worst = std::max(step_worst, std::fabs(v - d->xpos[i]));
    }
    if (step_worst > worst) {
      worst = step_worst;
      worst_step = s;
    }
    if (s == step_half) at_half = step_worst;
    if (s == step_one) at_one = step_worst;
    last = step_worst;
    ASSERT_FALSE(arena->fallen(blue)) << "the runtime's partner fell at policy step " << s << "; the trainer's did not";
  }
  std::printf("[ parity ] tracked partner, %d policy steps (%.2f s) closed loop: max |dx| at 0.5 s %.3e m, at 1 s %.3e m, "
              "at the end %.3e m; over the rollout %.3e m (policy step %d)\n",
              steps, steps * substeps * dt, at_half, at_one, last, worst, worst_step);
  EXPECT_LE(worst, kToleranceM) << "largest body position difference over the rollout (m), at policy step " << worst_step;
}

}  // namespace
