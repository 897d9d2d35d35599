// Core tests for aip::Tracker and the tracked puppet drive, on the real arena with tracker models
// written by tests/python/tracker_fixture.py (a zero-residual tracker and models to refuse).
// tests/python/test_core_cpp.py writes them and runs this binary with AIP_TRACKER_DIR,
// AIP_ARENA_XML and AIP_PUPPET_CLIPS set.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "core/arena.h"
#include "core/policy.h"
#include "core/puppet.h"
#include "core/tracker.h"

namespace {

std::string env(const char* p_name) {
  const char* v = std::getenv(p_name);
  return v ? v : "";
}

#define REQUIRE_TRACKER_FIXTURES()                                                                        \
  if (env("AIP_TRACKER_DIR").empty() || env("AIP_ARENA_XML").empty() || env("AIP_PUPPET_CLIPS").empty()) \
    GTEST_SKIP() << "AIP_TRACKER_DIR / AIP_ARENA_XML / AIP_PUPPET_CLIPS not set (run through pytest)";

std::string fixture(const char* p_file) { return env("AIP_TRACKER_DIR") + "/" + p_file; }

std::unique_ptr<aip::Arena> load_arena() {
  std::string error;
  auto arena = aip::Arena::load_file(env("AIP_ARENA_XML"), &error);
  EXPECT_NE(arena, nullptr) << error;
  return arena;
}

TEST(TrackerModel, ZeroResidualGivesTheNextReferenceFrameClipped) {
  REQUIRE_TRACKER_FIXTURES();
  auto arena = load_arena();
  ASSERT_NE(arena, nullptr);
  std::string error;
  auto tracker = aip::Tracker::load(fixture("tracker_zero.onnx"), arena->contract(), &error);
  ASSERT_NE(tracker, nullptr) << error;
  EXPECT_EQ(tracker->ref_offsets(), (std::vector<int>{1, 2, 8}));
  EXPECT_EQ(tracker->decimation(), arena->policy_decimation());
  const aip::PolicyContract c = arena->contract();
  aip::RawState self;
  arena->gather(0, &self);
  // Reference frames with hinge angles beyond the ctrl range on both sides.
  std::vector<double> ref(size_t(3 * c.nq));
  for (size_t i = 0; i < ref.size(); ++i) ref[i] = 2.5 * std::sin(0.7 * double(i));
  std::vector<double> ctrl;
  ASSERT_TRUE(tracker->act(self, ref, &ctrl, &error)) << error;
  ASSERT_EQ(ctrl.size(), size_t(c.nu));
  const aip::FighterLayout& L = arena->layout(0);
  int clipped = 0;
  for (int i = 0; i < c.nu; ++i) {
    const double want = std::clamp(ref[size_t(7 + i)], L.ctrl_low[size_t(i)], L.ctrl_high[size_t(i)]);
    EXPECT_NEAR(ctrl[size_t(i)], want, 1e-6) << "actuator " << i;
    clipped += want != ref[size_t(7 + i)];
  }
  EXPECT_GT(clipped, 0);
  // A reference of the wrong size is refused, not read past its end.
  ref.resize(size_t(2 * c.nq));
  EXPECT_FALSE(tracker->act(self, ref, &ctrl, &error));
  EXPECT_NE(error.find("tracker input ref_qpos got 70 values"), std::string::npos) << error;
}

TEST(TrackerModel, KindsAreRefusedBothWaysWithTheReason) {
  REQUIRE_TRACKER_FIXTURES();
  auto arena = load_arena();
  ASSERT_NE(arena, nullptr);
  std::string error;
  EXPECT_EQ(aip::Policy::load(fixture("tracker_zero.onnx"), arena->contract(), &error), nullptr);
  EXPECT_NE(error.find("is a tracker (aip/kind = tracker): load it as the fighter's tracker, not its policy"), std::string::npos) << error;
  EXPECT_NE(error.find("tracker_zero.onnx"), std::string::npos) << error;
  EXPECT_EQ(aip::Tracker::load(fixture("fighter.onnx"), arena->contract(), &error), nullptr);
  EXPECT_NE(error.find("is a fighter policy (aip/kind = fighter): load it as the fighter's policy, not its tracker"), std::string::npos)
      << error;
  EXPECT_EQ(aip::Tracker::load(fixture("fighter_no_kind.onnx"), arena->contract(), &error), nullptr);
  EXPECT_NE(error.find("is a fighter policy (no aip/kind, as in older exports)"), std::string::npos) << error;
  // Both fighters are good policies: aip/kind = fighter, or no aip/kind at all.
  EXPECT_NE(aip::Policy::load(fixture("fighter.onnx"), arena->contract(), &error), nullptr) << error;
  EXPECT_NE(aip::Policy::load(fixture("fighter_no_kind.onnx"), arena->contract(), &error), nullptr) << error;
}

TEST(TrackerModel, MismatchedTrackersAreRefusedWithTheReason) {
  REQUIRE_TRACKER_FIXTURES();
  auto arena = load_arena();
  ASSERT_NE(arena, nullptr);
  const struct { const char* file; const char* reason; } cases[] = {
      {"tracker_wrong_frames.onnx", "input 'ref_qpos' has shape [1, 3, 35], expected [1, 2, 35] (one frame of 35 per aip/ref_offsets entry: '1 2')"},
      {"tracker_bad_offsets.onnx", "metadata aip/ref_offsets is '1 soon 8', expected policy steps ahead"},
      {"tracker_unknown_kind.onnx", "metadata aip/kind is 'coach', expected 'fighter', 'tracker' or 'commander'"},
      {"missing.onnx", "file not found"},
  };
  for (const auto& c : cases) {
    std::string error;
    EXPECT_EQ(aip::Tracker::load(fixture(c.file), arena->contract(), &error), nullptr) << c.file;
    EXPECT_NE(error.find(c.reason), std::string::npos) << c.file << ": " << error;
  }
  // Another arena: the same refusal as a policy's.
  aip::PolicyContract other = arena->contract();
  other.arena_sha256 = std::string(64, '0');
  std::string error;
  EXPECT_EQ(aip::Tracker::load(fixture("tracker_zero.onnx"), other, &error), nullptr);
  EXPECT_NE(error.find("another arena model"), std::string::npos) << error;
}

// --- the tracked drive ------------------------------------------------------------------------

// Blue as the player's puppet on the tracked drive with p_tracker; red passive, moved 4 m away so
// that blue is alone (unhit, unpushed).
std::unique_ptr<aip::Arena> tracked_arena(const char* p_tracker) {
  auto arena = load_arena();
  if (!arena) return nullptr;
  std::string error;
  auto clips = aip::load_puppet_clips(env("AIP_PUPPET_CLIPS"), &error);
  EXPECT_NE(clips, nullptr) << error;
  auto tracker = aip::Tracker::load(fixture(p_tracker), arena->contract(), &error);
  EXPECT_NE(tracker, nullptr) << error;
  if (!clips || !tracker) return nullptr;
  const int blue = 1;
  arena->set_puppet(blue, std::make_unique<aip::Puppet>(std::move(*clips), int(arena->layout(blue).qpos_index.size())));
  arena->set_tracker(blue, std::move(tracker));
  EXPECT_TRUE(arena->set_puppet_drive(blue, aip::PuppetDrive::kTracked, &error)) << error;
  EXPECT_TRUE(arena->set_mode(blue, aip::ControlMode::kPuppet, &error)) << error;
  mjData* d = arena->world().data();
  d->qpos[arena->layout(0).qpos_index[0]] -= 4.0;
  arena->world().forward_kinematics();
  return arena;
}

// Largest distance (m) between blue's bodies and where the pose p_pose (nq values) puts them.
double distance_to_pose(aip::Arena& p_arena, const double* p_pose, mjData* p_scratch) {
  const mjModel* m = p_arena.world().model();
  const mjData* d = p_arena.world().data();
  const aip::FighterLayout& L = p_arena.layout(1);
  std::copy(d->qpos, d->qpos + m->nq, p_scratch->qpos);
  const double* pose = p_pose;
  for (size_t i = 0; i < L.qpos_index.size(); ++i) p_scratch->qpos[L.qpos_index[i]] = pose[i];
  mj_kinematics(m, p_scratch);
  double worst = 0;
  for (int b : L.body_ids) {
    const double* a = d->xpos + 3 * b;
    const double* r = p_scratch->xpos + 3 * b;
    worst = std::max(worst, std::sqrt((a[0] - r[0]) * (a[0] - r[0]) + (a[1] - r[1]) * (a[1] - r[1]) + (a[2] - r[2]) * (a[2] - r[2])));
  }
  return worst;
}

// A zero-residual tracker is PD control on the clip with no balance of its own: from the stand
// keyframe in guard it stays up for a while, then topples (measured: 1.7 s with the demo's first
// guard clip, 2.2 s for the stand keyframe's own targets held passively). The test holds it to
// what it does, and prints how long it stays up.
TEST(TrackedDrive, ZeroResidualTrackerFollowsTheGuardAndStaysUpAWhile) {
  REQUIRE_TRACKER_FIXTURES();
  auto arena = tracked_arena("tracker_zero.onnx");
  ASSERT_NE(arena, nullptr);
  const mjModel* m = arena->world().model();
  mjData* d = arena->world().data();
  const aip::FighterLayout& L = arena->layout(1);
  std::string error;
  ASSERT_TRUE(arena->puppet(1)->command("guard", &error)) << error;
  EXPECT_EQ(arena->puppet_drive(1), aip::PuppetDrive::kTracked);

  // The first policy step's ctrl: the puppet's pose one policy step ahead, clipped.
  const double dt = arena->world().timestep();
  const int decimation = arena->policy_decimation();
  std::vector<double> next(L.qpos_index.size());
  arena->puppet(1)->peek(decimation * dt, dt, next.data());
  ASSERT_FALSE(arena->tick(1, &error).diverged) << error;
  for (size_t i = 0; i < L.actuator_ids.size(); ++i)
    EXPECT_NEAR(d->ctrl[L.actuator_ids[i]], std::clamp(next[7 + i], L.ctrl_low[i], L.ctrl_high[i]), 1e-6) << "actuator " << i;

  // The same clip against blue left passive (holding the stand keyframe's targets): how far a
  // body that does not follow it ends up from it.
  auto passive = load_arena();
  ASSERT_NE(passive, nullptr);
  passive->world().data()->qpos[passive->layout(0).qpos_index[0]] -= 4.0;
  passive->world().forward_kinematics();
  aip::Puppet clip(*arena->puppet(1));

  // Near the clip's pose at first (the clip blends in from where the body stands), nearer than a
  // passive body over the first 0.5 s, never held by outside forces, and up for a while.
  mjData* scratch = mj_makeData(m);
  const int substeps = 2;
  const double tick_s = substeps * dt;
  double first_fall_s = -1, worst_first = 0, worst_half_s = 0, t = dt, applied = 0;
  double sum_tracked = 0, sum_passive = 0;
  std::vector<double> q(L.qpos_index.size()), v(L.qvel_index.size());
  clip.advance(dt, q.data(), v.data());
  const double limit_s = 20.0;
  while (t < limit_s) {
    const aip::TickStats stats = arena->tick(substeps, &error);
    ASSERT_FALSE(stats.diverged) << error;
    t += tick_s;
    for (int b : arena->layout(1).body_ids)
      for (int k = 0; k < 6; ++k) applied = std::max(applied, std::fabs(d->xfrc_applied[6 * b + k]));
    const double gap = distance_to_pose(*arena, arena->puppet(1)->pose(), scratch);
    if (t <= decimation * dt + 1e-9) worst_first = std::max(worst_first, gap);
    if (t <= 0.5) {
      worst_half_s = std::max(worst_half_s, gap);
      passive->tick(substeps, &error);
      for (int s = 0; s < substeps; ++s) clip.advance(dt, q.data(), v.data());
      sum_tracked += gap;
      sum_passive += distance_to_pose(*passive, clip.pose(), scratch);
    }
    if (arena->fallen(1)) {
      first_fall_s = t;
      break;
    }
  }
  mj_deleteData(scratch);
  EXPECT_EQ(arena->mode(1), aip::ControlMode::kPuppet) << arena->take_fighter_error(1);
  // Within the first policy step the clip's gloves already rise toward its guard at about 2 m/s
  // (the 0.2 s blend from the stand pose): measured 4.9 cm.
  EXPECT_LT(worst_first, 0.07) << "body positions off the puppet's pose in the first policy step (m)";
  // The library's guard (aip.motion.puppet) moves little, so a passive body is a close second
  // (2026-12-22: the largest body offset over 0.5 s, 15.1 cm on average against 15.9).
  EXPECT_LT(sum_tracked, sum_passive) << "the tracked body follows the clip no better than a passive one";
  EXPECT_TRUE(first_fall_s < 0 || first_fall_s >= 1.5) << "fell after " << first_fall_s << " s";
  EXPECT_EQ(applied, 0.0) << "gravity is not cancelled on a tracked fighter, nor its root held";
  const double samples = std::floor(0.5 / tick_s);
  std::printf("[ tracked ] zero-residual tracker, guard from the stand keyframe: largest body offset from the clip "
              "%.1f cm in the first policy step, %.1f cm in 0.5 s (mean %.1f cm; passive %.1f cm); %s %.2f s\n",
              100 * worst_first, 100 * worst_half_s, 100 * sum_tracked / samples, 100 * sum_passive / samples,
              first_fall_s < 0 ? "still up after" : "fell after", first_fall_s < 0 ? limit_s : first_fall_s);
}

TEST(TrackedDrive, AFallIsAKnockdownAndTheBoutResets) {
  REQUIRE_TRACKER_FIXTURES();
  auto arena = tracked_arena("tracker_zero.onnx");
  ASSERT_NE(arena, nullptr);
  mjData* d = arena->world().data();
  const aip::FighterLayout& L = arena->layout(1);
  const double stand_x = d->qpos[L.qpos_index[0]];
  std::string error;
  // A hard shove sideways at the pelvis topples it: the tracker gets no help to stay up.
  bool down = false;
  for (int i = 0; i < 600 && !down; ++i) {
    d->xfrc_applied[6 * L.body_ids[0] + 1] = i < 30 ? 900.0 : 0.0;
    arena->tick(1, &error);
    down = arena->fallen(1);
  }
  d->xfrc_applied[6 * L.body_ids[0] + 1] = 0.0;
  ASSERT_TRUE(down) << "a shoved tracked boxer should go down";
  const int bouts = arena->bout_count();
  arena->reset_bout();
  EXPECT_EQ(arena->bout_count(), bouts + 1);
  EXPECT_FALSE(arena->fallen(1));
  EXPECT_EQ(arena->mode(1), aip::ControlMode::kPuppet);
  EXPECT_EQ(arena->puppet_drive(1), aip::PuppetDrive::kTracked);
  EXPECT_NEAR(arena->puppet(1)->pose()[0], stand_x, 1e-9);  // the clip starts again where the body stands
  ASSERT_FALSE(arena->tick(8, &error).diverged) << error;
}

TEST(TrackedDrive, TrackerFailingAtRunTimeLeavesTheFighterPassiveWithTheReason) {
  REQUIRE_TRACKER_FIXTURES();
  auto arena = tracked_arena("tracker_nan.onnx");
  ASSERT_NE(arena, nullptr);
  std::string error;
  EXPECT_FALSE(arena->tick(8, &error).diverged) << error;
  EXPECT_EQ(arena->mode(1), aip::ControlMode::kPassive);
  const std::string why = arena->take_fighter_error(1);
  EXPECT_NE(why.find("tracker '"), std::string::npos) << why;
  EXPECT_NE(why.find("non-finite ctrl; the fighter is passive now"), std::string::npos) << why;
  for (int i = 0; i < arena->world().model()->nu; ++i) EXPECT_TRUE(std::isfinite(arena->world().data()->ctrl[i]));
}

TEST(TrackedDrive, RemovingTheTrackerFallsBackToThePhysicalDrive) {
  REQUIRE_TRACKER_FIXTURES();
  auto arena = tracked_arena("tracker_zero.onnx");
  ASSERT_NE(arena, nullptr);
  arena->set_tracker(1, nullptr);
  EXPECT_EQ(arena->puppet_drive(1), aip::PuppetDrive::kPhysical);
  EXPECT_NE(arena->take_fighter_error(1).find("lost its tracker"), std::string::npos);
  std::string error;
  EXPECT_FALSE(arena->tick(8, &error).diverged) << error;
  EXPECT_EQ(arena->mode(1), aip::ControlMode::kPuppet);
}

}  // namespace

