#include "engine.h"

namespace gdx {

namespace {

// Every engine method the glue calls, resolved in init_engine().
enum BindId {
  kObjectNotification, kObjectEmitSignal, kObjectNotifyPropertyListChanged, kNodeAddChild, kNodeSetName, kNodeQueueFree,
  kNodeGetChildCount, kNodeGetChild, kNodeGetParent, kNodeUpdateConfigurationWarnings,
  kNode3DSetTransform, kNode3DSetVisible, kMeshInstanceSetMesh, kGeometrySetMaterialOverride,
  kCapsuleSetRadius, kCapsuleSetHeight, kSphereSetRadius, kSphereSetHeight, kBoxSetSize,
  kPlaneSetSize, kMaterialSetAlbedo, kMaterialSetRoughness,
  kEngineIsEditorHint, kArrayMeshAddSurface, kSkeletonAddBone, kSkeletonSetBoneParent, kSkeletonSetBoneRest,
  kSkeletonSetBonePose, kSkinAddBind, kMeshInstanceSetSkin, kMeshInstanceSetSkeletonPath, kMaterialSetFlag,
  kFileAccessFileExists, kFileAccessGetFileAsBytes, kFileAccessGetOpenError, kBindCount
};

const api::ClassMethod* const kBindDescs[kBindCount] = {
    &api::Object_notification, &api::Object_emit_signal, &api::Object_notify_property_list_changed, &api::Node_add_child, &api::Node_set_name,
    &api::Node_queue_free, &api::Node_get_child_count, &api::Node_get_child, &api::Node_get_parent,
    &api::Node_update_configuration_warnings,
    &api::Node3D_set_transform, &api::Node3D_set_visible,
    &api::MeshInstance3D_set_mesh, &api::GeometryInstance3D_set_material_override,
    &api::CapsuleMesh_set_radius, &api::CapsuleMesh_set_height, &api::SphereMesh_set_radius,
    &api::SphereMesh_set_height, &api::BoxMesh_set_size, &api::PlaneMesh_set_size,
    &api::BaseMaterial3D_set_albedo, &api::BaseMaterial3D_set_roughness,
    &api::Engine_is_editor_hint,
    &api::ArrayMesh_add_surface_from_arrays, &api::Skeleton3D_add_bone, &api::Skeleton3D_set_bone_parent,
    &api::Skeleton3D_set_bone_rest, &api::Skeleton3D_set_bone_pose, &api::Skin_add_bind, &api::MeshInstance3D_set_skin,
    &api::MeshInstance3D_set_skeleton_path, &api::BaseMaterial3D_set_flag,
    &api::FileAccess_file_exists, &api::FileAccess_get_file_as_bytes, &api::FileAccess_get_open_error,
};

GDExtensionMethodBindPtr g_binds[kBindCount] = {};
GDExtensionObjectPtr g_engine = nullptr;
GDExtensionPtrUtilityFunction g_print = nullptr;

void ptrcall(BindId p_id, GDExtensionObjectPtr p_object, std::initializer_list<const void*> p_args,
             void* r_ret = nullptr) {
  gi.object_method_bind_ptrcall(g_binds[p_id], p_object, p_args.begin(), r_ret);
}

}  // namespace

void report_error(const std::string& p_message, const char* p_function, const char* p_file, int p_line) {
  gi.print_error_with_message(p_message.c_str(), p_message.c_str(), p_function, p_file, p_line, 1);
}

void report_warning(const std::string& p_message, const char* p_function, const char* p_file, int p_line) {
  gi.print_warning_with_message(p_message.c_str(), p_message.c_str(), p_function, p_file, p_line, 1);
}

void print_line(const std::string& p_message) {
  if (!g_print) return;
  Variant arg(p_message);
  GDExtensionConstTypePtr args[1] = {arg.ptr()};
  Variant ret;
  g_print(ret.ptr(), args, 1);
}

bool init_engine(std::string* r_missing) {
  for (int i = 0; i < kBindCount; ++i) {
    StringName cls(kBindDescs[i]->class_name), method(kBindDescs[i]->method);
    g_binds[i] = gi.classdb_get_method_bind(cls.ptr(), method.ptr(), kBindDescs[i]->hash);
    if (!g_binds[i]) {
      if (r_missing) *r_missing = std::string(kBindDescs[i]->class_name) + "." + kBindDescs[i]->method;
      return false;
    }
  }
  StringName print_name("print");
  g_print = gi.variant_get_ptr_utility_function(print_name.ptr(), api::kUtilityHash_print);
  StringName engine("Engine");
  g_engine = gi.global_get_singleton(engine.ptr());
  if (!g_engine) {
    if (r_missing) *r_missing = "Engine singleton";
    return false;
  }
  return true;
}

GDExtensionObjectPtr construct_object(const char* p_class) {
  StringName name(p_class);
  return gi.classdb_construct_object2(name.ptr());
}

void object_notification(GDExtensionObjectPtr p_object, int64_t p_what) {
  uint8_t reversed = 0;
  ptrcall(kObjectNotification, p_object, {&p_what, &reversed});
}

void object_notify_property_list_changed(GDExtensionObjectPtr p_object) { ptrcall(kObjectNotifyPropertyListChanged, p_object, {}); }

void emit_signal(GDExtensionObjectPtr p_object, const StringName& p_signal, const Variant* p_args, int p_count) {
  constexpr int kMaxArgs = 8;
  if (p_count > kMaxArgs - 1) p_count = kMaxArgs - 1;
  Variant name(p_signal);
  GDExtensionConstVariantPtr args[kMaxArgs] = {name.ptr()};
  for (int i = 0; i < p_count; ++i) args[i + 1] = p_args[i].ptr();
  alignas(8) uint8_t ret[api::kSizeVariant];
  GDExtensionCallError error{};
  gi.object_method_bind_call(g_binds[kObjectEmitSignal], p_object, args, p_count + 1, ret, &error);
  gi.variant_destroy(ret);
  if (error.error != GDEXTENSION_CALL_OK) GDX_WARN_ONCE("emit_signal failed for " + p_signal.utf8());
}

void node_add_child(GDExtensionObjectPtr p_parent, GDExtensionObjectPtr p_child) {
  uint8_t readable = 0;
  int64_t internal = 0;
  ptrcall(kNodeAddChild, p_parent, {&p_child, &readable, &internal});
}

void node_set_name(GDExtensionObjectPtr p_node, const std::string& p_name) {
  StringName name(p_name);
  ptrcall(kNodeSetName, p_node, {name.ptr()});
}

void node_queue_free(GDExtensionObjectPtr p_node) { ptrcall(kNodeQueueFree, p_node, {}); }

int64_t node_get_child_count(GDExtensionObjectPtr p_node) {
  uint8_t internal = 0;
  int64_t n = 0;
  ptrcall(kNodeGetChildCount, p_node, {&internal}, &n);
  return n;
}

GDExtensionObjectPtr node_get_child(GDExtensionObjectPtr p_node, int64_t p_index) {
  uint8_t internal = 0;
  GDExtensionObjectPtr child = nullptr;
  ptrcall(kNodeGetChild, p_node, {&p_index, &internal}, &child);
  return child;
}

GDExtensionObjectPtr node_get_parent(GDExtensionObjectPtr p_node) {
  GDExtensionObjectPtr parent = nullptr;
  ptrcall(kNodeGetParent, p_node, {}, &parent);
  return parent;
}

void node_update_configuration_warnings(GDExtensionObjectPtr p_node) { ptrcall(kNodeUpdateConfigurationWarnings, p_node, {}); }

void node3d_set_transform(GDExtensionObjectPtr p_node, const Transform3D& p_transform) {
  ptrcall(kNode3DSetTransform, p_node, {&p_transform});
}

void node3d_set_visible(GDExtensionObjectPtr p_node, bool p_visible) {
  uint8_t v = p_visible ? 1 : 0;
  ptrcall(kNode3DSetVisible, p_node, {&v});
}

void mesh_instance_set_mesh(GDExtensionObjectPtr p_instance, GDExtensionObjectPtr p_mesh) {
  ptrcall(kMeshInstanceSetMesh, p_instance, {&p_mesh});
}

void geometry_set_material_override(GDExtensionObjectPtr p_instance, GDExtensionObjectPtr p_material) {
  ptrcall(kGeometrySetMaterialOverride, p_instance, {&p_material});
}

void capsule_mesh_set(GDExtensionObjectPtr p_mesh, double p_radius, double p_height) {
  ptrcall(kCapsuleSetRadius, p_mesh, {&p_radius});
  ptrcall(kCapsuleSetHeight, p_mesh, {&p_height});
}

void sphere_mesh_set(GDExtensionObjectPtr p_mesh, double p_radius, double p_height) {
  ptrcall(kSphereSetRadius, p_mesh, {&p_radius});
  ptrcall(kSphereSetHeight, p_mesh, {&p_height});
}

void box_mesh_set_size(GDExtensionObjectPtr p_mesh, const Vector3& p_size) { ptrcall(kBoxSetSize, p_mesh, {&p_size}); }

void plane_mesh_set_size(GDExtensionObjectPtr p_mesh, const Vector2& p_size) { ptrcall(kPlaneSetSize, p_mesh, {&p_size}); }

void material_set_albedo(GDExtensionObjectPtr p_material, const Color& p_color) {
  ptrcall(kMaterialSetAlbedo, p_material, {&p_color});
}

void material_set_roughness(GDExtensionObjectPtr p_material, double p_roughness) {
  ptrcall(kMaterialSetRoughness, p_material, {&p_roughness});
}

void array_mesh_add_triangles(GDExtensionObjectPtr p_mesh, const Array& p_arrays) {
  int64_t primitive = api::kEnumMesh_PRIMITIVE_TRIANGLES, flags = 0;
  Array blend_shapes;
  Dictionary lods;
  ptrcall(kArrayMeshAddSurface, p_mesh, {&primitive, p_arrays.ptr(), blend_shapes.ptr(), lods.ptr(), &flags});
}

int64_t skeleton_add_bone(GDExtensionObjectPtr p_skeleton, const std::string& p_name) {
  String name(p_name);
  int64_t index = -1;
  ptrcall(kSkeletonAddBone, p_skeleton, {name.ptr()}, &index);
  return index;
}

void skeleton_set_bone_parent(GDExtensionObjectPtr p_skeleton, int64_t p_bone, int64_t p_parent) {
  ptrcall(kSkeletonSetBoneParent, p_skeleton, {&p_bone, &p_parent});
}

void skeleton_set_bone_rest(GDExtensionObjectPtr p_skeleton, int64_t p_bone, const Transform3D& p_rest) {
  ptrcall(kSkeletonSetBoneRest, p_skeleton, {&p_bone, &p_rest});
}

void skeleton_set_bone_pose(GDExtensionObjectPtr p_skeleton, int64_t p_bone, const Transform3D& p_pose) {
  ptrcall(kSkeletonSetBonePose, p_skeleton, {&p_bone, &p_pose});
}

void skin_add_bind(GDExtensionObjectPtr p_skin, int64_t p_bone, const Transform3D& p_bind) {
  ptrcall(kSkinAddBind, p_skin, {&p_bone, &p_bind});
}

void mesh_instance_set_skin(GDExtensionObjectPtr p_instance, GDExtensionObjectPtr p_skin) {
  ptrcall(kMeshInstanceSetSkin, p_instance, {&p_skin});
}

void mesh_instance_set_skeleton_path(GDExtensionObjectPtr p_instance, const std::string& p_path) {
  NodePath path(p_path);
  ptrcall(kMeshInstanceSetSkeletonPath, p_instance, {path.ptr()});
}

void material_set_flag(GDExtensionObjectPtr p_material, int64_t p_flag, bool p_enable) {
  uint8_t enable = p_enable ? 1 : 0;
  ptrcall(kMaterialSetFlag, p_material, {&p_flag, &enable});
}

bool read_file(const std::string& p_path, std::string* r_bytes, std::string* r_error) {
  // FileAccess's static methods: no object. file_exists first, so that a missing file is told
  // apart from one that exists but cannot be read (get_open_error).
  String path(p_path);
  uint8_t exists = 0;
  ptrcall(kFileAccessFileExists, nullptr, {path.ptr()}, &exists);
  if (!exists) {
    if (r_error) *r_error = "file not found";
    return false;
  }
  PackedByteArray bytes;
  ptrcall(kFileAccessGetFileAsBytes, nullptr, {path.ptr()}, bytes.ptr());
  int64_t error = 0;  // Godot's Error enum, OK = 0
  ptrcall(kFileAccessGetOpenError, nullptr, {}, &error);
  if (error != 0) {
    if (r_error) *r_error = "cannot be read (Godot error " + std::to_string(error) + ")";
    return false;
  }
  *r_bytes = bytes.to_string();
  return true;
}

}  // namespace gdx

namespace gdx {

bool is_editor_hint() {
  uint8_t out = 0;
  ptrcall(kEngineIsEditorHint, g_engine, {}, &out);
  return out != 0;
}

}  // namespace gdx
