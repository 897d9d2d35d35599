// Godot builtin types as small RAII wrappers over opaque storage. Sizes and constructor indices
// come from the generated api header (extension_api.json of the engine we build against).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "godot_api.gen.h"
#include "interface.h"

namespace gdx {

// Looks up the constructors, destructors and builtin methods used below; call once after
// load_interface(). Returns false and names what is missing on failure.
bool init_types(std::string* r_missing);

// Plain value types laid out as Godot's single-precision build does.
struct Vector2 { float x = 0, y = 0; };
struct Vector3 { float x = 0, y = 0, z = 0; };
struct Color { float r = 0, g = 0, b = 0, a = 1; };
struct Basis { float rows[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}; };
struct Transform3D { Basis basis; Vector3 origin; };
static_assert(sizeof(Vector2) == api::kSizeVector2, "Vector2 size");
static_assert(sizeof(Vector3) == api::kSizeVector3, "Vector3 size");
static_assert(sizeof(Color) == api::kSizeColor, "Color size");
static_assert(sizeof(Basis) == api::kSizeBasis, "Basis size");
static_assert(sizeof(Transform3D) == api::kSizeTransform3D, "Transform3D size");

// Declares an opaque builtin with default, copy and move construction and destruction.
#define GDX_OPAQUE_BUILTIN(T, SIZE)                 \
 public:                                            \
  T();                                              \
  T(const T& p_other);                              \
  T(T&& p_other) noexcept;                          \
  T& operator=(const T& p_other);                   \
  T& operator=(T&& p_other) noexcept;               \
  ~T();                                             \
  void* ptr() { return opaque_; }                   \
  const void* ptr() const { return opaque_; }       \
                                                    \
 private:                                           \
  alignas(8) uint8_t opaque_[SIZE] = {};

class String {
  GDX_OPAQUE_BUILTIN(String, api::kSizeString)
 public:
  String(const char* p_utf8);
  String(const std::string& p_utf8);
  std::string utf8() const;
};

class StringName {
  GDX_OPAQUE_BUILTIN(StringName, api::kSizeStringName)
 public:
  StringName(const char* p_utf8);
  StringName(const std::string& p_utf8) : StringName(p_utf8.c_str()) {}
  std::string utf8() const;
};

class NodePath {
  GDX_OPAQUE_BUILTIN(NodePath, api::kSizeNodePath)
 public:
  explicit NodePath(const std::string& p_path);  // "..", "Arena/red_body"
};

class Variant;

class PackedFloat32Array {
  GDX_OPAQUE_BUILTIN(PackedFloat32Array, api::kSizePackedFloat32Array)
 public:
  explicit PackedFloat32Array(const std::vector<float>& p_values);
  int64_t size() const;
  void resize(int64_t p_size);
  float* data();  // null when empty
  std::vector<float> to_vector() const;
};

class PackedFloat64Array {
  GDX_OPAQUE_BUILTIN(PackedFloat64Array, api::kSizePackedFloat64Array)
 public:
  explicit PackedFloat64Array(const std::vector<double>& p_values);
  int64_t size() const;
  void resize(int64_t p_size);
  double* data();
  std::vector<double> to_vector() const;
};

// Packed arrays filled from C++ vectors (mesh data); data() is null when empty.
class PackedInt32Array {
  GDX_OPAQUE_BUILTIN(PackedInt32Array, api::kSizePackedInt32Array)
 public:
  explicit PackedInt32Array(const std::vector<int32_t>& p_values);
  int64_t size() const;
  void resize(int64_t p_size);
  int32_t* data();
};

class PackedVector3Array {
  GDX_OPAQUE_BUILTIN(PackedVector3Array, api::kSizePackedVector3Array)
 public:
  explicit PackedVector3Array(const std::vector<Vector3>& p_values);
  int64_t size() const;
  void resize(int64_t p_size);
  Vector3* data();
};

class PackedColorArray {
  GDX_OPAQUE_BUILTIN(PackedColorArray, api::kSizePackedColorArray)
 public:
  explicit PackedColorArray(const std::vector<Color>& p_values);
  int64_t size() const;
  void resize(int64_t p_size);
  Color* data();
};

// File contents as Godot hands them over (FileAccess.get_file_as_bytes); read-only here.
class PackedByteArray {
  GDX_OPAQUE_BUILTIN(PackedByteArray, api::kSizePackedByteArray)
 public:
  int64_t size() const;
  std::string to_string() const;  // the bytes as they are (no text decoding)
};

class PackedStringArray {
  GDX_OPAQUE_BUILTIN(PackedStringArray, api::kSizePackedStringArray)
 public:
  explicit PackedStringArray(const std::vector<std::string>& p_values);
  int64_t size() const;
  void push_back(const std::string& p_value);
};

class Array {
  GDX_OPAQUE_BUILTIN(Array, api::kSizeArray)
 public:
  int64_t size() const;
  void push_back(const Variant& p_value);
  Variant get(int64_t p_index) const;
};

class Dictionary {
  GDX_OPAQUE_BUILTIN(Dictionary, api::kSizeDictionary)
 public:
  int64_t size() const;
  bool has(const Variant& p_key) const;
  void set(const Variant& p_key, const Variant& p_value);
  Variant get(const Variant& p_key) const;  // nil when absent
  Array keys() const;
};

#undef GDX_OPAQUE_BUILTIN

class Variant {
 public:
  Variant();  // nil
  Variant(const Variant& p_other);
  Variant(Variant&& p_other) noexcept;
  Variant& operator=(const Variant& p_other);
  Variant& operator=(Variant&& p_other) noexcept;
  ~Variant();

