#include "body_mesh.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

namespace aip {

Pose relative_pose(const Pose& p_parent, const Pose& p_child) {
  Pose out;
  const double* R = p_parent.mat;
  double d[3];
  for (int i = 0; i < 3; ++i) d[i] = p_child.pos[i] - p_parent.pos[i];
  for (int i = 0; i < 3; ++i) {
    out.pos[i] = R[i] * d[0] + R[3 + i] * d[1] + R[6 + i] * d[2];  // R^T d
    for (int j = 0; j < 3; ++j)
      out.mat[3 * i + j] = R[i] * p_child.mat[j] + R[3 + i] * p_child.mat[3 + j] + R[6 + i] * p_child.mat[6 + j];
  }
  return out;
}

Pose inverse_pose(const Pose& p_pose) { return relative_pose(p_pose, Pose{}); }

Pose body_pose(const mjData* p_data, int p_body) {
  Pose out;
  std::memcpy(out.pos, p_data->xpos + 3 * p_body, sizeof(out.pos));
  std::memcpy(out.mat, p_data->xmat + 9 * p_body, sizeof(out.mat));
  return out;
}

namespace {

// Reads little-endian values from the bytes, failing once (with what was being read) at the end.
class Reader {
 public:
  explicit Reader(const std::string& p_bytes) : bytes_(p_bytes) {}
  bool read(void* r_out, size_t p_size, const char* p_what) {
    if (!error_.empty()) return false;
    if (pos_ + p_size > bytes_.size()) {
      error_ = std::string("ends inside ") + p_what + " (at byte " + std::to_string(pos_) + " of " +
               std::to_string(bytes_.size()) + ")";
      return false;
    }
    std::memcpy(r_out, bytes_.data() + pos_, p_size);
    pos_ += p_size;
    return true;
  }
  template <typename T>
  bool array(std::vector<T>* r_out, size_t p_count, const char* p_what) {
    r_out->resize(p_count);
    return read(r_out->data(), p_count * sizeof(T), p_what);
  }
  bool text(std::string* r_out, const char* p_what) {
    uint16_t n = 0;
    if (!read(&n, sizeof(n), p_what)) return false;
    r_out->resize(n);
    return read(r_out->data(), n, p_what);
  }
  const std::string& error() const { return error_; }
  size_t left() const { return bytes_.size() - pos_; }

 private:
  const std::string& bytes_;
  size_t pos_ = 0;
  std::string error_;
};

constexpr char kMagic[8] = {'A', 'I', 'P', 'B', 'O', 'D', 'Y', '\0'};

}  // namespace

std::unique_ptr<BodyMesh> BodyMesh::parse(const std::string& p_bytes, const std::string& p_source, std::string* r_error) {
  auto fail = [&](const std::string& p_why) {
    if (r_error) *r_error = p_source + ": " + p_why;
    return nullptr;
  };
  Reader in(p_bytes);
  char magic[8] = {};
  uint32_t head[5] = {};  // version, bones, vertices, triangles, regions
  if (!in.read(magic, sizeof(magic), "the header") || std::memcmp(magic, kMagic, sizeof(kMagic)) != 0)
    return fail("not a body mesh (expected the AIPBODY header that tools/boxer_mesh.py writes)");
  if (!in.read(head, sizeof(head), "the header")) return fail(in.error());
  if (head[0] != uint32_t(kVersion))
    return fail("format version " + std::to_string(head[0]) + ", this runtime reads version " + std::to_string(kVersion) +
                ": regenerate it with tools/boxer_mesh.py");
  const uint32_t n_bones = head[1], n_vertices = head[2], n_triangles = head[3], n_regions = head[4];
  // Counts bounded by what the bytes can hold, before anything is allocated.
  if (n_bones == 0 || n_bones > 1024 || n_regions == 0 || n_regions > 256 ||
      uint64_t(n_vertices) * 49 + uint64_t(n_triangles) * 12 > in.left())
    return fail("counts out of range (" + std::to_string(n_bones) + " bones, " + std::to_string(n_vertices) + " vertices, " +
                std::to_string(n_triangles) + " triangles, " + std::to_string(n_regions) + " regions for " +
                std::to_string(p_bytes.size()) + " bytes)");
  auto mesh = std::make_unique<BodyMesh>();
  mesh->bones.resize(n_bones);
  for (uint32_t b = 0; b < n_bones; ++b) {
    Bone& bone = mesh->bones[b];
    int32_t parent = 0;
    in.text(&bone.name, "a bone name");
    in.read(&parent, sizeof(parent), "a bone parent");
    in.read(bone.bind.pos, sizeof(bone.bind.pos), "a bind pose");
    in.read(bone.bind.mat, sizeof(bone.bind.mat), "a bind pose");
    if (!in.error().empty()) return fail(in.error());
    if (parent < -1 || parent >= int32_t(b))
      return fail("bone '" + bone.name + "' has parent " + std::to_string(parent) + ": expected -1 or an earlier bone (0 to " +
                  std::to_string(int(b) - 1) + ")");
    bone.parent = parent;
  }
  mesh->regions.resize(n_regions);
  for (Region& region : mesh->regions) {
    in.text(&region.name, "a region name");
    in.text(&region.geom, "a region geom");
    in.read(&region.brightness, sizeof(region.brightness), "a region brightness");
  }
  in.array(&mesh->positions, size_t(n_vertices) * 3, "the positions");
  in.array(&mesh->normals, size_t(n_vertices) * 3, "the normals");
  in.array(&mesh->bone_ids, size_t(n_vertices) * kMaxInfluences, "the bone indices");
  in.array(&mesh->weights, size_t(n_vertices) * kMaxInfluences, "the weights");
  in.array(&mesh->region_ids, n_vertices, "the regions");
  in.array(&mesh->triangles, size_t(n_triangles) * 3, "the triangles");
  if (!in.error().empty()) return fail(in.error());
  if (in.left() != 0) return fail(std::to_string(in.left()) + " bytes after the triangles (expected none)");

  for (uint32_t v = 0; v < n_vertices; ++v) {
    double sum = 0;
    for (int k = 0; k < kMaxInfluences; ++k) {
      const float w = mesh->weights[kMaxInfluences * v + k];
      if (!std::isfinite(w) || w < 0) return fail("vertex " + std::to_string(v) + " has weight " + std::to_string(w));
      if (mesh->bone_ids[kMaxInfluences * v + k] >= n_bones)
        return fail("vertex " + std::to_string(v) + " names bone " + std::to_string(mesh->bone_ids[kMaxInfluences * v + k]) +
                    " (the mesh has bones 0 to " + std::to_string(n_bones - 1) + ")");
      sum += w;
    }
    if (std::fabs(sum - 1.0) > 1e-3) return fail("vertex " + std::to_string(v) + " weights sum to " + std::to_string(sum) + ", expected 1");
    if (mesh->region_ids[v] >= n_regions)
      return fail("vertex " + std::to_string(v) + " is in region " + std::to_string(mesh->region_ids[v]) + " (the mesh has " +
                  std::to_string(n_regions) + ")");
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(mesh->positions[3 * v + k]) || !std::isfinite(mesh->normals[3 * v + k]))
        return fail("vertex " + std::to_string(v) + " has a non-finite position or normal");
  }
  for (size_t i = 0; i < mesh->triangles.size(); ++i)
    if (mesh->triangles[i] >= n_vertices)
      return fail("triangle " + std::to_string(i / 3) + " names vertex " + std::to_string(mesh->triangles[i]) + " (the mesh has " +
                  std::to_string(n_vertices) + ")");
  return mesh;
}

