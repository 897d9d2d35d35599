// Closed loop of commanded fighters, trainer against runtime: both boxers of the trainer's
// environment chose clip-player commands by their commanders and followed them by the tracker
// (tests/python/commanded_fixture.py: the setting and the file format); here the core's Arena
// plays the same bout in ControlMode::kCommanded with the ONNX exports, in game ticks of
// rules::kGameTickSubsteps physics steps as the glue runs it, and must choose the same actions and
// reach the same state. tests/python/test_commanded_parity.py writes the fixture and runs this
// with AIP_COMMANDED_DIR, AIP_ARENA_XML, AIP_PUPPET_CLIPS and AIP_TRACKER_ONNX set.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "aip_rules.gen.h"
#include "core/arena.h"
#include "core/commander.h"
#include "core/puppet.h"
#include "core/tracker.h"

namespace {

std::string env(const char* p_name) {
  const char* v = std::getenv(p_name);
  return v ? v : "";
}

constexpr double kToleranceQpos = 1e-5;  // torch against ONNX Runtime: float32 differences only

TEST(CommandedParity, ActionsAndStateMatchTheTrainersCommandedPair) {
  const std::string dir = env("AIP_COMMANDED_DIR");
  if (dir.empty() || env("AIP_ARENA_XML").empty() || env("AIP_PUPPET_CLIPS").empty() || env("AIP_TRACKER_ONNX").empty())
    GTEST_SKIP() << "AIP_COMMANDED_DIR / AIP_ARENA_XML / AIP_PUPPET_CLIPS / AIP_TRACKER_ONNX not set (run through pytest)";
  std::string error;
  auto arena = aip::Arena::load_file(env("AIP_ARENA_XML"), &error);
  ASSERT_NE(arena, nullptr) << error;
  auto clips = aip::load_puppet_clips(env("AIP_PUPPET_CLIPS"), &error);
  ASSERT_NE(clips, nullptr) << error;

  std::ifstream in(dir + "/commanded_rollout.txt");
  std::string header;
  ASSERT_TRUE(std::getline(in, header)) << dir << "/commanded_rollout.txt missing";
  std::istringstream h(header);
  std::string magic;
  int version = 0, steps = 0, substeps = 0, nq = 0, decision_steps = 0, fighters = 0;
  h >> magic >> version >> steps >> substeps >> nq >> decision_steps >> fighters;
  ASSERT_EQ(magic, "aip-commanded-rollout") << header;
  ASSERT_EQ(version, 1) << header;
  const mjModel* m = arena->world().model();
  const mjData* d = arena->world().data();
  ASSERT_EQ(nq, m->nq);
  ASSERT_EQ(fighters, arena->fighter_count());

  // Every body at the stand keyframe at rest; each fighter commanded, its clips reset to its pose.
  arena->reset_bout();
  for (int f = 0; f < fighters; ++f) {
    const aip::FighterLayout& L = arena->layout(f);
    auto commander = aip::Commander::load(dir + "/" + L.name + "_commander.onnx", arena->contract(), &error);
    ASSERT_NE(commander, nullptr) << error;
    ASSERT_EQ(commander->decision_steps(), decision_steps);
    ASSERT_EQ(commander->decimation(), substeps);
    arena->set_commander(f, std::move(commander));
    auto tracker = aip::Tracker::load(env("AIP_TRACKER_ONNX"), arena->contract(), &error);
    ASSERT_NE(tracker, nullptr) << error;
    arena->set_tracker(f, std::move(tracker));
    arena->set_puppet(f, std::make_unique<aip::Puppet>(*clips, int(L.qpos_index.size())));
    ASSERT_TRUE(arena->set_mode(f, aip::ControlMode::kCommanded, &error)) << error;
  }

  const int tick = int(std::lround(aip::rules::kGameTickSubsteps));
  const double policy_dt = substeps * m->opt.timestep;
  const int step_half = int(std::lround(0.5 / policy_dt)), step_one = int(std::lround(1.0 / policy_dt));
  double worst = 0, at_half = -1, at_one = -1, last = 0;
  int worst_step = -1, decisions = 0, commands_issued = 0;
  std::vector<int> counted(size_t(fighters), 0);
  for (int s = 1; s <= steps; ++s) {
    for (int k = 0; k < substeps / tick; ++k) {
      arena->tick(tick, &error);
      ASSERT_TRUE(error.empty()) << error;
    }
    std::string line;
    ASSERT_TRUE(std::getline(in, line)) << "the fixture ends after " << s - 1 << " of " << steps << " policy steps";
    std::istringstream row(line);
    for (int f = 0; f < fighters; ++f) {
      ASSERT_TRUE(arena->take_fighter_error(f).empty());
      int want = 0;
      ASSERT_TRUE(bool(row >> want));
      // the core decides exactly where the trainer did (a decision step, and with commit_moves a
      // clip player in its guard)
      ASSERT_EQ(arena->decision_count(f) - counted[size_t(f)], want >= 0 ? 1 : 0)
          << "fighter " << arena->layout(f).name << " at policy step " << s - 1;
      counted[size_t(f)] = arena->decision_count(f);
      if (want < 0) continue;
      ++decisions;
      commands_issued += want != aip::Commander::kKeep;
      ASSERT_EQ(arena->last_action(f), want) << "fighter " << arena->layout(f).name << " at policy step " << s - 1;
    }
    double step_worst = 0;
    for (int i = 0; i < nq; ++i) {
      double v = 0;
      ASSERT_TRUE(bool(row >> v)) << "short fixture line " << s;
      step_worst = std::max(step_worst, std::fabs(v - d->qpos[i]));
    }
    if (step_worst > worst) worst = step_worst, worst_step = s;
    if (s == step_half) at_half = step_worst;
    if (s == step_one) at_one = step_worst;
    last = step_worst;
  }
  std::printf("[ parity ] commanded pair, %d policy steps (%.2f s), %d decisions (%d commands) equal: max |dqpos| at 0.5 s "
              "%.3e, at 1 s %.3e, at the end %.3e; over the rollout %.3e (policy step %d)\n",
              steps, steps * policy_dt, decisions, commands_issued, at_half, at_one, last, worst, worst_step);
  EXPECT_GT(commands_issued, 0) << "a comparison in which no command is issued tells nothing";
  EXPECT_LE(worst, kToleranceQpos) << "largest qpos difference over the rollout, at policy step " << worst_step;
}

}  // namespace
