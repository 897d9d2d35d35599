// Core tests for aip::Arena and aip::Puppet on a small inline two-fighter model.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <vector>

#include "core/arena.h"
#include "core/puppet.h"

namespace {

// Two "fighters", each a free torso with a hinged arm ending in a glove, plus a foot.
std::string fighter_xml(const std::string& f, double x, double yaw_deg) {
  return "<body name='" + f + "/torso' pos='" + std::to_string(x) + " 0 1' euler='0 0 " + std::to_string(yaw_deg) + "'>"
         "<freejoint name='" + f + "/root'/>"
         "<geom name='" + f + "/torso' type='capsule' fromto='0 0 -0.3 0 0 0.3' size='0.15' mass='30'/>"
         "<body name='" + f + "/arm' pos='0.15 0 0.2'>"
         "<joint name='" + f + "/shoulder' type='hinge' axis='0 1 0' range='-1.5 1.5'/>"
         "<geom type='capsule' fromto='0 0 0 0.3 0 0' size='0.04' mass='2'/>"
         "<geom name='" + f + "/glove' type='sphere' pos='0.35 0 0' size='0.06' mass='0.5'/></body>"
         "<body name='" + f + "/foot' pos='0 0 -0.9'>"
         "<joint name='" + f + "/ankle' type='hinge' axis='0 1 0' range='-0.5 0.5'/>"
         "<geom name='" + f + "/foot' type='box' size='0.1 0.05 0.02' mass='1'/></body></body>";
}

std::string arena_xml() {
  return "<mujoco><option timestep='0.005'/><worldbody><geom name='floor' type='plane' size='5 5 0.1'/>" +
         fighter_xml("red", -0.5, 0) + fighter_xml("blue", 0.5, 180) +
         "</worldbody><actuator>"
         "<position name='red/shoulder' joint='red/shoulder' kp='50' ctrlrange='-1.5 1.5'/>"
         "<position name='red/ankle' joint='red/ankle' kp='50' ctrlrange='-0.5 0.5'/>"
         "<position name='blue/shoulder' joint='blue/shoulder' kp='50' ctrlrange='-1.5 1.5'/>"
         "<position name='blue/ankle' joint='blue/ankle' kp='50' ctrlrange='-0.5 0.5'/></actuator>"
         "<custom><text name='aip:fighters' data='red blue'/><text name='aip:bodies' data='torso arm foot'/>"
         "<text name='aip:joints' data='shoulder ankle'/><text name='aip:actuators' data='shoulder ankle'/>"
         "<text name='aip:foot_bodies' data='foot'/><text name='aip:torso_bodies' data='torso'/>"
         "<text name='aip:glove_geoms' data='glove'/><text name='aip:stand_key' data='stand'/></custom>"
         "<keyframe><key name='stand' qpos='-0.5 0 1 1 0 0 0 0 0  0.5 0 1 0 0 0 1 0 0' ctrl='0.2 0 -0.2 0'/></keyframe>"
         "</mujoco>";
}

TEST(Arena, LayoutsComeFromTheModelsCustomText) {
  std::string error;
  auto arena = aip::Arena::load_string(arena_xml(), &error);
  ASSERT_NE(arena, nullptr) << error;
  ASSERT_EQ(arena->fighter_count(), 2);
  EXPECT_EQ(arena->fighter_index("blue"), 1);
  const aip::FighterLayout& red = arena->layout(0);
  EXPECT_EQ(red.qpos_index.size(), 9u);  // 7 free + 2 hinges
  EXPECT_EQ(red.qvel_index.size(), 8u);
  EXPECT_EQ(red.body_ids.size(), 3u);
  EXPECT_EQ(red.actuator_ids.size(), 2u);
  EXPECT_EQ(red.glove_geom_ids.size(), 1u);
  EXPECT_DOUBLE_EQ(red.ctrl_low[0], -1.5);
  // Blue's qpos starts after red's 9 numbers.
  EXPECT_EQ(arena->layout(1).qpos_index[0], 9);
  const aip::PolicyContract c = arena->contract();
  EXPECT_EQ(c.nq, 9);
  EXPECT_EQ(c.nbody, 3);
  EXPECT_EQ(c.arena_sha256.size(), 64u);
}

TEST(Arena, ModelWithoutFighterNamesIsAPlainWorld) {
  std::string error;
  auto arena = aip::Arena::load_string("<mujoco><worldbody><geom type='plane' size='1 1 1'/></worldbody></mujoco>", &error);
  ASSERT_NE(arena, nullptr) << error;
  EXPECT_EQ(arena->fighter_count(), 0);
  EXPECT_FALSE(arena->tick(3, &error).diverged);
}

TEST(Arena, FighterNamesWithoutBodyListsAreRefused) {
  std::string error;
  auto arena = aip::Arena::load_string(
      "<mujoco><worldbody/><custom><text name='aip:fighters' data='red'/></custom></mujoco>", &error);
  EXPECT_EQ(arena, nullptr);
  EXPECT_NE(error.find("aip:bodies"), std::string::npos) << error;
}

TEST(Arena, PassiveFightersHoldTheStandKeyframeCtrl) {
  std::string error;
  auto arena = aip::Arena::load_string(arena_xml(), &error);
  ASSERT_NE(arena, nullptr) << error;
  arena->tick(8, &error);
  const mjData* d = arena->world().data();
  EXPECT_DOUBLE_EQ(d->ctrl[arena->layout(0).actuator_ids[0]], 0.2);
  EXPECT_DOUBLE_EQ(d->ctrl[arena->layout(1).actuator_ids[0]], -0.2);
  EXPECT_EQ(arena->step_count(), 8);
}

TEST(Arena, PolicyModeWithoutPolicyFallsBackToPassive) {
  std::string error;
  auto arena = aip::Arena::load_string(arena_xml(), &error);
  ASSERT_NE(arena, nullptr) << error;
  EXPECT_FALSE(arena->set_mode(0, aip::ControlMode::kPolicy, &error));
  EXPECT_NE(error.find("no policy"), std::string::npos) << error;
  EXPECT_EQ(arena->mode(0), aip::ControlMode::kPassive);
}

TEST(Arena, FallIsDetectedWhenTheTorsoReachesTheFloor) {
  std::string error;
  auto arena = aip::Arena::load_string(arena_xml(), &error);
  ASSERT_NE(arena, nullptr) << error;
  EXPECT_FALSE(arena->fallen(0));
  // Lay red's torso on the floor: rotate it 90 degrees about y and lower it.
  mjData* d = arena->world().data();
  const auto& q = arena->layout(0).qpos_index;
  d->qpos[q[2]] = 0.16;
  d->qpos[q[3]] = std::cos(M_PI / 4);
  d->qpos[q[5]] = std::sin(M_PI / 4);
  arena->world().forward_kinematics();
  EXPECT_TRUE(arena->fallen(0));
  EXPECT_FALSE(arena->fallen(1));
}

TEST(Arena, FastGloveOnTheOpponentsTorsoIsAHit) {
  std::string error;
  auto arena = aip::Arena::load_string(arena_xml(), &error);
  ASSERT_NE(arena, nullptr) << error;
  // Move red next to blue and throw it at blue's torso at 4 m/s.
  mjData* d = arena->world().data();
  const auto& q = arena->layout(0).qpos_index;
  const auto& v = arena->layout(0).qvel_index;
  d->qpos[q[0]] = 0.5 - 0.15 - 0.41 - 0.06 - 0.03;
  d->qvel[v[0]] = 4.0;
  bool hit = false;
  for (int i = 0; i < 20 && !hit; ++i) {
    arena->tick(1, &error);
    for (const aip::HitEvent& h : arena->hits()) hit = hit || (h.attacker == 0 && h.target == 1 && h.speed_mps > 2.0);
  }
  EXPECT_TRUE(hit);
}

TEST(Arena, DivergenceResetsTheBout) {
  std::string error;
  auto arena = aip::Arena::load_string(arena_xml(), &error);
  ASSERT_NE(arena, nullptr) << error;
  const int bouts = arena->bout_count();
  arena->world().data()->qvel[0] = NAN;
  aip::TickStats s = arena->tick(4, &error);
  EXPECT_TRUE(s.diverged);
  EXPECT_EQ(arena->bout_count(), bouts + 1);
  EXPECT_EQ(arena->world().divergence_count(), 1);
  EXPECT_DOUBLE_EQ(arena->world().data()->qpos[0], -0.5);
}

// --- puppet ---------------------------------------------------------------------------------

std::string write_file(const std::string& name, const std::string& text) {
  const std::string path = testing::TempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

std::string clip_library() {
  // "guard": stands still (loops); "step_forward": moves 0.3 m along its own +x in 10 frames.
  std::string s = "aip-puppet-clips 1\nclip guard_a guard 10 3 9 1\n";
  for (int f = 0; f < 3; ++f) s += "0 0 1 1 0 0 0 0.1 0\n";
  s += "clip step_a step_forward 10 11 9 0\n";
  for (int f = 0; f <= 10; ++f) s += std::to_string(0.03 * f) + " 0 1 1 0 0 0 0.1 0\n";
  return s;
}

TEST(Puppet, LibraryErrorsNameFileAndLine) {
  std::string error;
  EXPECT_EQ(aip::load_puppet_clips(write_file("bad1.txt", "hello\n"), &error), nullptr);
  EXPECT_NE(error.find("bad1.txt:1"), std::string::npos) << error;
  EXPECT_EQ(aip::load_puppet_clips(write_file("bad2.txt", "aip-puppet-clips 1\nclip a guard 10 2 9 1\n0 0 1 1 0 0 0 0 0\n"), &error), nullptr);
  EXPECT_NE(error.find("ends after 1 of 2 frames"), std::string::npos) << error;
  EXPECT_EQ(aip::load_puppet_clips(write_file("bad3.txt", "aip-puppet-clips 1\nclip a guard 10 1 9 1\n0 0 1 nan 0 0 0 0 0\n"), &error), nullptr);
  EXPECT_NE(error.find("bad3.txt:3"), std::string::npos) << error;
}

// A library of one clip of 9 qpos values (2 hinges), frame 1 changed by p_frame1 (the root's x
// and the first hinge); tests/python/test_reference_clips.py checks the same cases in the trainer.
std::string reference_library(double p_root_x, double p_hinge) {
  return "aip-puppet-clips 1\nclip a jab 30 3 9 0\n0 0 1 1 0 0 0 0.2 0\n" + std::to_string(p_root_x) + " 0 1 1 0 0 0 " +
         std::to_string(p_hinge) + " 0\n" + std::to_string(p_root_x) + " 0 1 1 0 0 0 0.2 0\n";
}

TEST(Puppet, RefusesAReferenceClipOutOfRangeOrJumpingNamingLineAndFrame) {
  const std::vector<aip::HingeRange> hinges = {{"abdomen_z", -1.0, 1.0}, {"abdomen_y", -1.0, 1.0}};
  std::string error;
  auto check = [&](double p_root_x, double p_hinge) {
    auto clips = aip::parse_puppet_clips(reference_library(p_root_x, p_hinge), "ref.txt", &error);
    EXPECT_NE(clips, nullptr) << error;
    return clips && aip::check_reference_clips(*clips, hinges, "ref.txt", &error);
  };
  EXPECT_TRUE(check(0.49, 1.049)) << error;  // within the jump and the range's tolerance
  EXPECT_FALSE(check(0.0, 1.051));
  EXPECT_EQ(error, "ref.txt:4: clip 'a' frame 1: hinge abdomen_z = 1.051 rad is outside its range [-1.000, 1.000] (tolerance 0.050)");
  EXPECT_FALSE(check(0.0, -1.2));
  EXPECT_EQ(error, "ref.txt:4: clip 'a' frame 1: hinge abdomen_z = -1.200 rad is outside its range [-1.000, 1.000] (tolerance 0.050)");
  EXPECT_FALSE(check(0.51, 0.2));
  EXPECT_EQ(error, "ref.txt:4: clip 'a' frame 1: the root jumps 0.510 m from the frame before (at most 0.500 m)");
  // a clip of another size is not played on this fighter, so not checked
  EXPECT_TRUE(aip::check_reference_clips(*aip::parse_puppet_clips(reference_library(3.0, 9.0), "ref.txt", &error),
                                         {{"abdomen_z", -1.0, 1.0}}, "ref.txt", &error)) << error;
}

TEST(Puppet, LibraryParsesFromTextAsFromTheFile) {
  std::string error;
  auto clips = aip::parse_puppet_clips(clip_library(), "res://puppet/clips.txt", &error);
  ASSERT_NE(clips, nullptr) << error;
  EXPECT_EQ(clips->size(), 2u);
  EXPECT_EQ(aip::parse_puppet_clips("hello\n", "res://bad.txt", &error), nullptr);
  EXPECT_NE(error.find("res://bad.txt:1: expected the header"), std::string::npos) << error;
}

TEST(Puppet, StepsFromWhereItStandsAndFacesThenReturnsToGuard) {
  std::string error;
  auto clips = aip::load_puppet_clips(write_file("clips.txt", clip_library()), &error);
  ASSERT_NE(clips, nullptr) << error;
  aip::Puppet puppet(*clips, 9);
  puppet.blend_s = 0;
  // Standing at (2, 1) facing +y (yaw 90 degrees).
  const double start[9] = {2, 1, 1, std::cos(M_PI / 4), 0, 0, std::sin(M_PI / 4), 0, 0};
  puppet.reset(start);
  EXPECT_EQ(puppet.current_command(), "guard");
  EXPECT_FALSE(puppet.command("uppercut", &error));
  EXPECT_NE(error.find("known: guard, step_forward"), std::string::npos) << error;
  ASSERT_TRUE(puppet.command("step_forward", &error)) << error;
  double q[9], v[8];
  for (int i = 0; i < 50; ++i) puppet.advance(0.01, q, v);  // 0.5 s of a 1 s clip
  EXPECT_NEAR(q[0], 2.0, 1e-9);   // moving along +y (its facing), not +x
  EXPECT_NEAR(q[1], 1.15, 1e-6);
  EXPECT_NEAR(v[1], 0.3, 1e-6);   // 0.3 m/s forward
  EXPECT_NEAR(q[7], 0.1, 1e-12);
  for (int i = 0; i < 60; ++i) puppet.advance(0.01, q, v);
  EXPECT_EQ(puppet.current_command(), "guard");
  EXPECT_NEAR(q[1], 1.3, 1e-6);
}

// The puppet's lookahead: peek(t) is the pose that advancing by t in steps of dt reaches, and
// leaves the puppet as it was.
void expect_peek_matches_advance(aip::Puppet& p_puppet, const std::vector<double>& p_ahead_s, double p_dt) {
  const std::vector<double> before(p_puppet.pose(), p_puppet.pose() + 9);
  const std::string command = p_puppet.current_command();
  std::vector<double> peeked(9 * p_ahead_s.size());
  p_puppet.peek_frames(p_ahead_s, p_dt, peeked.data());
  for (int k = 0; k < 9; ++k) EXPECT_EQ(p_puppet.pose()[k], before[size_t(k)]) << "peek moved the puppet";
  EXPECT_EQ(p_puppet.current_command(), command);
  for (size_t i = 0; i < p_ahead_s.size(); ++i) {
    aip::Puppet copy(p_puppet);
    double q[9], v[8];
    const int whole = int(std::floor(p_ahead_s[i] / p_dt + 1e-9));
    for (int s = 0; s < whole; ++s) copy.advance(p_dt, q, v);
    const double rest = p_ahead_s[i] - whole * p_dt;
    if (rest > 1e-12) copy.advance(rest, q, v);
    for (int k = 0; k < 9; ++k) EXPECT_NEAR(peeked[9 * i + size_t(k)], copy.pose()[k], 1e-12) << "t " << p_ahead_s[i] << " k " << k;
    double single[9];
    p_puppet.peek(p_ahead_s[i], p_dt, single);
    for (int k = 0; k < 9; ++k) EXPECT_EQ(single[k], peeked[9 * i + size_t(k)]);
  }
}

TEST(Puppet, PeekSeesAOneShotMoveEndAndTheGuardBlendIn) {
  std::string error;
  auto clips = aip::load_puppet_clips(write_file("clips_peek.txt", clip_library()), &error);
  ASSERT_NE(clips, nullptr) << error;
  aip::Puppet puppet(*clips, 9);
  puppet.turn_rate = 0.4;  // turning is part of what is simulated ahead
  const double start[9] = {0, 0, 1, 1, 0, 0, 0, 0, 0};
  puppet.reset(start);
  ASSERT_TRUE(puppet.command("step_forward", &error)) << error;
  const double dt = 1.0 / 120.0;
  double q[9], v[8];
  for (int i = 0; i < 96; ++i) puppet.advance(dt, q, v);  // 0.8 s of the 1 s step
  // The window holds the step's end (0.2 s on), its hand-back to guard and the guard's blend.
  expect_peek_matches_advance(puppet, {4 * dt, 8 * dt, 32 * dt, 48 * dt, 0.105}, dt);
  // The puppet itself, advanced, gets there: the step ended, it is in guard, 0.3 m on.
  double ahead[9];
  puppet.peek(48 * dt, dt, ahead);
  for (int i = 0; i < 48; ++i) puppet.advance(dt, q, v);
  EXPECT_EQ(puppet.current_command(), "guard");
  for (int k = 0; k < 9; ++k) EXPECT_EQ(q[k], ahead[k]);
  EXPECT_GT(std::hypot(q[0], q[1]), 0.25);
}

TEST(Puppet, PeekFollowsABlendBetweenClips) {
  std::string error;
  auto clips = aip::load_puppet_clips(write_file("clips_peek2.txt", clip_library()), &error);
  ASSERT_NE(clips, nullptr) << error;
  aip::Puppet puppet(*clips, 9);
  const double start[9] = {1, 2, 1, std::cos(0.3), 0, 0, std::sin(0.3), 0.4, 0.1};
  puppet.reset(start);
  const double dt = 1.0 / 120.0;
  double q[9], v[8];
  for (int i = 0; i < 6; ++i) puppet.advance(dt, q, v);
  ASSERT_TRUE(puppet.command("step_forward", &error)) << error;  // blends out of the guard for 0.2 s
  puppet.advance(dt, q, v);
  expect_peek_matches_advance(puppet, {0.0, dt, 4 * dt, 12 * dt, 0.25}, dt);
  double now[9];
  puppet.peek(0.0, dt, now);
  for (int k = 0; k < 9; ++k) EXPECT_EQ(now[k], puppet.pose()[k]);  // zero ahead: where it is
}

TEST(Puppet, TrackedDriveWithoutATrackerFallsBackWithTheReason) {
  std::string error;
  auto arena = aip::Arena::load_string(arena_xml(), &error);
  ASSERT_NE(arena, nullptr) << error;
  EXPECT_FALSE(arena->set_puppet_drive(0, aip::PuppetDrive::kTracked, &error));
  EXPECT_NE(error.find("fighter 'red' has no tracker: its puppet drive stays physical"), std::string::npos) << error;
  EXPECT_EQ(arena->puppet_drive(0), aip::PuppetDrive::kPhysical);
  EXPECT_STREQ(aip::puppet_drive_name(aip::PuppetDrive::kTracked), "tracked");
}

TEST(Puppet, DrivesAFighterInsideTheArena) {
  std::string error;
  auto arena = aip::Arena::load_string(arena_xml(), &error);
  ASSERT_NE(arena, nullptr) << error;
  auto clips = aip::load_puppet_clips(write_file("clips2.txt", clip_library()), &error);
  ASSERT_NE(clips, nullptr) << error;
  arena->set_puppet(0, std::make_unique<aip::Puppet>(*clips, 9));
  ASSERT_TRUE(arena->set_mode(0, aip::ControlMode::kPuppet, &error)) << error;
  ASSERT_TRUE(arena->puppet(0)->command("step_forward", &error));
  for (int i = 0; i < 20; ++i) arena->tick(10, &error);  // 1 s
  const double x = arena->world().data()->qpos[arena->layout(0).qpos_index[0]];
  EXPECT_NEAR(x, -0.5 + 0.3, 0.02);  // red stepped 0.3 m towards +x (its facing)
  EXPECT_GT(arena->world().data()->qpos[arena->layout(0).qpos_index[2]], 0.9);  // held up, not fallen
}

}  // namespace

namespace {

// Red as a puppet in guard, pushed backwards for 0.5 s by 1.5 times its weight.
double pushed_root_x(aip::PuppetDrive p_drive, double* r_clip_gap) {
  std::string error;
  auto arena = aip::Arena::load_string(arena_xml(), &error);
  auto clips = aip::load_puppet_clips(write_file("clips3.txt", clip_library()), &error);
  arena->set_puppet(0, std::make_unique<aip::Puppet>(*clips, 9));
  arena->set_puppet_drive(0, p_drive);
  EXPECT_TRUE(arena->set_mode(0, aip::ControlMode::kPuppet, &error)) << error;
  const mjModel* m = arena->world().model();
  mjData* d = arena->world().data();
  const auto& L = arena->layout(0);
  const double weight = m->body_subtreemass[L.body_ids[0]] * std::fabs(m->opt.gravity[2]);
  for (int i = 0; i < 10; ++i) {
    d->qfrc_applied[L.qvel_index[0]] = -1.5 * weight;
    arena->tick(10, &error);
  }
  const double x = d->qpos[L.qpos_index[0]];
  *r_clip_gap = std::fabs(arena->puppet(0)->pose()[0] - x);
  return x;
}

TEST(Puppet, KinematicDriveIgnoresAPushThePhysicalDriveYieldsToIt) {
  double gap = 0;
  // The clip stands at x = -0.5; written into the simulation before every step, the push moves
  // it by one step's worth (under a millimetre) only.
  EXPECT_NEAR(pushed_root_x(aip::PuppetDrive::kKinematic, &gap), -0.5, 1e-3);
  EXPECT_LT(gap, 1e-3);
  // Driven, its spring gives at most its weight: half a g backwards, about 0.6 m in 0.5 s; the
  // clip waits for the body at max_lag_m instead of pulling ever harder from where it was.
  const double x = pushed_root_x(aip::PuppetDrive::kPhysical, &gap);
  EXPECT_LT(x, -0.5 - 0.4);
  EXPECT_LE(gap, aip::PuppetDriveGains().max_lag_m + 0.03);  // plus the last step's motion
  EXPECT_GT(gap, 0.1);
}

}  // namespace

namespace {

// Steps until red has fallen (or p_limit steps), red tipped forward at p_tip rad/s from the stand
// keyframe with the given assist strength; blue stays passive, unassisted.
int steps_to_fall(double p_strength, double p_tip, int p_limit, double* r_blue_torque) {
  std::string error;
  auto arena = aip::Arena::load_string(arena_xml(), &error);
  EXPECT_NE(arena, nullptr) << error;
  arena->set_balance_assist(0, aip::BalanceAssist{p_strength});
  mjData* d = arena->world().data();
  d->qvel[arena->layout(0).qvel_index[4]] = p_tip;  // about the root's y: the torso tips toward +x
  *r_blue_torque = 0;
  for (int i = 0; i < p_limit; ++i) {
    arena->tick(1, &error);
    const double* blue = d->xfrc_applied + 6 * arena->layout(1).body_ids[0];
    for (int k = 0; k < 6; ++k) *r_blue_torque = std::max(*r_blue_torque, std::fabs(blue[k]));
    if (arena->fallen(0)) return i + 1;
  }
  return p_limit;
}

}  // namespace

TEST(Arena, BalanceAssistSlowsAFallWithoutStoppingIt) {
  double blue = 0;
  const int unassisted = steps_to_fall(0.0, 1.0, 2000, &blue);
  ASSERT_LT(unassisted, 2000);  // a torso on one foot, tipped: it goes down
  const int half = steps_to_fall(0.5, 1.0, 2000, &blue);
  const int most = steps_to_fall(0.9, 1.0, 2000, &blue);
  EXPECT_GT(half, unassisted + 20);
  EXPECT_GT(most, half);
  std::printf("steps to fall: assist 0 %d, 0.5 %d, 0.9 %d\n", unassisted, half, most);
  EXPECT_LT(most, 2000);  // below full strength the free lean's moment still brings it down
  EXPECT_EQ(blue, 0.0);   // no help asked for blue: none given
}

TEST(Arena, BalanceAssistLeavesAnUprightFighterAlone) {
  std::string error;
  auto arena = aip::Arena::load_string(arena_xml(), &error);
  ASSERT_NE(arena, nullptr) << error;
  arena->set_balance_assist(0, aip::BalanceAssist{1.0});
  arena->set_balance_assist(1, aip::BalanceAssist{7.0});
  EXPECT_EQ(arena->balance_assist(1).strength, 1.0);  // clamped
  arena->tick(4, &error);
  const mjData* d = arena->world().data();
  for (int f = 0; f < 2; ++f)  // standing straight on their feet: within the free lean
    for (int k = 0; k < 6; ++k) EXPECT_EQ(d->xfrc_applied[6 * arena->layout(f).body_ids[0] + k], 0.0);
}
