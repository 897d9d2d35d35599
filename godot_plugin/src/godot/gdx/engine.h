// Errors reported through Godot, and the engine methods the glue calls (through method binds
// looked up once by name and hash and checked at start-up).
#pragma once

#include <string>

#include "types.h"

namespace gdx {

// Errors and warnings go to Godot's output (and the editor's debugger) with file and line.
void report_error(const std::string& p_message, const char* p_function, const char* p_file, int p_line);
void report_warning(const std::string& p_message, const char* p_function, const char* p_file, int p_line);
// Plain message line on Godot's output (stdout), for progress and diagnostics.
void print_line(const std::string& p_message);

#define GDX_ERROR(msg) ::gdx::report_error((msg), __func__, __FILE__, __LINE__)
#define GDX_WARNING(msg) ::gdx::report_warning((msg), __func__, __FILE__, __LINE__)
// Per-frame problems warn once per call site.
#define GDX_WARN_ONCE(msg)          \
  do {                              \
    static bool gdx_warned_ = false; \
    if (!gdx_warned_) {             \
      gdx_warned_ = true;           \
      GDX_WARNING(msg);             \
    }                               \
  } while (0)

// Looks up every method bind below; false (and the first missing "Class.method") on failure.
bool init_engine(std::string* r_missing);

// Object construction and lifetime.
GDExtensionObjectPtr construct_object(const char* p_class);
void object_notification(GDExtensionObjectPtr p_object, int64_t p_what);
// Tells the inspector that the object's properties (or their hints) changed.
void object_notify_property_list_changed(GDExtensionObjectPtr p_object);
// Emits a signal with up to a few Variant arguments.
void emit_signal(GDExtensionObjectPtr p_object, const StringName& p_signal, const Variant* p_args, int p_count);

// Node / Node3D.
void node_add_child(GDExtensionObjectPtr p_parent, GDExtensionObjectPtr p_child);
void node_set_name(GDExtensionObjectPtr p_node, const std::string& p_name);
void node_queue_free(GDExtensionObjectPtr p_node);
int64_t node_get_child_count(GDExtensionObjectPtr p_node);
GDExtensionObjectPtr node_get_child(GDExtensionObjectPtr p_node, int64_t p_index);
GDExtensionObjectPtr node_get_parent(GDExtensionObjectPtr p_node);
// Asks the editor to query the node's _get_configuration_warnings again.
void node_update_configuration_warnings(GDExtensionObjectPtr p_node);
void node3d_set_transform(GDExtensionObjectPtr p_node, const Transform3D& p_transform);
void node3d_set_visible(GDExtensionObjectPtr p_node, bool p_visible);

// Meshes and materials (resources are handed to their owner, which keeps the reference).
void mesh_instance_set_mesh(GDExtensionObjectPtr p_instance, GDExtensionObjectPtr p_mesh);
void geometry_set_material_override(GDExtensionObjectPtr p_instance, GDExtensionObjectPtr p_material);
void capsule_mesh_set(GDExtensionObjectPtr p_mesh, double p_radius, double p_height);
void sphere_mesh_set(GDExtensionObjectPtr p_mesh, double p_radius, double p_height);
void box_mesh_set_size(GDExtensionObjectPtr p_mesh, const Vector3& p_size);
void plane_mesh_set_size(GDExtensionObjectPtr p_mesh, const Vector2& p_size);
void material_set_albedo(GDExtensionObjectPtr p_material, const Color& p_color);
void material_set_roughness(GDExtensionObjectPtr p_material, double p_roughness);

// Skinned meshes: an ArrayMesh surface of triangles from arrays indexed by Mesh.ArrayType (nil
// where unused), a Skeleton3D's bones and their poses (in the parent bone's frame), Skin binds.
void array_mesh_add_triangles(GDExtensionObjectPtr p_mesh, const Array& p_arrays);
int64_t skeleton_add_bone(GDExtensionObjectPtr p_skeleton, const std::string& p_name);
void skeleton_set_bone_parent(GDExtensionObjectPtr p_skeleton, int64_t p_bone, int64_t p_parent);
void skeleton_set_bone_rest(GDExtensionObjectPtr p_skeleton, int64_t p_bone, const Transform3D& p_rest);
void skeleton_set_bone_pose(GDExtensionObjectPtr p_skeleton, int64_t p_bone, const Transform3D& p_pose);
void skin_add_bind(GDExtensionObjectPtr p_skin, int64_t p_bone, const Transform3D& p_bind);
void mesh_instance_set_skin(GDExtensionObjectPtr p_instance, GDExtensionObjectPtr p_skin);
// Which Skeleton3D deforms the instance, relative to it (Godot's default is none).
void mesh_instance_set_skeleton_path(GDExtensionObjectPtr p_instance, const std::string& p_path);
void material_set_flag(GDExtensionObjectPtr p_material, int64_t p_flag, bool p_enable);

// A whole file read through Godot's FileAccess, so that res:// works from the editor, a project
// folder and an exported .pck, and user:// and absolute paths too. False with r_error ("file not
// found", "cannot be read (Godot error N)") otherwise.
bool read_file(const std::string& p_path, std::string* r_bytes, std::string* r_error);
// Engine.is_editor_hint: true when running inside the editor (not the game).
bool is_editor_hint();

}  // namespace gdx
