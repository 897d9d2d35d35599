// AIPArena (Node3D): a MuJoCo world inside the scene. Loads an MJCF file, steps it inside the
// physics tick, shows its geoms as meshes and answers questions about body poses.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/mujoco_world.h"
#include "gdx/classdb.h"

namespace aip {

class AIPArena : public gdx::Wrapped {
 public:
  static constexpr const char* kClassName = "AIPArena";
  static constexpr const char* kParentName = "Node3D";
  static void bind();

  // Properties.
  void set_model_path(const std::string& p_path) { model_path_ = p_path; }
  std::string get_model_path() const { return model_path_; }
  void set_substeps(int64_t p_substeps) { substeps_ = p_substeps < 1 ? 1 : p_substeps; }
  int64_t get_substeps() const { return substeps_; }
  void set_running(bool p_running) { running_ = p_running; }
  bool is_running() const { return running_; }
  void set_show_geoms(bool p_show) { show_geoms_ = p_show; }
  bool get_show_geoms() const { return show_geoms_; }

  // Methods.
  bool load_model(const std::string& p_path);
  bool is_loaded() const { return world_ != nullptr; }
  std::string get_last_error() const { return last_error_; }
  bool step(int64_t p_substeps);
  void reset();
  double get_time() const;
  double get_timestep() const;
  int64_t get_body_count() const;
  int64_t find_body(const std::string& p_name) const;
  std::string get_body_name(int64_t p_body) const;
  gdx::Transform3D get_body_transform(int64_t p_body) const;
  gdx::PackedFloat64Array get_body_positions() const;
  gdx::PackedFloat64Array get_qpos() const;
  bool set_qpos(const gdx::PackedFloat64Array& p_qpos);
  int64_t get_divergence_count() const;
  double get_physics_usec() const { return physics_usec_; }

  // Virtuals.
  void _ready();
  void _physics_process(double p_delta);

 private:
  void fail(const std::string& p_message);
  void build_geom_meshes();
  void clear_geom_meshes();
  void update_geom_meshes();

  std::string model_path_;
  int64_t substeps_ = 2;
  bool running_ = true;
  bool show_geoms_ = true;
  std::unique_ptr<World> world_;
  std::string last_error_;
  double physics_usec_ = 0.0;
  std::vector<std::pair<int, GDExtensionObjectPtr>> geom_nodes_;  // (geom id, MeshInstance3D)
};

}  // namespace aip
