#include "arena_node.h"

#include <chrono>
#include <cstdio>
#include <set>

#include "convert.h"
#include "fighter_node.h"

namespace aip {

using gdx::Variant;

// A float for a message: "0.6", not "0.600000".
static std::string number(double p_value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%g", p_value);
  return text;
}

// The GDScript names of BodyView, in its order (AIPArena.BODY_VIEW_SKINNED...).
const char* const kBodyViewConstants[] = {"BODY_VIEW_SKINNED", "BODY_VIEW_CAPSULES"};
static_assert(sizeof(kBodyViewConstants) / sizeof(kBodyViewConstants[0]) == AIPArena::kBodyViewCount);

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
  gdx::bind_method<&A::set_body_view>(c, "set_body_view", {"view"});
  gdx::bind_method<&A::get_body_view>(c, "get_body_view");
  gdx::bind_method<&A::set_body_mesh_path>(c, "set_body_mesh_path", {"path"});
  gdx::bind_method<&A::get_body_mesh_path>(c, "get_body_mesh_path");
  gdx::bind_method<&A::get_body_skeleton>(c, "get_body_skeleton", {"fighter"});
  gdx::bind_method<&A::set_reset_after_fall_s>(c, "set_reset_after_fall_s", {"seconds"});
  gdx::bind_method<&A::get_reset_after_fall_s>(c, "get_reset_after_fall_s");
  gdx::bind_method<&A::set_hit_speed>(c, "set_hit_speed", {"meters_per_second"});
  gdx::bind_method<&A::get_hit_speed>(c, "get_hit_speed");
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
  gdx::bind_method<&A::get_qvel>(c, "get_qvel");
  gdx::bind_method<&A::set_qvel>(c, "set_qvel", {"qvel"});
  gdx::bind_method<&A::get_divergence_count>(c, "get_divergence_count");
  gdx::bind_method<&A::get_bout_count>(c, "get_bout_count");
  gdx::bind_method<&A::get_physics_usec>(c, "get_physics_usec");
  gdx::bind_method<&A::get_policy_usec>(c, "get_policy_usec");
  gdx::bind_method<&A::get_fighter_names>(c, "get_fighter_names");
  gdx::bind_method<&A::get_model_sha256>(c, "get_model_sha256");
  gdx::bind_method<&A::get_configuration_warnings>(c, "get_configuration_warnings");

  gdx::bind_property(c, "model_path", GDEXTENSION_VARIANT_TYPE_STRING, "set_model_path", "get_model_path",
                     gdx::kHintFile, "*.xml");
  gdx::bind_property(c, "substeps", GDEXTENSION_VARIANT_TYPE_INT, "set_substeps", "get_substeps", gdx::kHintRange,
                     "1,64,1");
  gdx::bind_property(c, "running", GDEXTENSION_VARIANT_TYPE_BOOL, "set_running", "is_running");
  gdx::bind_property(c, "show_geoms", GDEXTENSION_VARIANT_TYPE_BOOL, "set_show_geoms", "get_show_geoms");
  for (int64_t i = 0; i < kBodyViewCount; ++i) gdx::bind_integer_constant(c, "BodyView", kBodyViewConstants[i], i);
  gdx::bind_enum_property(c, "body_view", "set_body_view", "get_body_view", "BodyView", "Skinned,Capsules");
  gdx::bind_property(c, "body_mesh_path", GDEXTENSION_VARIANT_TYPE_STRING, "set_body_mesh_path", "get_body_mesh_path",
                     gdx::kHintFile, "*.bin");
  gdx::bind_property(c, "reset_after_fall_s", GDEXTENSION_VARIANT_TYPE_FLOAT, "set_reset_after_fall_s",
                     "get_reset_after_fall_s", gdx::kHintRange, "0,30,0.1");
  gdx::bind_property(c, "hit_speed", GDEXTENSION_VARIANT_TYPE_FLOAT, "set_hit_speed", "get_hit_speed",
                     gdx::kHintRange, "0,20,0.1");

  gdx::bind_signal(c, "model_loaded");
  gdx::bind_signal(c, "simulation_diverged", {{"reason", GDEXTENSION_VARIANT_TYPE_STRING}});
  gdx::bind_signal(c, "fighter_fell", {{"fighter", GDEXTENSION_VARIANT_TYPE_STRING}});
  gdx::bind_signal(c, "bout_reset");
  gdx::bind_signal(c, "hit_landed", {{"attacker", GDEXTENSION_VARIANT_TYPE_STRING},
                                     {"target", GDEXTENSION_VARIANT_TYPE_STRING},
                                     {"body", GDEXTENSION_VARIANT_TYPE_STRING},
                                     {"speed", GDEXTENSION_VARIANT_TYPE_FLOAT}});