std::unique_ptr<BodyMesh> BodyMesh::load_file(const std::string& p_path, std::string* r_error) {
  std::ifstream file(p_path, std::ios::binary);
  if (!file) {
    if (r_error) *r_error = p_path + ": cannot be read (make build writes it with tools/boxer_mesh.py)";
    return nullptr;
  }
  std::ostringstream bytes;
  bytes << file.rdbuf();
  return parse(bytes.str(), p_path, r_error);
}

std::unique_ptr<BodyBinding> BodyBinding::bind(const BodyMesh& p_mesh, const mjModel* p_model, const std::string& p_fighter,
                                              std::string* r_error) {
  auto fail = [&](const std::string& p_why) {
    if (r_error) *r_error = p_why + " (regenerate the body mesh with tools/boxer_mesh.py for this arena)";
    return nullptr;
  };
  auto binding = std::make_unique<BodyBinding>();
  for (const BodyMesh::Bone& bone : p_mesh.bones) {
    const std::string name = p_fighter + "/" + bone.name;
    const int id = mj_name2id(p_model, mjOBJ_BODY, name.c_str());
    if (id < 0) return fail("body mesh bone '" + bone.name + "': the arena has no body '" + name + "'");
    if (bone.parent >= 0 && p_model->body_parentid[id] != binding->bone_bodies[size_t(bone.parent)])
      return fail("body mesh bone '" + bone.name + "' hangs from '" + p_mesh.bones[size_t(bone.parent)].name +
                  "', but the arena's body '" + name + "' does not");
    binding->bone_bodies.push_back(id);
  }
  for (const BodyMesh::Region& region : p_mesh.regions) {
    const std::string name = p_fighter + "/" + region.geom;
    const int g = mj_name2id(p_model, mjOBJ_GEOM, name.c_str());
    if (g < 0) return fail("body mesh region '" + region.name + "': the arena has no geom '" + name + "'");
    const float* rgba = p_model->geom_matid[g] >= 0 ? p_model->mat_rgba + 4 * p_model->geom_matid[g] : p_model->geom_rgba + 4 * g;
    for (int k = 0; k < 3; ++k) binding->region_rgba.push_back(std::min(1.0f, rgba[k] * region.brightness));
    binding->region_rgba.push_back(rgba[3]);
  }
  return binding;
}

void BodyBinding::bone_poses(const BodyMesh& p_mesh, const mjData* p_data, std::vector<Pose>* r_local) const {
  r_local->resize(p_mesh.bones.size());
  for (size_t b = 0; b < p_mesh.bones.size(); ++b) {
    const Pose world = body_pose(p_data, bone_bodies[b]);
    const int parent = p_mesh.bones[b].parent;
    (*r_local)[b] = parent < 0 ? world : relative_pose(body_pose(p_data, bone_bodies[size_t(parent)]), world);
  }
}

}  // namespace aip