// --- parity with the tracker exporter ---------------------------------------------------------
// export/export_tracker.py writes DIR/tracker.onnx and DIR/parity/tracker_{states,rollout}.txt;
// tests/python/test_core_tracker_parity.py exports a smoke-trained tracker and runs these with
// AIP_TRACKER_EXPORT_DIR and AIP_ARENA_XML set.

namespace {

#define REQUIRE_TRACKER_EXPORT()                                                  \
  if (env("AIP_TRACKER_EXPORT_DIR").empty() || env("AIP_ARENA_XML").empty())     \
    GTEST_SKIP() << "AIP_TRACKER_EXPORT_DIR / AIP_ARENA_XML not set (run through pytest)";

TEST(TrackerParity, CtrlMatchesTheExporterOnItsStates) {
  REQUIRE_TRACKER_EXPORT();
  auto arena = load_arena();
  ASSERT_NE(arena, nullptr);
  std::string error;
  const std::string dir = env("AIP_TRACKER_EXPORT_DIR");
  auto tracker = aip::Tracker::load(dir + "/tracker.onnx", arena->contract(), &error);
  ASSERT_NE(tracker, nullptr) << error;
  const aip::PolicyContract c = arena->contract();
  std::ifstream in(dir + "/parity/tracker_states.txt");
  std::string line, magic, version;
  ASSERT_TRUE(std::getline(in, line));
  std::istringstream head(line);
  int count = 0, frames = 0;
  head >> magic >> version >> count >> frames;
  ASSERT_EQ(magic, "aip-tracker-parity") << line;
  ASSERT_EQ(size_t(frames), tracker->ref_offsets().size());
  double worst = 0;
  int cases = 0;
  while (std::getline(in, line)) {
    std::istringstream row(line);
    aip::RawState self;
    auto read = [&](std::vector<float>* r, size_t n) {
      r->resize(n);
      for (float& v : *r) row >> v;
    };
    read(&self.qpos, size_t(c.nq));
    read(&self.qvel, size_t(c.nv));
    read(&self.xpos, size_t(3 * c.nbody));
    std::vector<float> ref_f, expected;
    read(&ref_f, size_t(frames * c.nq));
    read(&expected, size_t(c.nu));
    ASSERT_FALSE(row.fail()) << "short fixture line";
    const std::vector<double> ref(ref_f.begin(), ref_f.end());
    std::vector<double> ctrl;
    ASSERT_TRUE(tracker->act(self, ref, &ctrl, &error)) << error;
    for (int i = 0; i < c.nu; ++i) worst = std::max(worst, std::fabs(ctrl[size_t(i)] - double(expected[size_t(i)])));
    ++cases;
  }
  EXPECT_EQ(cases, count);
  EXPECT_LE(worst, 1e-5) << "largest ctrl difference over " << cases << " cases";
  std::printf("[ parity ] tracker ctrl over %d cases: max |dctrl| = %.3e\n", cases, worst);
}

TEST(TrackerParity, ClosedLoopOnTheStandPoseMatchesTheExporter) {
  REQUIRE_TRACKER_EXPORT();
  auto arena = load_arena();
  ASSERT_NE(arena, nullptr);
  std::string error;
  const std::string dir = env("AIP_TRACKER_EXPORT_DIR");
  auto tracker = aip::Tracker::load(dir + "/tracker.onnx", arena->contract(), &error);
  ASSERT_NE(tracker, nullptr) << error;
  std::ifstream in(dir + "/parity/tracker_rollout.txt");
  std::string header;
  ASSERT_TRUE(std::getline(in, header));
  std::istringstream h(header);
  std::string magic, version;
  int steps = 0, substeps = 0, nbody = 0;
  h >> magic >> version >> steps >> substeps >> nbody;
  ASSERT_EQ(magic, "aip-tracker-rollout");
  ASSERT_EQ(nbody, arena->world().body_count());
  ASSERT_EQ(substeps, tracker->decimation());
  // Both boxers track their own stand pose from the stand keyframe: every reference frame the
  // keyframe's qpos (float32, as the exporter gave it).
  arena->reset_bout();
  mjData* d = arena->world().data();
  const size_t frames = tracker->ref_offsets().size();
  std::vector<std::vector<double>> stand(size_t(arena->fighter_count()));
  for (int f = 0; f < arena->fighter_count(); ++f)
    for (size_t k = 0; k < frames; ++k)
      for (int i : arena->layout(f).qpos_index) stand[size_t(f)].push_back(double(float(d->qpos[i])));
  double worst = 0;
  for (int s = 0; s < steps; ++s) {
    std::vector<std::vector<double>> ctrls(stand.size());
    for (int f = 0; f < arena->fighter_count(); ++f) {
      aip::RawState self;
      arena->gather(f, &self);
      ASSERT_TRUE(tracker->act(self, stand[size_t(f)], &ctrls[size_t(f)], &error)) << error;
    }
    for (int f = 0; f < arena->fighter_count(); ++f)
      for (size_t i = 0; i < ctrls[size_t(f)].size(); ++i) d->ctrl[arena->layout(f).actuator_ids[i]] = ctrls[size_t(f)][i];
    ASSERT_TRUE(arena->world().step(substeps, &error)) << error;
    std::string line;
    ASSERT_TRUE(std::getline(in, line));
    std::istringstream row(line);
    for (int i = 0; i < 3 * nbody; ++i) {
      double v;
      row >> v;
      worst = std::max(worst, std::fabs(v - d->xpos[i]));
    }
  }
  EXPECT_LE(worst, 1e-3) << "largest body position difference over the rollout (m)";
  std::printf("[ parity ] tracker, %d policy steps closed loop on the stand pose: max |dx| = %.3e m\n", steps, worst);
}

}  // namespace