  gdx::bind_virtual<&A::_ready>("_ready");
  gdx::bind_virtual<&A::_physics_process>("_physics_process");
  gdx::bind_virtual<&A::_get_configuration_warnings>("_get_configuration_warnings");
}

gdx::PackedStringArray AIPArena::get_configuration_warnings() const {
  std::vector<std::string> out;
  if (model_path_.empty()) {
    out.push_back("Set model_path to an arena MJCF, e.g. res://addons/aip/models/arena.xml.");
  } else if (!arena_) {
    out.push_back("model_path: " + (last_error_.empty() ? "the model is not loaded yet" : last_error_));
  } else if (arena_->fighter_count() > 0) {
    bool any = false;
    for (GDExtensionObjectPtr f : fighters_) any = any || f;
    if (!any) out.push_back("No AIPFighter child drives a boxer: add one per fighter (" + join_fighter_names() + ").");
  }
  return gdx::PackedStringArray(out);
}

std::string AIPArena::join_fighter_names() const {
  std::string names;
  for (int k = 0; arena_ && k < arena_->fighter_count(); ++k) names += (k ? ", " : "") + arena_->layout(k).name;
  return names;
}

void AIPArena::fail(const std::string& p_message) {
  last_error_ = p_message;
  GDX_ERROR("AIPArena: " + p_message);
}

void AIPArena::report(const std::string& p_message) { fail(p_message); }

void AIPArena::set_substeps(int64_t p_substeps) {
  if (p_substeps < 1) {
    fail("substeps " + std::to_string(p_substeps) + " refused: expected at least 1 physics step per physics tick; it stays " +
         std::to_string(substeps_));
    return;
  }
  substeps_ = p_substeps;
}

void AIPArena::set_body_view(int64_t p_view) {
  if (p_view < 0 || p_view >= kBodyViewCount) {
    fail("body_view " + std::to_string(p_view) + " refused: expected AIPArena.BODY_VIEW_SKINNED (0) or AIPArena.BODY_VIEW_CAPSULES (1); it stays " +
         kBodyViewConstants[body_view_]);
    return;
  }
  body_view_ = p_view;
  apply_body_view();
}

gdx::Variant AIPArena::get_body_skeleton(const std::string& p_fighter) const {
  for (const SkinnedBody& body : skinned_)
    if (body.fighter == p_fighter) return gdx::Variant::from_object(body.skeleton);
  return {};
}

void AIPArena::set_reset_after_fall_s(double p_seconds) {
  if (!(p_seconds >= 0.0)) {
    fail("reset_after_fall_s " + number(p_seconds) + " refused: expected 0 (never) or more seconds; it stays " +
         number(reset_after_fall_s_));
    return;
  }
  reset_after_fall_s_ = p_seconds;
}

void AIPArena::set_hit_speed(double p_mps) {
  if (!(p_mps >= 0.0)) {
    fail("hit_speed " + number(p_mps) + " refused: expected a speed of 0 m/s or more; it stays " +
         number(hit_speed_mps_));
    return;
  }
  hit_speed_mps_ = p_mps;
  if (arena_) arena_->hit_speed_mps = p_mps;
}

bool AIPArena::load_model(const std::string& p_path) {
  clear_geom_meshes();
  arena_.reset();
  model_path_ = p_path;
  if (p_path.empty()) {
    fail("no model_path set");
    return false;
  }
  std::string error;
  // Through Godot's file API, so that the model loads from an exported .pck as from a folder.
  std::string bytes;
  if (gdx::read_file(p_path, &bytes, &error))
    arena_ = Arena::load_buffer(p_path, bytes, &error);
  else
    error = "cannot load MJCF '" + p_path + "': " + error;
  if (!arena_) {
    fail(error);  // the node stays inert: nothing is stepped until a model loads
    attach_fighters();  // they lose their arena
    gdx::node_update_configuration_warnings(owner());
    return false;
  }
  arena_->hit_speed_mps = hit_speed_mps_;
  last_error_.clear();
  fallen_.assign(size_t(arena_->fighter_count()), false);
  fall_timer_ = -1;
  if (show_geoms_) {
    build_geom_meshes();
    build_skinned_bodies();
    apply_body_view();
  }
  attach_fighters();
  gdx::node_update_configuration_warnings(owner());
  gdx::emit_signal(owner(), gdx::StringName("model_loaded"), nullptr, 0);
  return true;
}