  Variant(bool p_value);
  Variant(int64_t p_value);
  Variant(int p_value) : Variant(int64_t(p_value)) {}
  Variant(double p_value);
  Variant(const char* p_value);
  Variant(const std::string& p_value);
  Variant(const String& p_value);
  Variant(const StringName& p_value);
  Variant(const Vector3& p_value);
  Variant(const Transform3D& p_value);
  Variant(const Color& p_value);
  Variant(const PackedFloat32Array& p_value);
  Variant(const PackedFloat64Array& p_value);
  Variant(const PackedStringArray& p_value);
  Variant(const PackedInt32Array& p_value);
  Variant(const PackedVector3Array& p_value);
  Variant(const PackedColorArray& p_value);
  Variant(const Array& p_value);
  Variant(const Dictionary& p_value);
  static Variant from_object(GDExtensionObjectPtr p_object);
  // Copies a Variant the engine owns.
  static Variant copy_of(GDExtensionConstVariantPtr p_raw);

  GDExtensionVariantType type() const;
  bool is_nil() const { return type() == GDEXTENSION_VARIANT_TYPE_NIL; }
  // Conversions: each returns false when the Variant holds another type (int and float convert
  // into each other, String and StringName too).
  bool get(bool* r_out) const;
  bool get(int64_t* r_out) const;
  bool get(double* r_out) const;
  bool get(std::string* r_out) const;
  bool get(Vector3* r_out) const;
  bool get(Transform3D* r_out) const;
  bool get(Color* r_out) const;
  bool get(PackedFloat32Array* r_out) const;
  bool get(PackedFloat64Array* r_out) const;
  bool get(PackedStringArray* r_out) const;
  bool get(Array* r_out) const;
  bool get(Dictionary* r_out) const;
  bool get(GDExtensionObjectPtr* r_out) const;
  std::string stringify() const;  // what str() gives in GDScript, for messages

  void* ptr() { return opaque_; }
  const void* ptr() const { return opaque_; }
  // Writes a copy into engine-provided uninitialised storage.
  void copy_into_uninitialized(GDExtensionUninitializedVariantPtr r_dest) const;

 private:
  alignas(8) uint8_t opaque_[api::kSizeVariant] = {};
};

const char* variant_type_name(GDExtensionVariantType p_type);

}  // namespace gdx
