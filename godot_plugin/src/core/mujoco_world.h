// A MuJoCo model and its data, loaded from MJCF, stepped with divergence treated as data.
// Plain C++: no Godot headers. MuJoCo's error handler is replaced so that an error inside
// MuJoCo is recorded and reported instead of exiting the process.
#pragma once

#include <memory>
#include <string>

#include <mujoco/mujoco.h>

namespace aip {

// Replaces mju_user_error / mju_user_warning with handlers that record the message. Idempotent.
void install_mujoco_handlers();
// The last MuJoCo error recorded since the previous call (empty if none); clears it.
std::string take_mujoco_error();

class World {
 public:
  // Loaders return null and fill r_error (file, line and MuJoCo's message) on failure.
  static std::unique_ptr<World> load_file(const std::string& p_path, std::string* r_error);
  static std::unique_ptr<World> load_string(const std::string& p_xml, std::string* r_error);
  // MJCF text read by the caller (Godot's file API, a .pck), named p_name in messages. MuJoCo
  // parses it from a VFS holding this one file, so a model that names other files (<include>,
  // mesh, texture, height field or skin files) is refused with the first such file.
  static std::unique_ptr<World> load_buffer(const std::string& p_name, const std::string& p_xml, std::string* r_error);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  const mjModel* model() const { return model_; }
  mjData* data() { return data_; }
  const mjData* data() const { return data_; }
  double timestep() const { return model_->opt.timestep; }

  // Advances p_substeps physics steps. If the state diverges (non-finite values, MuJoCo's bad
  // acceleration warning, or a speed above max_speed), the world is reset to its initial state,
  // the divergence is counted, and false is returned with the reason in r_error.
  bool step(int p_substeps, std::string* r_error);
  // Back to keyframe 0 if the model has one, else the model's reference configuration.
  void reset();
  // Recomputes positions (xpos, xquat, geom poses) from qpos without advancing time.
  void forward_kinematics();

  int body_count() const { return model_->nbody; }
  int geom_count() const { return model_->ngeom; }
  int body_id(const std::string& p_name) const;
  std::string body_name(int p_id) const;
  std::string geom_name(int p_id) const;

  int divergence_count() const { return divergences_; }
  double max_speed = 1e3;  // generalized speed above which the state counts as diverged

 private:
  World(mjModel* p_model, mjData* p_data);
  static std::unique_ptr<World> from_model(mjModel* p_model, const std::string& p_what, std::string* r_error);
  bool state_is_finite() const;

  mjModel* model_ = nullptr;
  mjData* data_ = nullptr;
  int divergences_ = 0;
};

}  // namespace aip
