// The skinned boxer body (tools/boxer_mesh.py writes it, AIPArena draws it): one fighter's
// continuous mesh in its bind pose, bones named after the fighter's bodies (unprefixed), up to 4
// bone weights per vertex and a colour region per vertex. All in MuJoCo's frame (z up).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

namespace aip {

// A rigid pose: position and row-major rotation (MuJoCo's xpos, xmat).
struct Pose {
  double pos[3] = {0, 0, 0};
  double mat[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
};

// p_parent^-1 * p_child: the child's pose in its parent's frame.
Pose relative_pose(const Pose& p_parent, const Pose& p_child);
Pose inverse_pose(const Pose& p_pose);
// A body's world pose from mjData (after kinematics).
Pose body_pose(const mjData* p_data, int p_body);

struct BodyMesh {
  static constexpr int kVersion = 1;
  static constexpr int kMaxInfluences = 4;

  struct Bone {
    std::string name;  // the body's name without the fighter prefix ("right_thigh")
    int parent = -1;   // index into bones, -1 for the root
    Pose bind;         // world pose in the bind pose the vertices were made in
  };
  struct Region {
    std::string name;  // "skin", "glove", ...
    std::string geom;  // the fighter's geom (unprefixed) whose material colours the region
    float brightness = 1.0f;
  };

  std::vector<Bone> bones;
  std::vector<Region> regions;
  std::vector<float> positions, normals;  // 3 per vertex
  std::vector<uint16_t> bone_ids;         // kMaxInfluences per vertex
  std::vector<float> weights;             // kMaxInfluences per vertex, summing to 1
  std::vector<uint8_t> region_ids;        // 1 per vertex
  std::vector<uint32_t> triangles;        // 3 per triangle, counter-clockwise seen from outside

  int vertex_count() const { return int(region_ids.size()); }
  int triangle_count() const { return int(triangles.size() / 3); }

  // Null with a one-line reason (naming p_source) when the bytes are not a valid body mesh.
  static std::unique_ptr<BodyMesh> parse(const std::string& p_bytes, const std::string& p_source, std::string* r_error);
  static std::unique_ptr<BodyMesh> load_file(const std::string& p_path, std::string* r_error);
};

// One fighter's hold on a body mesh: the MuJoCo body of each bone and each region's colour.
struct BodyBinding {
  std::vector<int> bone_bodies;       // body id per bone ("<fighter>/<bone name>")
  std::vector<float> region_rgba;     // 4 per region: the region geom's material (or geom) colour x brightness

  // Null with a one-line reason when the model lacks a bone's body or a region's geom, or when a
  // bone's parent is not its body's parent in the model (the mesh was made for another character).
  static std::unique_ptr<BodyBinding> bind(const BodyMesh& p_mesh, const mjModel* p_model, const std::string& p_fighter,
                                           std::string* r_error);
  // Each bone's pose in its parent bone's frame (the root's in the world) now.
  void bone_poses(const BodyMesh& p_mesh, const mjData* p_data, std::vector<Pose>* r_local) const;
};

}  // namespace aip
