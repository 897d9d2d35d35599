#include "arena_node.h"

#include <chrono>

#include "convert.h"

namespace aip {

using gdx::Variant;

void AIPArena::bind() {
  using A = AIPArena;
  const char* c = kClassName;
  gdx::bind_method<&A::set_model_path>(c, "set_model_path", {"path"});
  gdx::bind_method<&A::get_model_path>(c, "get_model_path");
  gdx::bind_method<&A::set_substeps>(c, "set_substeps", {"substeps"});
  gdx::bind_method<&A::get_substeps>(c, "get_substeps");
  gdx::bind_method<&A::set_running>(c, "set_running", {"running"});
  gdx::bind_method<&A::is_running>(c, "is_running");
  gdx::bind_method<&A::set_show_geoms>(c, "set_show_geoms", {"show"});
  gdx::bind_method<&A::get_show_geoms>(c, "get_show_geoms");
  gdx::bind_method<&A::load_model>(c, "load_model", {"path"});
  gdx::bind_method<&A::is_loaded>(c, "is_loaded");
  gdx::bind_method<&A::get_last_error>(c, "get_last_error");
  gdx::bind_method<&A::step>(c, "step", {"substeps"});
  gdx::bind_method<&A::reset>(c, "reset");
  gdx::bind_method<&A::get_time>(c, "get_time");
  gdx::bind_method<&A::get_timestep>(c, "get_timestep");
  gdx::bind_method<&A::get_body_count>(c, "get_body_count");
  gdx::bind_method<&A::find_body>(c, "find_body", {"name"});
  gdx::bind_method<&A::get_body_name>(c, "get_body_name", {"body"});
  gdx::bind_method<&A::get_body_transform>(c, "get_body_transform", {"body"});
  gdx::bind_method<&A::get_body_positions>(c, "get_body_positions");
  gdx::bind_method<&A::get_qpos>(c, "get_qpos");
  gdx::bind_method<&A::set_qpos>(c, "set_qpos", {"qpos"});
  gdx::bind_method<&A::get_divergence_count>(c, "get_divergence_count");
  gdx::bind_method<&A::get_physics_usec>(c, "get_physics_usec");

  gdx::bind_property(c, "model_path", GDEXTENSION_VARIANT_TYPE_STRING, "set_model_path", "get_model_path",
                     gdx::kHintFile, "*.xml");
  gdx::bind_property(c, "substeps", GDEXTENSION_VARIANT_TYPE_INT, "set_substeps", "get_substeps", gdx::kHintRange,
                     "1,64,1");
  gdx::bind_property(c, "running", GDEXTENSION_VARIANT_TYPE_BOOL, "set_running", "is_running");
  gdx::bind_property(c, "show_geoms", GDEXTENSION_VARIANT_TYPE_BOOL, "set_show_geoms", "get_show_geoms");

  gdx::bind_signal(c, "model_loaded");
  gdx::bind_signal(c, "simulation_diverged", {{"reason", GDEXTENSION_VARIANT_TYPE_STRING}});

  gdx::bind_virtual<&A::_ready>("_ready");
  gdx::bind_virtual<&A::_physics_process>("_physics_process");
}

void AIPArena::fail(const std::string& p_message) {
  last_error_ = p_message;
  GDX_ERROR("AIPArena: " + p_message);
}

bool AIPArena::load_model(const std::string& p_path) {
  clear_geom_meshes();
  world_.reset();
  model_path_ = p_path;
  if (p_path.empty()) {
    fail("no model_path set");
    return false;
  }
  std::string error;
  const std::string file = gdx::globalize_path(p_path);
  world_ = World::load_file(file, &error);
  if (!world_) {
    fail(error);  // the node stays inert: nothing is stepped until a model loads
    return false;
  }
  last_error_.clear();
  if (show_geoms_) build_geom_meshes();
  gdx::emit_signal(owner(), gdx::StringName("model_loaded"), nullptr, 0);
  return true;
}

bool AIPArena::step(int64_t p_substeps) {
  if (!world_) {
    GDX_WARN_ONCE("AIPArena.step: no model loaded");
    return false;
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::string error;
  const bool ok = world_->step(int(p_substeps), &error);
  physics_usec_ = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  if (!ok) {
    last_error_ = error;
    GDX_WARNING("AIPArena: " + error);
    Variant reason(error);
    gdx::emit_signal(owner(), gdx::StringName("simulation_diverged"), &reason, 1);
  }
  update_geom_meshes();
  return ok;
}

void AIPArena::reset() {
  if (!world_) return;
  world_->reset();
  update_geom_meshes();
}

double AIPArena::get_time() const { return world_ ? world_->data()->time : 0.0; }
double AIPArena::get_timestep() const { return world_ ? world_->timestep() : 0.0; }
int64_t AIPArena::get_body_count() const { return world_ ? world_->body_count() : 0; }
int64_t AIPArena::find_body(const std::string& p_name) const { return world_ ? world_->body_id(p_name) : -1; }
std::string AIPArena::get_body_name(int64_t p_body) const { return world_ ? world_->body_name(int(p_body)) : ""; }
int64_t AIPArena::get_divergence_count() const { return world_ ? world_->divergence_count() : 0; }

gdx::Transform3D AIPArena::get_body_transform(int64_t p_body) const {
  if (!world_ || p_body < 0 || p_body >= world_->body_count()) {
    GDX_WARN_ONCE("AIPArena.get_body_transform: body index out of range or no model");
    return {};
  }
  const mjData* d = world_->data();
  return convert::transform_to_godot(d->xpos + 3 * p_body, d->xmat + 9 * p_body);
}

gdx::PackedFloat64Array AIPArena::get_body_positions() const {
  if (!world_) return {};
  const mjData* d = world_->data();
  return gdx::PackedFloat64Array(std::vector<double>(d->xpos, d->xpos + 3 * world_->body_count()));
}

gdx::PackedFloat64Array AIPArena::get_qpos() const {
  if (!world_) return {};
  const mjData* d = world_->data();
  return gdx::PackedFloat64Array(std::vector<double>(d->qpos, d->qpos + world_->model()->nq));
}

bool AIPArena::set_qpos(const gdx::PackedFloat64Array& p_qpos) {
  if (!world_) return false;
  std::vector<double> q = p_qpos.to_vector();
  if (int(q.size()) != world_->model()->nq) {
    fail("set_qpos: got " + std::to_string(q.size()) + " values, the model has nq = " + std::to_string(world_->model()->nq));
    return false;
  }
  std::copy(q.begin(), q.end(), world_->data()->qpos);
  world_->forward_kinematics();
  update_geom_meshes();
  return true;
}

void AIPArena::_ready() {
  if (!model_path_.empty() && !world_) load_model(model_path_);
}

void AIPArena::_physics_process(double) {
  if (!world_ || !running_ || gdx::is_editor_hint()) return;
  step(substeps_);
}

// --- geom meshes ---------------------------------------------------------------------------

void AIPArena::clear_geom_meshes() {
  for (auto& entry : geom_nodes_) gdx::node_queue_free(entry.second);
  geom_nodes_.clear();
}

void AIPArena::build_geom_meshes() {
  const mjModel* m = world_->model();
  for (int g = 0; g < m->ngeom; ++g) {
    if (m->geom_group[g] > 2) continue;  // MuJoCo shows groups 0-2 by default
    const double* size = m->geom_size + 3 * g;
    GDExtensionObjectPtr mesh = nullptr;
    switch (m->geom_type[g]) {
      case mjGEOM_CAPSULE:
        mesh = gdx::construct_object("CapsuleMesh");
        gdx::capsule_mesh_set(mesh, size[0], 2.0 * (size[1] + size[0]));
        break;
      case mjGEOM_SPHERE:
        mesh = gdx::construct_object("SphereMesh");
        gdx::sphere_mesh_set(mesh, size[0], 2.0 * size[0]);
        break;
      case mjGEOM_BOX:
        mesh = gdx::construct_object("BoxMesh");
        gdx::box_mesh_set_size(mesh, convert::box_size_to_godot(size));
        break;
      case mjGEOM_PLANE: {
        mesh = gdx::construct_object("PlaneMesh");
        const float sx = size[0] > 0 ? float(2 * size[0]) : 20.0f, sy = size[1] > 0 ? float(2 * size[1]) : 20.0f;
        gdx::plane_mesh_set_size(mesh, {sx, sy});
        break;
      }
      default:
        continue;  // other shapes are not drawn yet
    }
    const float* rgba = m->geom_matid[g] >= 0 ? m->mat_rgba + 4 * m->geom_matid[g] : m->geom_rgba + 4 * g;
    // A textured floor is white in MuJoCo's material (the texture carries the colour): use grey.
    static const float kFloorRgba[4] = {0.30f, 0.32f, 0.34f, 1.0f};
    if (m->geom_type[g] == mjGEOM_PLANE) rgba = kFloorRgba;
    GDExtensionObjectPtr material = gdx::construct_object("StandardMaterial3D");
    gdx::material_set_albedo(material, {rgba[0], rgba[1], rgba[2], rgba[3]});
    gdx::material_set_roughness(material, 0.8);

    GDExtensionObjectPtr node = gdx::construct_object("MeshInstance3D");
    gdx::mesh_instance_set_mesh(node, mesh);
    gdx::geometry_set_material_override(node, material);
    const std::string name = world_->geom_name(g);
    gdx::node_set_name(node, name.empty() ? "geom_" + std::to_string(g) : name);
    gdx::node_add_child(owner(), node);
    geom_nodes_.emplace_back(g, node);
  }
  update_geom_meshes();
}

void AIPArena::update_geom_meshes() {
  if (!world_) return;
  const mjData* d = world_->data();
  for (const auto& [g, node] : geom_nodes_)
    gdx::node3d_set_transform(node, convert::transform_to_godot(d->geom_xpos + 3 * g, d->geom_xmat + 9 * g));
}

}  // namespace aip
