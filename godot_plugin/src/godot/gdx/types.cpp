#include "types.h"

#include <cstring>

namespace gdx {

namespace {

constexpr int kTypeCount = GDEXTENSION_VARIANT_TYPE_VARIANT_MAX;

struct TypeFns {
  GDExtensionPtrConstructor ctor_default = nullptr;
  GDExtensionPtrConstructor ctor_copy = nullptr;
  GDExtensionPtrDestructor dtor = nullptr;
  GDExtensionVariantFromTypeConstructorFunc to_variant = nullptr;
  GDExtensionTypeFromVariantConstructorFunc from_variant = nullptr;
};

TypeFns g_types[kTypeCount];
GDExtensionPtrConstructor g_string_from_string_name = nullptr;
GDExtensionPtrConstructor g_node_path_from_string = nullptr;

struct BuiltinMethods {
  GDExtensionPtrBuiltInMethod pf32_size, pf32_resize, pf64_size, pf64_resize;
  GDExtensionPtrBuiltInMethod psa_size, psa_push_back;
  GDExtensionPtrBuiltInMethod pi32_size, pi32_resize, pv3_size, pv3_resize, pcol_size, pcol_resize, pba_size;
  GDExtensionPtrBuiltInMethod array_size, array_push_back;
  GDExtensionPtrBuiltInMethod dict_size, dict_keys, dict_has;
} g_methods;

const TypeFns& fns(GDExtensionVariantType p_type) { return g_types[p_type]; }

GDExtensionPtrBuiltInMethod lookup(const api::BuiltinMethod& p_method, std::string* r_missing) {
  StringName name(p_method.method);
  auto fn = gi.variant_get_ptr_builtin_method(GDExtensionVariantType(p_method.variant_type), name.ptr(), p_method.hash);
  if (!fn && r_missing && r_missing->empty())
    *r_missing = std::string(variant_type_name(GDExtensionVariantType(p_method.variant_type))) + "." + p_method.method;
  return fn;
}

}  // namespace

bool init_types(std::string* r_missing) {
  // Conversions to and from Variant for every type we pass around.
  const GDExtensionVariantType convertible[] = {
      GDEXTENSION_VARIANT_TYPE_BOOL,        GDEXTENSION_VARIANT_TYPE_INT,
      GDEXTENSION_VARIANT_TYPE_FLOAT,       GDEXTENSION_VARIANT_TYPE_STRING,
      GDEXTENSION_VARIANT_TYPE_VECTOR3,     GDEXTENSION_VARIANT_TYPE_TRANSFORM3D,
      GDEXTENSION_VARIANT_TYPE_COLOR,       GDEXTENSION_VARIANT_TYPE_STRING_NAME,
      GDEXTENSION_VARIANT_TYPE_OBJECT,      GDEXTENSION_VARIANT_TYPE_DICTIONARY,
      GDEXTENSION_VARIANT_TYPE_ARRAY,       GDEXTENSION_VARIANT_TYPE_PACKED_FLOAT32_ARRAY,
      GDEXTENSION_VARIANT_TYPE_PACKED_FLOAT64_ARRAY, GDEXTENSION_VARIANT_TYPE_PACKED_STRING_ARRAY,
      GDEXTENSION_VARIANT_TYPE_PACKED_INT32_ARRAY, GDEXTENSION_VARIANT_TYPE_PACKED_VECTOR3_ARRAY,
      GDEXTENSION_VARIANT_TYPE_PACKED_COLOR_ARRAY};
  for (GDExtensionVariantType t : convertible) {
    g_types[t].to_variant = gi.get_variant_from_type_constructor(t);
    g_types[t].from_variant = gi.get_variant_to_type_constructor(t);
  }
  // Construction and destruction of the opaque builtins.
  struct Opaque { GDExtensionVariantType type; int copy_index; };
  const Opaque opaque[] = {
      {GDEXTENSION_VARIANT_TYPE_STRING, api::kCtorStringFromString},
      {GDEXTENSION_VARIANT_TYPE_STRING_NAME, api::kCtorStringNameFromStringName},
      {GDEXTENSION_VARIANT_TYPE_PACKED_FLOAT32_ARRAY, api::kCtorPackedFloat32ArrayFromPackedFloat32Array},
      {GDEXTENSION_VARIANT_TYPE_PACKED_FLOAT64_ARRAY, api::kCtorPackedFloat64ArrayFromPackedFloat64Array},
      {GDEXTENSION_VARIANT_TYPE_PACKED_STRING_ARRAY, api::kCtorPackedStringArrayFromPackedStringArray},
      {GDEXTENSION_VARIANT_TYPE_PACKED_INT32_ARRAY, api::kCtorPackedInt32ArrayFromPackedInt32Array},
      {GDEXTENSION_VARIANT_TYPE_PACKED_VECTOR3_ARRAY, api::kCtorPackedVector3ArrayFromPackedVector3Array},
      {GDEXTENSION_VARIANT_TYPE_PACKED_COLOR_ARRAY, api::kCtorPackedColorArrayFromPackedColorArray},
      {GDEXTENSION_VARIANT_TYPE_PACKED_BYTE_ARRAY, api::kCtorPackedByteArrayFromPackedByteArray},
      {GDEXTENSION_VARIANT_TYPE_NODE_PATH, api::kCtorNodePathFromNodePath},
      {GDEXTENSION_VARIANT_TYPE_ARRAY, api::kCtorArrayFromArray},
      {GDEXTENSION_VARIANT_TYPE_DICTIONARY, api::kCtorDictionaryFromDictionary},
  };
  for (const Opaque& o : opaque) {
    g_types[o.type].ctor_default = gi.variant_get_ptr_constructor(o.type, 0);
    g_types[o.type].ctor_copy = gi.variant_get_ptr_constructor(o.type, o.copy_index);
    g_types[o.type].dtor = gi.variant_get_ptr_destructor(o.type);
    if (!g_types[o.type].ctor_default || !g_types[o.type].ctor_copy || !g_types[o.type].dtor) {
      if (r_missing) *r_missing = std::string("constructors of ") + variant_type_name(o.type);
      return false;
    }
  }
  g_string_from_string_name = gi.variant_get_ptr_constructor(GDEXTENSION_VARIANT_TYPE_STRING, api::kCtorStringFromStringName);
  g_node_path_from_string = gi.variant_get_ptr_constructor(GDEXTENSION_VARIANT_TYPE_NODE_PATH, api::kCtorNodePathFromString);

  std::string missing;
  g_methods.pf32_size = lookup(api::PackedFloat32Array_size, &missing);
  g_methods.pf32_resize = lookup(api::PackedFloat32Array_resize, &missing);
  g_methods.pf64_size = lookup(api::PackedFloat64Array_size, &missing);
  g_methods.pf64_resize = lookup(api::PackedFloat64Array_resize, &missing);
  g_methods.psa_size = lookup(api::PackedStringArray_size, &missing);
  g_methods.psa_push_back = lookup(api::PackedStringArray_push_back, &missing);
  g_methods.pi32_size = lookup(api::PackedInt32Array_size, &missing);
  g_methods.pi32_resize = lookup(api::PackedInt32Array_resize, &missing);
  g_methods.pv3_size = lookup(api::PackedVector3Array_size, &missing);
  g_methods.pv3_resize = lookup(api::PackedVector3Array_resize, &missing);
  g_methods.pcol_size = lookup(api::PackedColorArray_size, &missing);
  g_methods.pcol_resize = lookup(api::PackedColorArray_resize, &missing);
  g_methods.pba_size = lookup(api::PackedByteArray_size, &missing);
  g_methods.array_size = lookup(api::Array_size, &missing);
  g_methods.array_push_back = lookup(api::Array_push_back, &missing);
  g_methods.dict_size = lookup(api::Dictionary_size, &missing);
  g_methods.dict_keys = lookup(api::Dictionary_keys, &missing);
  g_methods.dict_has = lookup(api::Dictionary_has, &missing);
  for (int t = 0; t < kTypeCount && missing.empty(); ++t)
    if ((g_types[t].to_variant == nullptr) != (g_types[t].from_variant == nullptr)) missing = "variant conversions";
  if (!g_string_from_string_name && missing.empty()) missing = "String(StringName)";
  if (!g_node_path_from_string && missing.empty()) missing = "NodePath(String)";
  if (!missing.empty()) {
    if (r_missing) *r_missing = missing;
    return false;
  }
  return true;
}

// --- opaque builtins ----------------------------------------------------------------------

#define GDX_OPAQUE_IMPL(T, VTYPE)                                                              \
  T::T() { fns(VTYPE).ctor_default(opaque_, nullptr); }                                        \
  T::T(const T& p_other) {                                                                     \
    GDExtensionConstTypePtr args[1] = {p_other.opaque_};                                       \
    fns(VTYPE).ctor_copy(opaque_, args);                                                       \
  }                                                                                            \
  T::T(T&& p_other) noexcept {                                                                 \
    std::memcpy(opaque_, p_other.opaque_, sizeof(opaque_));                                    \
    fns(VTYPE).ctor_default(p_other.opaque_, nullptr);                                         \
  }                                                                                            \
  T& T::operator=(const T& p_other) {                                                          \
    if (this != &p_other) {                                                                    \
      fns(VTYPE).dtor(opaque_);                                                                \
      GDExtensionConstTypePtr args[1] = {p_other.opaque_};                                     \
      fns(VTYPE).ctor_copy(opaque_, args);                                                     \
    }                                                                                          \
    return *this;                                                                              \
  }                                                                                            \
  T& T::operator=(T&& p_other) noexcept {                                                      \
    if (this != &p_other) {                                                                    \
      fns(VTYPE).dtor(opaque_);                                                                \
      std::memcpy(opaque_, p_other.opaque_, sizeof(opaque_));                                  \
      fns(VTYPE).ctor_default(p_other.opaque_, nullptr);                                       \
    }                                                                                          \
    return *this;                                                                              \
  }                                                                                            \
  T::~T() { fns(VTYPE).dtor(opaque_); }

GDX_OPAQUE_IMPL(String, GDEXTENSION_VARIANT_TYPE_STRING)
GDX_OPAQUE_IMPL(StringName, GDEXTENSION_VARIANT_TYPE_STRING_NAME)
GDX_OPAQUE_IMPL(PackedFloat32Array, GDEXTENSION_VARIANT_TYPE_PACKED_FLOAT32_ARRAY)
GDX_OPAQUE_IMPL(PackedFloat64Array, GDEXTENSION_VARIANT_TYPE_PACKED_FLOAT64_ARRAY)
GDX_OPAQUE_IMPL(PackedStringArray, GDEXTENSION_VARIANT_TYPE_PACKED_STRING_ARRAY)
GDX_OPAQUE_IMPL(PackedInt32Array, GDEXTENSION_VARIANT_TYPE_PACKED_INT32_ARRAY)
GDX_OPAQUE_IMPL(PackedVector3Array, GDEXTENSION_VARIANT_TYPE_PACKED_VECTOR3_ARRAY)
GDX_OPAQUE_IMPL(PackedColorArray, GDEXTENSION_VARIANT_TYPE_PACKED_COLOR_ARRAY)
GDX_OPAQUE_IMPL(PackedByteArray, GDEXTENSION_VARIANT_TYPE_PACKED_BYTE_ARRAY)
GDX_OPAQUE_IMPL(NodePath, GDEXTENSION_VARIANT_TYPE_NODE_PATH)
GDX_OPAQUE_IMPL(Array, GDEXTENSION_VARIANT_TYPE_ARRAY)
GDX_OPAQUE_IMPL(Dictionary, GDEXTENSION_VARIANT_TYPE_DICTIONARY)
#undef GDX_OPAQUE_IMPL

String::String(const char* p_utf8) { gi.string_new_with_utf8_chars_and_len2(opaque_, p_utf8, GDExtensionInt(std::strlen(p_utf8))); }

String::String(const std::string& p_utf8) {
  gi.string_new_with_utf8_chars_and_len2(opaque_, p_utf8.data(), GDExtensionInt(p_utf8.size()));
}

std::string String::utf8() const {
  GDExtensionInt n = gi.string_to_utf8_chars(opaque_, nullptr, 0);
  std::string out(size_t(n), '\0');
  if (n > 0) gi.string_to_utf8_chars(opaque_, out.data(), n);
  return out;
}

NodePath::NodePath(const std::string& p_path) {
  String path(p_path);
  GDExtensionConstTypePtr args[1] = {path.ptr()};
  g_node_path_from_string(opaque_, args);
}

StringName::StringName(const char* p_utf8) {
  gi.string_name_new_with_utf8_chars_and_len(opaque_, p_utf8, GDExtensionInt(std::strlen(p_utf8)));
}

std::string StringName::utf8() const {
  String s;
  fns(GDEXTENSION_VARIANT_TYPE_STRING).dtor(s.ptr());
  GDExtensionConstTypePtr args[1] = {opaque_};
  g_string_from_string_name(s.ptr(), args);
  return s.utf8();
}

static int64_t call_size(GDExtensionPtrBuiltInMethod p_fn, const void* p_self) {
  int64_t n = 0;
  p_fn(const_cast<void*>(p_self), nullptr, &n, 0);
  return n;
}

PackedFloat32Array::PackedFloat32Array(const std::vector<float>& p_values) : PackedFloat32Array() {
  resize(int64_t(p_values.size()));
  if (!p_values.empty()) std::memcpy(data(), p_values.data(), p_values.size() * sizeof(float));
}
int64_t PackedFloat32Array::size() const { return call_size(g_methods.pf32_size, opaque_); }
void PackedFloat32Array::resize(int64_t p_size) {
  int64_t err = 0;
  GDExtensionConstTypePtr args[1] = {&p_size};
  g_methods.pf32_resize(opaque_, args, &err, 1);
}
float* PackedFloat32Array::data() { return size() ? gi.packed_float32_array_operator_index(opaque_, 0) : nullptr; }
std::vector<float> PackedFloat32Array::to_vector() const {
  std::vector<float> out(static_cast<size_t>(size()));
  if (!out.empty()) std::memcpy(out.data(), gi.packed_float32_array_operator_index(const_cast<uint8_t*>(opaque_), 0), out.size() * sizeof(float));
  return out;
}

// The mesh arrays: filled once from a vector, element storage through the interface's index.
#define GDX_PACKED_IMPL(T, E, SIZE_FN, RESIZE_FN, INDEX_FN)                                      \
  T::T(const std::vector<E>& p_values) : T() {                                                  \
    resize(int64_t(p_values.size()));                                                           \
    if (!p_values.empty()) std::memcpy(data(), p_values.data(), p_values.size() * sizeof(E));   \
  }                                                                                             \
  int64_t T::size() const { return call_size(g_methods.SIZE_FN, opaque_); }                     \
  void T::resize(int64_t p_size) {                                                              \
    int64_t err = 0;                                                                            \
    GDExtensionConstTypePtr args[1] = {&p_size};                                                \
    g_methods.RESIZE_FN(opaque_, args, &err, 1);                                                \
  }                                                                                             \
  E* T::data() { return size() ? reinterpret_cast<E*>(gi.INDEX_FN(opaque_, 0)) : nullptr; }
GDX_PACKED_IMPL(PackedInt32Array, int32_t, pi32_size, pi32_resize, packed_int32_array_operator_index)
GDX_PACKED_IMPL(PackedVector3Array, Vector3, pv3_size, pv3_resize, packed_vector3_array_operator_index)
GDX_PACKED_IMPL(PackedColorArray, Color, pcol_size, pcol_resize, packed_color_array_operator_index)
#undef GDX_PACKED_IMPL

int64_t PackedByteArray::size() const { return call_size(g_methods.pba_size, opaque_); }
std::string PackedByteArray::to_string() const {
  const int64_t n = size();
  if (n == 0) return std::string();
  return std::string(reinterpret_cast<const char*>(gi.packed_byte_array_operator_index_const(opaque_, 0)), size_t(n));
}

PackedFloat64Array::PackedFloat64Array(const std::vector<double>& p_values) : PackedFloat64Array() {
  resize(int64_t(p_values.size()));
  if (!p_values.empty()) std::memcpy(data(), p_values.data(), p_values.size() * sizeof(double));
}
int64_t PackedFloat64Array::size() const { return call_size(g_methods.pf64_size, opaque_); }
void PackedFloat64Array::resize(int64_t p_size) {
  int64_t err = 0;
  GDExtensionConstTypePtr args[1] = {&p_size};
  g_methods.pf64_resize(opaque_, args, &err, 1);
}
double* PackedFloat64Array::data() { return size() ? gi.packed_float64_array_operator_index(opaque_, 0) : nullptr; }
std::vector<double> PackedFloat64Array::to_vector() const {
  std::vector<double> out(static_cast<size_t>(size()));
  if (!out.empty()) std::memcpy(out.data(), gi.packed_float64_array_operator_index(const_cast<uint8_t*>(opaque_), 0), out.size() * sizeof(double));
  return out;
}

PackedStringArray::PackedStringArray(const std::vector<std::string>& p_values) : PackedStringArray() {
  for (const std::string& v : p_values) push_back(v);
}
int64_t PackedStringArray::size() const { return call_size(g_methods.psa_size, opaque_); }
void PackedStringArray::push_back(const std::string& p_value) {
  String value(p_value);
  uint8_t ok = 0;
  GDExtensionConstTypePtr args[1] = {value.ptr()};
  g_methods.psa_push_back(opaque_, args, &ok, 1);
}

int64_t Array::size() const { return call_size(g_methods.array_size, opaque_); }
void Array::push_back(const Variant& p_value) {
  GDExtensionConstTypePtr args[1] = {p_value.ptr()};
  g_methods.array_push_back(opaque_, args, nullptr, 1);
}
Variant Array::get(int64_t p_index) const {
  if (p_index < 0 || p_index >= size()) return Variant();
  return Variant::copy_of(gi.array_operator_index(const_cast<uint8_t*>(opaque_), p_index));
}

int64_t Dictionary::size() const { return call_size(g_methods.dict_size, opaque_); }
bool Dictionary::has(const Variant& p_key) const {
  uint8_t out = 0;
  GDExtensionConstTypePtr args[1] = {p_key.ptr()};
  g_methods.dict_has(const_cast<uint8_t*>(opaque_), args, &out, 1);
  return out != 0;
}
void Dictionary::set(const Variant& p_key, const Variant& p_value) {
  GDExtensionVariantPtr slot = gi.dictionary_operator_index(opaque_, p_key.ptr());
  gi.variant_destroy(slot);
  gi.variant_new_copy(slot, p_value.ptr());
}
Variant Dictionary::get(const Variant& p_key) const {
  if (!has(p_key)) return Variant();
  return Variant::copy_of(gi.dictionary_operator_index(const_cast<uint8_t*>(opaque_), p_key.ptr()));
}
Array Dictionary::keys() const {
  Array out;
  g_methods.dict_keys(const_cast<uint8_t*>(opaque_), nullptr, out.ptr(), 0);
  return out;
}

// --- Variant ------------------------------------------------------------------------------

Variant::Variant() { gi.variant_new_nil(opaque_); }
Variant::Variant(const Variant& p_other) { gi.variant_new_copy(opaque_, p_other.opaque_); }
Variant::Variant(Variant&& p_other) noexcept {
  std::memcpy(opaque_, p_other.opaque_, sizeof(opaque_));
  gi.variant_new_nil(p_other.opaque_);
}
Variant& Variant::operator=(const Variant& p_other) {
  if (this != &p_other) {
    gi.variant_destroy(opaque_);
    gi.variant_new_copy(opaque_, p_other.opaque_);
  }
  return *this;
}
Variant& Variant::operator=(Variant&& p_other) noexcept {
  if (this != &p_other) {
    gi.variant_destroy(opaque_);
    std::memcpy(opaque_, p_other.opaque_, sizeof(opaque_));
    gi.variant_new_nil(p_other.opaque_);
  }
  return *this;
}
Variant::~Variant() { gi.variant_destroy(opaque_); }

#define GDX_VARIANT_FROM(CPP, VTYPE, EXPR)                          \
  Variant::Variant(CPP p_value) {                                   \
    auto tmp = EXPR;                                                \
    fns(VTYPE).to_variant(opaque_, const_cast<void*>(static_cast<const void*>(&tmp))); \
  }
GDX_VARIANT_FROM(bool, GDEXTENSION_VARIANT_TYPE_BOOL, uint8_t(p_value ? 1 : 0))
GDX_VARIANT_FROM(int64_t, GDEXTENSION_VARIANT_TYPE_INT, p_value)
GDX_VARIANT_FROM(double, GDEXTENSION_VARIANT_TYPE_FLOAT, p_value)
GDX_VARIANT_FROM(const Vector3&, GDEXTENSION_VARIANT_TYPE_VECTOR3, p_value)
GDX_VARIANT_FROM(const Transform3D&, GDEXTENSION_VARIANT_TYPE_TRANSFORM3D, p_value)
GDX_VARIANT_FROM(const Color&, GDEXTENSION_VARIANT_TYPE_COLOR, p_value)
#undef GDX_VARIANT_FROM

Variant::Variant(const String& p_value) { fns(GDEXTENSION_VARIANT_TYPE_STRING).to_variant(opaque_, const_cast<void*>(p_value.ptr())); }
Variant::Variant(const char* p_value) : Variant(String(p_value)) {}
Variant::Variant(const std::string& p_value) : Variant(String(p_value)) {}
Variant::Variant(const StringName& p_value) { fns(GDEXTENSION_VARIANT_TYPE_STRING_NAME).to_variant(opaque_, const_cast<void*>(p_value.ptr())); }
Variant::Variant(const PackedFloat32Array& p_value) { fns(GDEXTENSION_VARIANT_TYPE_PACKED_FLOAT32_ARRAY).to_variant(opaque_, const_cast<void*>(p_value.ptr())); }
Variant::Variant(const PackedFloat64Array& p_value) { fns(GDEXTENSION_VARIANT_TYPE_PACKED_FLOAT64_ARRAY).to_variant(opaque_, const_cast<void*>(p_value.ptr())); }
Variant::Variant(const PackedStringArray& p_value) { fns(GDEXTENSION_VARIANT_TYPE_PACKED_STRING_ARRAY).to_variant(opaque_, const_cast<void*>(p_value.ptr())); }
Variant::Variant(const PackedInt32Array& p_value) { fns(GDEXTENSION_VARIANT_TYPE_PACKED_INT32_ARRAY).to_variant(opaque_, const_cast<void*>(p_value.ptr())); }
Variant::Variant(const PackedVector3Array& p_value) { fns(GDEXTENSION_VARIANT_TYPE_PACKED_VECTOR3_ARRAY).to_variant(opaque_, const_cast<void*>(p_value.ptr())); }
Variant::Variant(const PackedColorArray& p_value) { fns(GDEXTENSION_VARIANT_TYPE_PACKED_COLOR_ARRAY).to_variant(opaque_, const_cast<void*>(p_value.ptr())); }
Variant::Variant(const Array& p_value) { fns(GDEXTENSION_VARIANT_TYPE_ARRAY).to_variant(opaque_, const_cast<void*>(p_value.ptr())); }
Variant::Variant(const Dictionary& p_value) { fns(GDEXTENSION_VARIANT_TYPE_DICTIONARY).to_variant(opaque_, const_cast<void*>(p_value.ptr())); }

Variant Variant::from_object(GDExtensionObjectPtr p_object) {
  Variant v;
  gi.variant_destroy(v.opaque_);
  fns(GDEXTENSION_VARIANT_TYPE_OBJECT).to_variant(v.opaque_, &p_object);
  return v;
}

Variant Variant::copy_of(GDExtensionConstVariantPtr p_raw) {
  Variant v;
  gi.variant_destroy(v.opaque_);
  gi.variant_new_copy(v.opaque_, p_raw);
  return v;
}

void Variant::copy_into_uninitialized(GDExtensionUninitializedVariantPtr r_dest) const { gi.variant_new_copy(r_dest, opaque_); }

GDExtensionVariantType Variant::type() const { return gi.variant_get_type(opaque_); }

template <typename T>
static void extract(const Variant& p_v, GDExtensionVariantType p_type, T* r_out) {
  fns(p_type).from_variant(r_out, const_cast<void*>(p_v.ptr()));
}

bool Variant::get(bool* r_out) const {
  if (type() != GDEXTENSION_VARIANT_TYPE_BOOL) return false;
  uint8_t b = 0;
  extract(*this, GDEXTENSION_VARIANT_TYPE_BOOL, &b);
  *r_out = b != 0;
  return true;
}
bool Variant::get(int64_t* r_out) const {
  if (type() == GDEXTENSION_VARIANT_TYPE_INT) return extract(*this, GDEXTENSION_VARIANT_TYPE_INT, r_out), true;
  if (type() == GDEXTENSION_VARIANT_TYPE_FLOAT) {
    double d = 0;
    extract(*this, GDEXTENSION_VARIANT_TYPE_FLOAT, &d);
    *r_out = int64_t(d);
    return true;
  }
  return false;
}
bool Variant::get(double* r_out) const {
  if (type() == GDEXTENSION_VARIANT_TYPE_FLOAT) return extract(*this, GDEXTENSION_VARIANT_TYPE_FLOAT, r_out), true;
  if (type() == GDEXTENSION_VARIANT_TYPE_INT) {
    int64_t i = 0;
    extract(*this, GDEXTENSION_VARIANT_TYPE_INT, &i);
    *r_out = double(i);
    return true;
  }
  return false;
}
bool Variant::get(std::string* r_out) const {
  if (type() == GDEXTENSION_VARIANT_TYPE_STRING) {
    String s;
    fns(GDEXTENSION_VARIANT_TYPE_STRING).dtor(s.ptr());
    extract(*this, GDEXTENSION_VARIANT_TYPE_STRING, static_cast<uint8_t*>(s.ptr()));
    *r_out = s.utf8();
    return true;
  }
  if (type() == GDEXTENSION_VARIANT_TYPE_STRING_NAME) {
    StringName s;
    fns(GDEXTENSION_VARIANT_TYPE_STRING_NAME).dtor(s.ptr());
    extract(*this, GDEXTENSION_VARIANT_TYPE_STRING_NAME, static_cast<uint8_t*>(s.ptr()));
    *r_out = s.utf8();
    return true;
  }
  return false;
}

#define GDX_VARIANT_GET_POD(T, VTYPE)                                  \
  bool Variant::get(T* r_out) const {                                  \
    if (type() != VTYPE) return false;                                 \
    extract(*this, VTYPE, r_out);                                      \
    return true;                                                       \
  }
GDX_VARIANT_GET_POD(Vector3, GDEXTENSION_VARIANT_TYPE_VECTOR3)
GDX_VARIANT_GET_POD(Transform3D, GDEXTENSION_VARIANT_TYPE_TRANSFORM3D)
GDX_VARIANT_GET_POD(Color, GDEXTENSION_VARIANT_TYPE_COLOR)
#undef GDX_VARIANT_GET_POD

// The target already holds a constructed value: destroy it, then construct from the Variant.
#define GDX_VARIANT_GET_OPAQUE(T, VTYPE)                               \
  bool Variant::get(T* r_out) const {                                  \
    if (type() != VTYPE) return false;                                 \
    fns(VTYPE).dtor(r_out->ptr());                                     \
    extract(*this, VTYPE, static_cast<uint8_t*>(r_out->ptr()));        \
    return true;                                                       \
  }
GDX_VARIANT_GET_OPAQUE(PackedFloat32Array, GDEXTENSION_VARIANT_TYPE_PACKED_FLOAT32_ARRAY)
GDX_VARIANT_GET_OPAQUE(PackedFloat64Array, GDEXTENSION_VARIANT_TYPE_PACKED_FLOAT64_ARRAY)
GDX_VARIANT_GET_OPAQUE(PackedStringArray, GDEXTENSION_VARIANT_TYPE_PACKED_STRING_ARRAY)
GDX_VARIANT_GET_OPAQUE(Array, GDEXTENSION_VARIANT_TYPE_ARRAY)
GDX_VARIANT_GET_OPAQUE(Dictionary, GDEXTENSION_VARIANT_TYPE_DICTIONARY)
#undef GDX_VARIANT_GET_OPAQUE

bool Variant::get(GDExtensionObjectPtr* r_out) const {
  if (type() != GDEXTENSION_VARIANT_TYPE_OBJECT) return false;
  extract(*this, GDEXTENSION_VARIANT_TYPE_OBJECT, r_out);
  return true;
}

std::string Variant::stringify() const {
  String s;
  gi.variant_stringify(opaque_, s.ptr());
  return s.utf8();
}

const char* variant_type_name(GDExtensionVariantType p_type) {
  static const char* names[] = {
      "Nil", "bool", "int", "float", "String", "Vector2", "Vector2i", "Rect2", "Rect2i", "Vector3",
      "Vector3i", "Transform2D", "Vector4", "Vector4i", "Plane", "Quaternion", "AABB", "Basis",
      "Transform3D", "Projection", "Color", "StringName", "NodePath", "RID", "Object", "Callable",
      "Signal", "Dictionary", "Array", "PackedByteArray", "PackedInt32Array", "PackedInt64Array",
      "PackedFloat32Array", "PackedFloat64Array", "PackedStringArray", "PackedVector2Array",
      "PackedVector3Array", "PackedColorArray", "PackedVector4Array"};
  return (p_type >= 0 && p_type < kTypeCount) ? names[p_type] : "unknown";
}

}  // namespace gdx