void AIPArena::attach_fighters() {
  fighters_.assign(arena_ ? size_t(arena_->fighter_count()) : 0, nullptr);
  const int64_t n = gdx::node_get_child_count(owner());
  for (int64_t i = 0; i < n; ++i) {
    AIPFighter* f = gdx::instance_of<AIPFighter>(gdx::node_get_child(owner(), i));
    if (!f) continue;
    const int index = arena_ ? arena_->fighter_index(f->get_fighter()) : -1;
    std::string problem;
    if (arena_ && index < 0) {
      std::string names;
      for (int k = 0; k < arena_->fighter_count(); ++k) names += (k ? ", " : "") + arena_->layout(k).name;
      problem = "the arena model has no fighter '" + f->get_fighter() + "' (it has: " + (names.empty() ? "none" : names) + ")";
      fail("AIPFighter '" + f->get_fighter() + "': " + problem);
    } else if (index >= 0 && fighters_[size_t(index)]) {
      problem = "another AIPFighter of this arena already drives fighter '" + f->get_fighter() + "': this one is ignored";
      fail("two AIPFighter nodes drive fighter '" + f->get_fighter() + "'; the second is ignored");
      f->attach(nullptr, -1, problem);
      continue;
    }
    if (index >= 0) fighters_[size_t(index)] = f->owner();
    f->attach(arena_ ? this : nullptr, index, problem);
  }
}

void AIPArena::after_tick(const TickStats& p_stats, const std::string& p_error) {
  physics_usec_ = p_stats.physics_usec;
  policy_usec_ = p_stats.policy_usec;
  if (p_stats.diverged) {
    last_error_ = p_error;
    GDX_WARNING("AIPArena: " + p_error);
    Variant reason(p_error);
    gdx::emit_signal(owner(), gdx::StringName("simulation_diverged"), &reason, 1);
    fallen_.assign(fallen_.size(), false);
    fall_timer_ = -1;
    gdx::emit_signal(owner(), gdx::StringName("bout_reset"), nullptr, 0);
    return;
  }
  for (int f = 0; f < arena_->fighter_count(); ++f) {
    const std::string why = arena_->take_fighter_error(f);
    if (why.empty()) continue;
    if (AIPFighter* node = gdx::instance_of<AIPFighter>(fighters_[size_t(f)])) {
      node->report(why);
    } else {
      fail("fighter '" + arena_->layout(f).name + "': " + why);
    }
  }
  for (const HitEvent& h : arena_->hits()) {
    Variant args[4] = {Variant(arena_->layout(h.attacker).name), Variant(arena_->layout(h.target).name),
                       Variant(arena_->world().body_name(h.target_body)), Variant(h.speed_mps)};
    gdx::emit_signal(owner(), gdx::StringName("hit_landed"), args, 4);
  }
  for (int f = 0; f < arena_->fighter_count(); ++f) {
    const bool down = arena_->fallen(f);
    if (down && !fallen_[size_t(f)]) {
      Variant name(arena_->layout(f).name);
      gdx::emit_signal(owner(), gdx::StringName("fighter_fell"), &name, 1);
      if (fall_timer_ < 0) fall_timer_ = 0;
    }
    // Down until the bout resets: a body bouncing on the canvas is the same knockdown.
    fallen_[size_t(f)] = fallen_[size_t(f)] || down;
  }
}

bool AIPArena::step(int64_t p_substeps) {
  if (p_substeps < 1) {
    fail("step(" + std::to_string(p_substeps) + ") refused: expected at least 1 physics step");
    return false;
  }
  if (!arena_) {
    GDX_WARN_ONCE("AIPArena.step: no model loaded");
    return false;
  }
  std::string error;
  const TickStats stats = arena_->tick(int(p_substeps), &error);
  after_tick(stats, error);
  update_visuals();
  return !stats.diverged;
}

void AIPArena::reset() {
  if (!arena_) return;
  arena_->reset_bout();
  fallen_.assign(fallen_.size(), false);
  fall_timer_ = -1;
  update_visuals();
  gdx::emit_signal(owner(), gdx::StringName("bout_reset"), nullptr, 0);
}

