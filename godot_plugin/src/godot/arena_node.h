// AIPArena (Node3D): the boxing arena inside the scene. Loads an MJCF file (the shipped
// arena.xml or any MuJoCo model), steps it inside the physics tick, drives the AIPFighter
// children through the core Arena, shows the geoms as meshes and reports falls, hits and resets.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/arena.h"
#include "core/body_mesh.h"
#include "gdx/classdb.h"

namespace aip {

class AIPFighter;

class AIPArena : public gdx::Wrapped {
 public:
  static constexpr const char* kClassName = "AIPArena";
  static constexpr const char* kParentName = "Node3D";
  static void bind();

  // How the boxers are drawn: one skinned body each (a Skeleton3D following the MuJoCo bodies),
  // or MuJoCo's geoms as separate capsules (a debug view).
  enum BodyView : int64_t { kBodyViewSkinned = 0, kBodyViewCapsules = 1, kBodyViewCount };

  // Properties.
  void set_model_path(const std::string& p_path) { model_path_ = p_path; }
  std::string get_model_path() const { return model_path_; }
  void set_substeps(int64_t p_substeps);
  int64_t get_substeps() const { return substeps_; }
  void set_running(bool p_running) { running_ = p_running; }
  bool is_running() const { return running_; }
  void set_show_geoms(bool p_show) { show_geoms_ = p_show; }
  bool get_show_geoms() const { return show_geoms_; }
  void set_body_view(int64_t p_view);
  int64_t get_body_view() const { return body_view_; }
  void set_body_mesh_path(const std::string& p_path) { body_mesh_path_ = p_path; }
  std::string get_body_mesh_path() const { return body_mesh_path_; }
  void set_reset_after_fall_s(double p_seconds);
  double get_reset_after_fall_s() const { return reset_after_fall_s_; }
  void set_hit_speed(double p_mps);
  double get_hit_speed() const { return hit_speed_mps_; }

  // Methods.
  bool load_model(const std::string& p_path);
  bool is_loaded() const { return arena_ != nullptr; }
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
  gdx::PackedFloat64Array get_qvel() const;
  bool set_qvel(const gdx::PackedFloat64Array& p_qvel);
  int64_t get_divergence_count() const;
  int64_t get_bout_count() const { return arena_ ? arena_->bout_count() : 0; }
  double get_physics_usec() const { return physics_usec_; }
  double get_policy_usec() const { return policy_usec_; }
  gdx::Array get_fighter_names() const;
  // The Skeleton3D that draws fighter p_fighter's body (null until a skinned body is built).
  gdx::Variant get_body_skeleton(const std::string& p_fighter) const;
  std::string get_model_sha256() const { return arena_ ? arena_->model_sha256() : ""; }
  // What the editor shows on the node (no model, a refused one, no fighters); also
  // _get_configuration_warnings.
  gdx::PackedStringArray get_configuration_warnings() const;

  // Virtuals.
  void _ready();
  void _physics_process(double p_delta);
  gdx::PackedStringArray _get_configuration_warnings() const { return get_configuration_warnings(); }

  // For AIPFighter.
  Arena* core() { return arena_.get(); }
  void attach_fighters();
  void report(const std::string& p_message);

 private:
  void fail(const std::string& p_message);
  // Whether p_body names a body of the loaded model; an error naming the range otherwise.
  bool check_body(const char* p_method, int64_t p_body) const;
  std::string join_fighter_names() const;
  void build_geom_meshes();
  void clear_geom_meshes();
  void build_skinned_bodies();
  void apply_body_view();
  void update_visuals();
  void after_tick(const TickStats& p_stats, const std::string& p_error);

  std::string model_path_;
  int64_t substeps_ = 2;
  bool running_ = true;
  bool show_geoms_ = true;
  double reset_after_fall_s_ = 2.0;
  double hit_speed_mps_ = rules::kHitSpeedMS;  // the rule's (trainer/aip/rules.py, docs/rules.md)
  std::unique_ptr<Arena> arena_;
  std::string last_error_;
  double physics_usec_ = 0.0;
  double policy_usec_ = 0.0;
  std::vector<bool> fallen_;
  double fall_timer_ = -1.0;  // seconds since the first fall of this bout, -1 when nobody is down
  std::vector<std::pair<int, GDExtensionObjectPtr>> geom_nodes_;  // (geom id, MeshInstance3D)
  std::vector<bool> geom_is_boxer_;  // per geom node: the geom belongs to a fighter's body
  int64_t body_view_ = kBodyViewSkinned;
  std::string body_mesh_path_ = "res://addons/aip/models/boxer_body.bin";
  std::unique_ptr<BodyMesh> body_mesh_;  // loaded once per body_mesh_path
  std::string body_mesh_source_;
  struct SkinnedBody {
    std::string fighter;
    GDExtensionObjectPtr skeleton = nullptr;  // Skeleton3D, child of the arena; its MeshInstance3D below it
    std::unique_ptr<BodyBinding> binding;
  };
  std::vector<SkinnedBody> skinned_;
  std::vector<Pose> bone_poses_;  // scratch
  std::vector<GDExtensionObjectPtr> fighters_;  // AIPFighter nodes by fighter index (null: none)
};

}  // namespace aip
