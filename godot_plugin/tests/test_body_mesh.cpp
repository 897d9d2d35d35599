// Core tests for aip::BodyMesh (the skinned body's file) and the pose helpers, MJCF inline.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "core/body_mesh.h"
#include "core/mujoco_world.h"

namespace {

// Writes a body mesh file as tools/boxer_mesh.py does: two bones, one triangle.
struct Writer {
  std::string out;
  template <typename T>
  void put(const T& p_value) { out.append(reinterpret_cast<const char*>(&p_value), sizeof(T)); }
  void text(const std::string& p_text) {
    put(uint16_t(p_text.size()));
    out += p_text;
  }
};

std::string tiny_mesh(int p_parent_of_second = 0, float p_weight = 0.25f, uint32_t p_last_index = 2) {
  Writer w;
  w.out.append("AIPBODY\0", 8);
  for (uint32_t v : {1u, 2u, 3u, 1u, 1u}) w.put(v);  // version, bones, vertices, triangles, regions
  const double eye[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  for (int b = 0; b < 2; ++b) {
    w.text(b == 0 ? "pelvis" : "torso");
    w.put(int32_t(b == 0 ? -1 : p_parent_of_second));
    for (double x : {0.0, 0.0, 1.0 + b}) w.put(x);
    for (double x : eye) w.put(x);
  }
  w.text("skin");
  w.text("torso");
  w.put(1.0f);
  for (float x : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) w.put(x);  // positions
  for (float x : {0.f, 0.f, 1.f, 0.f, 0.f, 1.f, 0.f, 0.f, 1.f}) w.put(x);  // normals
  for (int v = 0; v < 3; ++v)
    for (uint16_t b : {uint16_t(0), uint16_t(1), uint16_t(0), uint16_t(0)}) w.put(b);
  for (int v = 0; v < 3; ++v)
    for (float x : {1.0f - p_weight, p_weight, 0.0f, 0.0f}) w.put(x);
  for (int v = 0; v < 3; ++v) w.put(uint8_t(0));
  for (uint32_t i : {0u, 1u, p_last_index}) w.put(i);
  return w.out;
}

TEST(BodyMesh, ParsesWhatTheGeneratorWrites) {
  std::string error;
  auto mesh = aip::BodyMesh::parse(tiny_mesh(), "tiny.bin", &error);
  ASSERT_NE(mesh, nullptr) << error;
  EXPECT_EQ(mesh->vertex_count(), 3);
  EXPECT_EQ(mesh->triangle_count(), 1);
  ASSERT_EQ(mesh->bones.size(), 2u);
  EXPECT_EQ(mesh->bones[1].name, "torso");
  EXPECT_EQ(mesh->bones[1].parent, 0);
  EXPECT_DOUBLE_EQ(mesh->bones[1].bind.pos[2], 2.0);
  EXPECT_EQ(mesh->regions[0].geom, "torso");
  EXPECT_FLOAT_EQ(mesh->weights[1], 0.25f);
}

TEST(BodyMesh, RefusesBadFilesNamingTheProblem) {
  std::string error;
  EXPECT_EQ(aip::BodyMesh::parse("hello", "x.bin", &error), nullptr);
  EXPECT_NE(error.find("x.bin: not a body mesh"), std::string::npos) << error;
  const std::string good = tiny_mesh();
  EXPECT_EQ(aip::BodyMesh::parse(good.substr(0, good.size() - 5), "x.bin", &error), nullptr);
  EXPECT_NE(error.find("ends inside the triangles"), std::string::npos) << error;
  EXPECT_EQ(aip::BodyMesh::parse(good + "xx", "x.bin", &error), nullptr);
  EXPECT_NE(error.find("2 bytes after the triangles"), std::string::npos) << error;
  EXPECT_EQ(aip::BodyMesh::parse(tiny_mesh(1), "x.bin", &error), nullptr);
  EXPECT_NE(error.find("bone 'torso' has parent 1"), std::string::npos) << error;
  EXPECT_EQ(aip::BodyMesh::parse(tiny_mesh(0, -0.1f), "x.bin", &error), nullptr);
  EXPECT_NE(error.find("vertex 0 has weight"), std::string::npos) << error;
  EXPECT_EQ(aip::BodyMesh::parse(tiny_mesh(0, 0.25f, 3), "x.bin", &error), nullptr);
  EXPECT_NE(error.find("triangle 0 names vertex 3"), std::string::npos) << error;
  EXPECT_EQ(aip::BodyMesh::load_file("/nonexistent/boxer_body.bin", &error), nullptr);
  EXPECT_NE(error.find("cannot be read"), std::string::npos) << error;
}

const char* kArmXml = R"(
<mujoco>
  <worldbody>
    <body name="upper" pos="0.1 0.2 1" euler="10 20 30">
      <freejoint/>
      <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.04"/>
      <body name="lower" pos="0 0 -0.3" euler="0 40 0">
        <joint name="elbow" type="hinge" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.04"/>
      </body>
    </body>
  </worldbody>
</mujoco>)";

TEST(BodyMesh, RelativePoseComposesBackToTheChild) {
  std::string error;
  auto world = aip::World::load_string(kArmXml, &error);
  ASSERT_NE(world, nullptr) << error;
  world->data()->qpos[7] = 0.7;
  world->forward_kinematics();
  const aip::Pose upper = aip::body_pose(world->data(), 1), lower = aip::body_pose(world->data(), 2);
  const aip::Pose local = aip::relative_pose(upper, lower);
  // upper * local == lower
  for (int i = 0; i < 3; ++i) {
    double p = upper.pos[i];
    for (int k = 0; k < 3; ++k) p += upper.mat[3 * i + k] * local.pos[k];
    EXPECT_NEAR(p, lower.pos[i], 1e-12);
    for (int j = 0; j < 3; ++j) {
      double r = 0;
      for (int k = 0; k < 3; ++k) r += upper.mat[3 * i + k] * local.mat[3 * k + j];
      EXPECT_NEAR(r, lower.mat[3 * i + j], 1e-12);
    }
  }
  const aip::Pose back = aip::relative_pose(aip::inverse_pose(upper), aip::Pose{});  // inverse of the inverse
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(back.pos[i], upper.pos[i], 1e-12);
}

const char* kFighterXml = R"(
<mujoco>
  <asset><material name="skin" rgba="0.8 0.6 0.5 1"/></asset>
  <worldbody>
    <body name="red/pelvis" pos="0 0 1">
      <freejoint/>
      <geom type="sphere" size="0.1"/>
      <body name="red/torso" pos="0 0 0.2">
        <joint name="red/abdomen" type="hinge" axis="0 1 0"/>
        <geom name="red/torso" type="capsule" fromto="0 0 0 0 0 0.3" size="0.1" material="skin"/>
      </body>
    </body>
    <body name="red/stray" pos="0 1 1"><geom type="sphere" size="0.1"/></body>
  </worldbody>
</mujoco>)";