double AIPArena::get_time() const { return arena_ ? arena_->world().data()->time : 0.0; }
double AIPArena::get_timestep() const { return arena_ ? arena_->world().timestep() : 0.0; }
int64_t AIPArena::get_body_count() const { return arena_ ? arena_->world().body_count() : 0; }
int64_t AIPArena::find_body(const std::string& p_name) const { return arena_ ? arena_->world().body_id(p_name) : -1; }
std::string AIPArena::get_body_name(int64_t p_body) const {
  if (!check_body("get_body_name", p_body)) return "";
  return arena_->world().body_name(int(p_body));
}

bool AIPArena::check_body(const char* p_method, int64_t p_body) const {
  if (!arena_) {
    GDX_ERROR(std::string("AIPArena.") + p_method + "(" + std::to_string(p_body) + ") refused: no model loaded");
    return false;
  }
  const int n = arena_->world().body_count();
  if (p_body >= 0 && p_body < n) return true;
  GDX_ERROR(std::string("AIPArena.") + p_method + "(" + std::to_string(p_body) + ") refused: no body " + std::to_string(p_body) +
            " (the model has bodies 0 to " + std::to_string(n - 1) + ")");
  return false;
}
int64_t AIPArena::get_divergence_count() const { return arena_ ? arena_->world().divergence_count() : 0; }

gdx::Array AIPArena::get_fighter_names() const {
  gdx::Array out;
  for (int f = 0; arena_ && f < arena_->fighter_count(); ++f) out.push_back(Variant(arena_->layout(f).name));
  return out;
}

gdx::Transform3D AIPArena::get_body_transform(int64_t p_body) const {
  if (!check_body("get_body_transform", p_body)) return {};
  const mjData* d = arena_->world().data();
  return convert::transform_to_godot(d->xpos + 3 * p_body, d->xmat + 9 * p_body);
}

gdx::PackedFloat64Array AIPArena::get_body_positions() const {
  if (!arena_) return {};
  const mjData* d = arena_->world().data();
  return gdx::PackedFloat64Array(std::vector<double>(d->xpos, d->xpos + 3 * arena_->world().body_count()));
}

gdx::PackedFloat64Array AIPArena::get_qpos() const {
  if (!arena_) return {};
  const mjData* d = arena_->world().data();
  return gdx::PackedFloat64Array(std::vector<double>(d->qpos, d->qpos + arena_->world().model()->nq));
}

bool AIPArena::set_qpos(const gdx::PackedFloat64Array& p_qpos) {
  if (!arena_) return false;
  std::vector<double> q = p_qpos.to_vector();
  const int nq = arena_->world().model()->nq;
  if (int(q.size()) != nq) {
    fail("set_qpos: got " + std::to_string(q.size()) + " values, the model has nq = " + std::to_string(nq));
    return false;
  }
  std::copy(q.begin(), q.end(), arena_->world().data()->qpos);
  arena_->world().forward_kinematics();
  arena_->rebase_hits();  // hit speeds are measured from the pose written, not from before it
  update_visuals();
  return true;
}

gdx::PackedFloat64Array AIPArena::get_qvel() const {
  if (!arena_) return {};
  const mjData* d = arena_->world().data();
  return gdx::PackedFloat64Array(std::vector<double>(d->qvel, d->qvel + arena_->world().model()->nv));
}

bool AIPArena::set_qvel(const gdx::PackedFloat64Array& p_qvel) {
  if (!arena_) return false;
  std::vector<double> v = p_qvel.to_vector();
  const int nv = arena_->world().model()->nv;
  if (int(v.size()) != nv) {
    fail("set_qvel: got " + std::to_string(v.size()) + " values, the model has nv = " + std::to_string(nv));
    return false;
  }
  std::copy(v.begin(), v.end(), arena_->world().data()->qvel);
  return true;
}

void AIPArena::_ready() {
  if (!model_path_.empty() && !arena_) load_model(model_path_);
}

void AIPArena::_physics_process(double p_delta) {
  if (!arena_ || !running_ || gdx::is_editor_hint()) return;
  step(substeps_);
  // After a knockdown the bout resets when its count has run out.
  if (fall_timer_ >= 0) {
    fall_timer_ += p_delta;
    if (reset_after_fall_s_ > 0 && fall_timer_ >= reset_after_fall_s_) reset();
  }
}

// --- geom meshes ---------------------------------------------------------------------------

void AIPArena::clear_geom_meshes() {
  for (auto& entry : geom_nodes_) gdx::node_queue_free(entry.second);
  geom_nodes_.clear();
  geom_is_boxer_.clear();
  for (SkinnedBody& body : skinned_) gdx::node_queue_free(body.skeleton);
  skinned_.clear();
}

