// Core tests for aip::World, with the MJCF inline.
#include <gtest/gtest.h>

#include <cmath>

#include "core/mujoco_world.h"

namespace {

const char* kBallXml = R"(
<mujoco>
  <option timestep="0.005" gravity="0 0 -9.81" integrator="implicitfast"/>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <body name="ball" pos="0 0 10">
      <freejoint/>
      <geom type="sphere" size="0.1" mass="1"/>
    </body>
  </worldbody>
</mujoco>)";

TEST(World, LoadsAndFallsUnderGravity) {
  std::string error;
  auto world = aip::World::load_string(kBallXml, &error);
  ASSERT_NE(world, nullptr) << error;
  const int ball = world->body_id("ball");
  ASSERT_EQ(ball, 1);
  EXPECT_EQ(world->body_name(ball), "ball");
  // 200 steps of 5 ms = 1 s of free fall: z = 10 - g/2 (semi-implicit Euler drops a bit more).
  ASSERT_TRUE(world->step(200, &error)) << error;
  const double z = world->data()->xpos[3 * ball + 2];
  EXPECT_NEAR(z, 10.0 - 0.5 * 9.81, 0.05);
  EXPECT_NEAR(world->data()->time, 1.0, 1e-9);
}

TEST(World, XposMatchesQposAfterStep) {
  std::string error;
  auto world = aip::World::load_string(kBallXml, &error);
  ASSERT_NE(world, nullptr) << error;
  ASSERT_TRUE(world->step(7, &error));
  // After step() the body poses are those of the new state (kinematics recomputed).
  EXPECT_DOUBLE_EQ(world->data()->xpos[3 * 1 + 2], world->data()->qpos[2]);
}

TEST(World, MalformedXmlIsRefusedWithReason) {
  std::string error;
  auto world = aip::World::load_string("<mujoco><worldbody><body></mujoco>", &error);
  EXPECT_EQ(world, nullptr);
  EXPECT_NE(error.find("MJCF"), std::string::npos) << error;
  EXPECT_FALSE(error.empty());
}

TEST(World, MissingFileIsRefusedWithPath) {
  std::string error;
  auto world = aip::World::load_file("/nonexistent/arena.xml", &error);
  EXPECT_EQ(world, nullptr);
  EXPECT_NE(error.find("/nonexistent/arena.xml"), std::string::npos) << error;
}

TEST(World, DivergenceResetsAndCounts) {
  std::string error;
  auto world = aip::World::load_string(kBallXml, &error);
  ASSERT_NE(world, nullptr) << error;
  world->data()->qvel[0] = NAN;
  EXPECT_FALSE(world->step(1, &error));
  EXPECT_NE(error.find("diverged"), std::string::npos) << error;
  EXPECT_EQ(world->divergence_count(), 1);
  // Reset to the initial state: the ball is back at 10 m and at rest.
  EXPECT_DOUBLE_EQ(world->data()->qpos[2], 10.0);
  EXPECT_TRUE(std::isfinite(world->data()->qvel[0]));
  EXPECT_TRUE(world->step(1, &error)) << error;
}

TEST(World, ExplodingSpeedCountsAsDivergence) {
  std::string error;
  auto world = aip::World::load_string(kBallXml, &error);
  ASSERT_NE(world, nullptr) << error;
  world->max_speed = 50.0;
  world->data()->qvel[2] = -100.0;
  EXPECT_FALSE(world->step(1, &error));
  EXPECT_EQ(world->divergence_count(), 1);
}

TEST(World, MujocoErrorsDoNotExit) {
  // mju_error would exit the process with MuJoCo's default handler; ours records the message.
  aip::install_mujoco_handlers();
  mju_error("test error %d", 42);
  EXPECT_EQ(aip::take_mujoco_error(), "test error 42");
  EXPECT_EQ(aip::take_mujoco_error(), "");
}

TEST(World, LoadsFromABufferThroughMuJoCosVfs) {
  std::string error;
  auto world = aip::World::load_buffer("res://ball.xml", kBallXml, &error);
  ASSERT_NE(world, nullptr) << error;
  EXPECT_EQ(world->body_id("ball"), 1);
  ASSERT_TRUE(world->step(200, &error)) << error;
  EXPECT_NEAR(world->data()->xpos[3 * 1 + 2], 10.0 - 0.5 * 9.81, 0.05);
}

TEST(World, ABufferThatNamesOtherFilesIsRefusedWithTheFile) {
  // Only the one file travels: a mesh, a texture or an include it names would be looked up on disk.
  const std::string mesh = R"(<mujoco><asset><mesh name="hull" file="hull.stl"/></asset>
    <worldbody><geom type="mesh" mesh="hull"/></worldbody></mujoco>)";
  const std::string include = R"(<mujoco><include file="more.xml"/></mujoco>)";
  std::string error;
  EXPECT_EQ(aip::World::load_buffer("res://m.xml", mesh, &error), nullptr);
  EXPECT_NE(error.find("cannot load MJCF 'res://m.xml': it names the file 'hull.stl' (mesh 'hull')"), std::string::npos) << error;
  EXPECT_EQ(aip::World::load_buffer("res://i.xml", include, &error), nullptr);
  EXPECT_NE(error.find("'res://i.xml': it includes another file"), std::string::npos) << error;
  EXPECT_EQ(aip::World::load_buffer("res://bad.xml", "<mujoco><worldbody><geom type=\"nope\"/>", &error), nullptr);
  EXPECT_NE(error.find("cannot load MJCF 'res://bad.xml': "), std::string::npos) << error;
}

}  // namespace