TEST(BodyMesh, BindsToAFightersBodiesAndColours) {
  std::string error;
  auto world = aip::World::load_string(kFighterXml, &error);
  ASSERT_NE(world, nullptr) << error;
  auto mesh = aip::BodyMesh::parse(tiny_mesh(), "tiny.bin", &error);
  ASSERT_NE(mesh, nullptr) << error;
  auto binding = aip::BodyBinding::bind(*mesh, world->model(), "red", &error);
  ASSERT_NE(binding, nullptr) << error;
  EXPECT_EQ(binding->bone_bodies, (std::vector<int>{1, 2}));
  EXPECT_FLOAT_EQ(binding->region_rgba[0], 0.8f);
  world->data()->qpos[7] = 0.3;
  world->forward_kinematics();
  std::vector<aip::Pose> local;
  binding->bone_poses(*mesh, world->data(), &local);
  EXPECT_NEAR(local[0].pos[2], 1.0, 1e-12);  // the root in the world
  EXPECT_NEAR(local[1].pos[2], 0.2, 1e-12);  // the torso in the pelvis' frame
  EXPECT_NEAR(local[1].mat[0], std::cos(0.3), 1e-12);

  EXPECT_EQ(aip::BodyBinding::bind(*mesh, world->model(), "blue", &error), nullptr);
  EXPECT_NE(error.find("the arena has no body 'blue/pelvis'"), std::string::npos) << error;
  mesh->bones[1].name = "stray";
  EXPECT_EQ(aip::BodyBinding::bind(*mesh, world->model(), "red", &error), nullptr);
  EXPECT_NE(error.find("bone 'stray' hangs from 'pelvis'"), std::string::npos) << error;
}

}  // namespace