void AIPArena::build_geom_meshes() {
  const mjModel* m = arena_->world().model();
  std::set<int> boxer_bodies;
  for (int f = 0; f < arena_->fighter_count(); ++f)
    for (int b = 0; b < m->nbody; ++b)
      if (arena_->world().body_name(b).rfind(arena_->layout(f).name + "/", 0) == 0) boxer_bodies.insert(b);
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
    const std::string name = arena_->world().geom_name(g);
    gdx::node_set_name(node, name.empty() ? "geom_" + std::to_string(g) : name);
    gdx::node_add_child(owner(), node);
    geom_nodes_.emplace_back(g, node);
    geom_is_boxer_.push_back(boxer_bodies.count(m->geom_bodyid[g]) > 0);
  }
  update_visuals();
}

// --- skinned bodies ------------------------------------------------------------------------

void AIPArena::build_skinned_bodies() {
  if (arena_->fighter_count() == 0) return;
  std::string error;
  if (!body_mesh_ || body_mesh_source_ != body_mesh_path_) {
    std::string bytes;
    if (gdx::read_file(body_mesh_path_, &bytes, &error))
      body_mesh_ = BodyMesh::parse(bytes, body_mesh_path_, &error);
    else
      error = body_mesh_path_ + ": cannot be read (" + error + "; make build writes it with tools/boxer_mesh.py)";
    body_mesh_source_ = body_mesh_path_;
    if (!body_mesh_) {
      GDX_WARNING("AIPArena: body_mesh_path: " + error + "; the boxers are drawn as capsules");
      return;
    }
  }
  const BodyMesh& mesh = *body_mesh_;
  const int nv = mesh.vertex_count();
  // Vertices and normals in Godot's frame; triangles wound clockwise, Godot's front face.
  std::vector<gdx::Vector3> positions(static_cast<size_t>(nv)), normals(static_cast<size_t>(nv));
  for (int v = 0; v < nv; ++v) {
    const double p[3] = {mesh.positions[3 * v], mesh.positions[3 * v + 1], mesh.positions[3 * v + 2]};
    const double n[3] = {mesh.normals[3 * v], mesh.normals[3 * v + 1], mesh.normals[3 * v + 2]};
    positions[size_t(v)] = convert::position_to_godot(p);
    normals[size_t(v)] = convert::position_to_godot(n);
  }
  std::vector<int32_t> indices(mesh.triangles.size()), bones(mesh.bone_ids.begin(), mesh.bone_ids.end());
  for (size_t t = 0; t + 2 < mesh.triangles.size(); t += 3) {
    indices[t] = int32_t(mesh.triangles[t]);
    indices[t + 1] = int32_t(mesh.triangles[t + 2]);
    indices[t + 2] = int32_t(mesh.triangles[t + 1]);
  }
  const gdx::PackedVector3Array positions_array(positions), normals_array(normals);
  const gdx::PackedInt32Array bones_array(bones), indices_array(indices);
  const gdx::PackedFloat32Array weights_array(mesh.weights);

  for (int f = 0; f < arena_->fighter_count(); ++f) {
    const std::string fighter = arena_->layout(f).name;
    auto binding = BodyBinding::bind(mesh, arena_->world().model(), fighter, &error);
    if (!binding) {
      GDX_WARNING("AIPArena: " + body_mesh_path_ + ": " + error + "; fighter '" + fighter + "' is drawn as capsules");
      continue;
    }
    std::vector<gdx::Color> colors(static_cast<size_t>(nv));
    for (int v = 0; v < nv; ++v) {
      const float* c = binding->region_rgba.data() + 4 * mesh.region_ids[size_t(v)];
      colors[size_t(v)] = {c[0], c[1], c[2], c[3]};
    }
    gdx::Array arrays;
    for (int64_t k = 0; k < gdx::api::kEnumMesh_ARRAY_MAX; ++k) {
      if (k == gdx::api::kEnumMesh_ARRAY_VERTEX) arrays.push_back(Variant(positions_array));
      else if (k == gdx::api::kEnumMesh_ARRAY_NORMAL) arrays.push_back(Variant(normals_array));
      else if (k == gdx::api::kEnumMesh_ARRAY_COLOR) arrays.push_back(Variant(gdx::PackedColorArray(colors)));
      else if (k == gdx::api::kEnumMesh_ARRAY_BONES) arrays.push_back(Variant(bones_array));
      else if (k == gdx::api::kEnumMesh_ARRAY_WEIGHTS) arrays.push_back(Variant(weights_array));
      else if (k == gdx::api::kEnumMesh_ARRAY_INDEX) arrays.push_back(Variant(indices_array));
      else arrays.push_back(Variant());
    }
    GDExtensionObjectPtr array_mesh = gdx::construct_object("ArrayMesh");
    gdx::array_mesh_add_triangles(array_mesh, arrays);

    // Bones in the mesh's order, resting in the bind pose; the skin maps each back to its body frame.
    GDExtensionObjectPtr skeleton = gdx::construct_object("Skeleton3D");
    gdx::node_set_name(skeleton, fighter + "_body");
    GDExtensionObjectPtr skin = gdx::construct_object("Skin");
    for (size_t b = 0; b < mesh.bones.size(); ++b) {
      const BodyMesh::Bone& bone = mesh.bones[b];
      const int64_t index = gdx::skeleton_add_bone(skeleton, bone.name);
      const Pose rest = bone.parent < 0 ? bone.bind : relative_pose(mesh.bones[size_t(bone.parent)].bind, bone.bind);
      if (bone.parent >= 0) gdx::skeleton_set_bone_parent(skeleton, index, bone.parent);
      gdx::skeleton_set_bone_rest(skeleton, index, convert::transform_to_godot(rest.pos, rest.mat));
      const Pose bind = inverse_pose(bone.bind);
      gdx::skin_add_bind(skin, index, convert::transform_to_godot(bind.pos, bind.mat));
    }
    GDExtensionObjectPtr material = gdx::construct_object("StandardMaterial3D");
    gdx::material_set_flag(material, gdx::api::kEnumBaseMaterial3D_FLAG_ALBEDO_FROM_VERTEX_COLOR, true);
    gdx::material_set_flag(material, gdx::api::kEnumBaseMaterial3D_FLAG_SRGB_VERTEX_COLOR, true);
    gdx::material_set_roughness(material, 0.75);
    GDExtensionObjectPtr instance = gdx::construct_object("MeshInstance3D");
    gdx::node_set_name(instance, "mesh");
    gdx::mesh_instance_set_mesh(instance, array_mesh);
    gdx::mesh_instance_set_skin(instance, skin);
    gdx::geometry_set_material_override(instance, material);
    gdx::mesh_instance_set_skeleton_path(instance, "..");  // the Skeleton3D it hangs from
    gdx::node_add_child(skeleton, instance);
    gdx::node_add_child(owner(), skeleton);
    skinned_.push_back({fighter, skeleton, std::move(binding)});
  }
}

void AIPArena::apply_body_view() {
  const bool skinned = body_view_ == kBodyViewSkinned;
  for (const SkinnedBody& body : skinned_) gdx::node3d_set_visible(body.skeleton, skinned);
  for (size_t i = 0; i < geom_nodes_.size(); ++i) {
    if (!geom_is_boxer_[i]) continue;
    // A fighter without a skinned body keeps its capsules.
    const std::string name = arena_ ? arena_->world().geom_name(geom_nodes_[i].first) : "";
    bool drawn_skinned = false;
    for (const SkinnedBody& body : skinned_) drawn_skinned = drawn_skinned || name.rfind(body.fighter + "/", 0) == 0;
    gdx::node3d_set_visible(geom_nodes_[i].second, !(skinned && drawn_skinned));
  }
  update_visuals();
}

void AIPArena::update_visuals() {
  if (!arena_) return;
  const mjData* d = arena_->world().data();
  for (const auto& [g, node] : geom_nodes_)
    gdx::node3d_set_transform(node, convert::transform_to_godot(d->geom_xpos + 3 * g, d->geom_xmat + 9 * g));
  // Bone poses in the parent bone's frame, so that each bone's global pose is its body's.
  for (const SkinnedBody& body : skinned_) {
    if (body_view_ != kBodyViewSkinned) break;
    body.binding->bone_poses(*body_mesh_, d, &bone_poses_);
    for (size_t b = 0; b < bone_poses_.size(); ++b)
      gdx::skeleton_set_bone_pose(body.skeleton, int64_t(b), convert::transform_to_godot(bone_poses_[b].pos, bone_poses_[b].mat));
  }
  for (GDExtensionObjectPtr object : fighters_)
    if (AIPFighter* f = gdx::instance_of<AIPFighter>(object)) f->follow_root();
}

}  // namespace aip
