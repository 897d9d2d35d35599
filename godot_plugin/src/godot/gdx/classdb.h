// Registering our classes with Godot: classes derived from engine classes, methods callable from
// GDScript (both the Variant `call` path and the typed `ptrcall` path), properties, signals and
// virtuals. Argument conversions live in Conv<T>, one specialisation per supported C++ type.
#pragma once

#include <string>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include "engine.h"
#include "types.h"

namespace gdx {

// PropertyUsageFlags and PropertyHint values from Godot's API (stable across 4.x).
constexpr uint32_t kUsageDefault = 6;            // STORAGE | EDITOR
constexpr uint32_t kUsageClassIsEnum = 65536;   // the property's class_name names its enum
constexpr uint32_t kUsageNilIsVariant = 131072;
constexpr uint32_t kHintNone = 0;
constexpr uint32_t kHintRange = 1;
constexpr uint32_t kHintEnum = 2;
constexpr uint32_t kHintFile = 13;
constexpr uint32_t kHintMultilineText = 18;

// --- conversions between C++ values and Godot's ptrcall slots / Variants ------------------

template <typename T>
struct Conv;

template <>
struct Conv<bool> {
  static constexpr GDExtensionVariantType kType = GDEXTENSION_VARIANT_TYPE_BOOL;
  static bool from_ptr(const void* p) { return *static_cast<const uint8_t*>(p) != 0; }
  static void to_ptr(void* r, bool v) { *static_cast<uint8_t*>(r) = v ? 1 : 0; }
  static bool from_variant(const Variant& v, bool* r) { return v.get(r); }
  static Variant to_variant(bool v) { return Variant(v); }
};

template <>
struct Conv<int64_t> {
  static constexpr GDExtensionVariantType kType = GDEXTENSION_VARIANT_TYPE_INT;
  static int64_t from_ptr(const void* p) { return *static_cast<const int64_t*>(p); }
  static void to_ptr(void* r, int64_t v) { *static_cast<int64_t*>(r) = v; }
  static bool from_variant(const Variant& v, int64_t* r) { return v.get(r); }
  static Variant to_variant(int64_t v) { return Variant(v); }
};

template <>
struct Conv<double> {
  static constexpr GDExtensionVariantType kType = GDEXTENSION_VARIANT_TYPE_FLOAT;
  static double from_ptr(const void* p) { return *static_cast<const double*>(p); }
  static void to_ptr(void* r, double v) { *static_cast<double*>(r) = v; }
  static bool from_variant(const Variant& v, double* r) { return v.get(r); }
  static Variant to_variant(double v) { return Variant(v); }
};

template <>
struct Conv<std::string> {
  static constexpr GDExtensionVariantType kType = GDEXTENSION_VARIANT_TYPE_STRING;
  static std::string from_ptr(const void* p) { return static_cast<const String*>(p)->utf8(); }
  static void to_ptr(void* r, const std::string& v) { *static_cast<String*>(r) = String(v); }
  static bool from_variant(const Variant& v, std::string* r) { return v.get(r); }
  static Variant to_variant(const std::string& v) { return Variant(v); }
};

// Plain value types are copied as they are laid out.
template <typename T, GDExtensionVariantType VT>
struct ConvPod {
  static constexpr GDExtensionVariantType kType = VT;
  static T from_ptr(const void* p) { return *static_cast<const T*>(p); }
  static void to_ptr(void* r, const T& v) { *static_cast<T*>(r) = v; }
  static bool from_variant(const Variant& v, T* r) { return v.get(r); }
  static Variant to_variant(const T& v) { return Variant(v); }
};
template <> struct Conv<Vector3> : ConvPod<Vector3, GDEXTENSION_VARIANT_TYPE_VECTOR3> {};
template <> struct Conv<Transform3D> : ConvPod<Transform3D, GDEXTENSION_VARIANT_TYPE_TRANSFORM3D> {};
template <> struct Conv<Color> : ConvPod<Color, GDEXTENSION_VARIANT_TYPE_COLOR> {};

// Opaque builtins: the slot holds a constructed value; assignment replaces it.
template <typename T, GDExtensionVariantType VT>
struct ConvOpaque {
  static constexpr GDExtensionVariantType kType = VT;
  static T from_ptr(const void* p) { return *static_cast<const T*>(p); }
  static void to_ptr(void* r, const T& v) { *static_cast<T*>(r) = v; }
  static bool from_variant(const Variant& v, T* r) { return v.get(r); }
  static Variant to_variant(const T& v) { return Variant(v); }
};
template <> struct Conv<Dictionary> : ConvOpaque<Dictionary, GDEXTENSION_VARIANT_TYPE_DICTIONARY> {};
template <> struct Conv<Array> : ConvOpaque<Array, GDEXTENSION_VARIANT_TYPE_ARRAY> {};
template <> struct Conv<PackedFloat32Array> : ConvOpaque<PackedFloat32Array, GDEXTENSION_VARIANT_TYPE_PACKED_FLOAT32_ARRAY> {};
template <> struct Conv<PackedFloat64Array> : ConvOpaque<PackedFloat64Array, GDEXTENSION_VARIANT_TYPE_PACKED_FLOAT64_ARRAY> {};
template <> struct Conv<PackedStringArray> : ConvOpaque<PackedStringArray, GDEXTENSION_VARIANT_TYPE_PACKED_STRING_ARRAY> {};

template <>
struct Conv<Variant> {
  static constexpr GDExtensionVariantType kType = GDEXTENSION_VARIANT_TYPE_NIL;  // with kUsageNilIsVariant
  static Variant from_ptr(const void* p) { return Variant::copy_of(p); }
  static void to_ptr(void* r, const Variant& v) { *static_cast<Variant*>(r) = v; }
  static bool from_variant(const Variant& v, Variant* r) { return *r = v, true; }
  static Variant to_variant(const Variant& v) { return v; }
};

template <typename T>
constexpr GDExtensionClassMethodArgumentMetadata metadata_of() {
  if constexpr (std::is_same_v<T, double>) return GDEXTENSION_METHOD_ARGUMENT_METADATA_REAL_IS_DOUBLE;
  if constexpr (std::is_same_v<T, int64_t>) return GDEXTENSION_METHOD_ARGUMENT_METADATA_INT_IS_INT64;
  return GDEXTENSION_METHOD_ARGUMENT_METADATA_NONE;
}

// --- method invokers -----------------------------------------------------------------------

template <auto M, typename C, typename R, typename... A>
struct Invoker {
  static constexpr size_t kArgCount = sizeof...(A);

  template <size_t... I>
  static void call_from_ptrs(C* p_self, const GDExtensionConstTypePtr* p_args, GDExtensionTypePtr r_ret,
                             std::index_sequence<I...>) {
    (void)p_args;
    if constexpr (std::is_void_v<R>) {
      (void)r_ret;
      (p_self->*M)(Conv<std::decay_t<A>>::from_ptr(p_args[I])...);
    } else {
      Conv<std::decay_t<R>>::to_ptr(r_ret, (p_self->*M)(Conv<std::decay_t<A>>::from_ptr(p_args[I])...));
    }
  }

  // Typed GDScript calls.
  static void ptrcall(void*, GDExtensionClassInstancePtr p_instance, const GDExtensionConstTypePtr* p_args,
                      GDExtensionTypePtr r_ret) {
    call_from_ptrs(static_cast<C*>(p_instance), p_args, r_ret, std::index_sequence_for<A...>{});
  }

  // Virtuals use the same slot conventions as ptrcall.
  static void virtual_call(GDExtensionClassInstancePtr p_instance, const GDExtensionConstTypePtr* p_args,
                           GDExtensionTypePtr r_ret) {
    call_from_ptrs(static_cast<C*>(p_instance), p_args, r_ret, std::index_sequence_for<A...>{});
  }

  template <size_t... I>
  static bool convert_args(const GDExtensionConstVariantPtr* p_args, std::tuple<std::decay_t<A>...>* r_values,
                           GDExtensionCallError* r_error, std::index_sequence<I...>) {
    (void)p_args;
    (void)r_values;
    (void)r_error;
    bool ok = true;
    // Stops at the first argument that does not convert, and names it in the call error.
    ((ok = ok && [&] {
       if (Conv<std::decay_t<A>>::from_variant(Variant::copy_of(p_args[I]), &std::get<I>(*r_values))) return true;
       r_error->error = GDEXTENSION_CALL_ERROR_INVALID_ARGUMENT;
       r_error->argument = int32_t(I);
       r_error->expected = int32_t(Conv<std::decay_t<A>>::kType);
       return false;
     }()),
     ...);
    return ok;
  }

  // Untyped calls (Object.call, callv, untyped GDScript): check count and types first.
  static void call(void*, GDExtensionClassInstancePtr p_instance, const GDExtensionConstVariantPtr* p_args,
                   GDExtensionInt p_count, GDExtensionVariantPtr r_ret, GDExtensionCallError* r_error) {
    if (p_count != GDExtensionInt(kArgCount)) {
      r_error->error = p_count < GDExtensionInt(kArgCount) ? GDEXTENSION_CALL_ERROR_TOO_FEW_ARGUMENTS
                                                           : GDEXTENSION_CALL_ERROR_TOO_MANY_ARGUMENTS;
      r_error->argument = 0;
      r_error->expected = int32_t(kArgCount);
      return;
    }
    std::tuple<std::decay_t<A>...> values;
    if (!convert_args(p_args, &values, r_error, std::index_sequence_for<A...>{})) return;
    C* self = static_cast<C*>(p_instance);
    if constexpr (std::is_void_v<R>) {
      std::apply([&](auto&... v) { (self->*M)(v...); }, values);
    } else {
      Variant out = Conv<std::decay_t<R>>::to_variant(std::apply([&](auto&... v) { return (self->*M)(v...); }, values));
      gi.variant_destroy(r_ret);
      out.copy_into_uninitialized(r_ret);
    }
    r_error->error = GDEXTENSION_CALL_OK;
  }
};

template <auto M, typename F>
struct InvokerFor;
template <auto M, typename C, typename R, typename... A>
struct InvokerFor<M, R (C::*)(A...)> {
  using type = Invoker<M, C, R, A...>;
  using Class = C;
  using Ret = R;
  static constexpr bool kConst = false;
};
template <auto M, typename C, typename R, typename... A>
struct InvokerFor<M, R (C::*)(A...) const> {
  using type = Invoker<M, C, R, A...>;
  using Class = C;
  using Ret = R;
  static constexpr bool kConst = true;
};

template <typename... A>
struct ArgList {
  static std::vector<GDExtensionVariantType> types() { return {Conv<std::decay_t<A>>::kType...}; }
  static std::vector<GDExtensionClassMethodArgumentMetadata> metadata() { return {metadata_of<std::decay_t<A>>()...}; }
};
template <typename F>
struct ArgsOf;
template <typename C, typename R, typename... A>
struct ArgsOf<R (C::*)(A...)> : ArgList<A...> {};
template <typename C, typename R, typename... A>
struct ArgsOf<R (C::*)(A...) const> : ArgList<A...> {};

// --- registration --------------------------------------------------------------------------

struct MethodDesc {
  const char* name;
  GDExtensionClassMethodCall call;
  GDExtensionClassMethodPtrCall ptrcall;
  bool is_const;
  bool has_return;
  GDExtensionVariantType return_type;
  GDExtensionClassMethodArgumentMetadata return_meta;
  std::vector<GDExtensionVariantType> arg_types;
  std::vector<GDExtensionClassMethodArgumentMetadata> arg_meta;
  std::vector<const char*> arg_names;
};
void register_method(const char* p_class, const MethodDesc& p_desc);

// Binds a member function of an extension class as a GDScript-callable method.
template <auto M>
void bind_method(const char* p_class, const char* p_name, std::initializer_list<const char*> p_arg_names = {}) {
  using For = InvokerFor<M, decltype(M)>;
  using Inv = typename For::type;
  using R = std::decay_t<typename For::Ret>;
  MethodDesc d;
  d.name = p_name;
  d.call = &Inv::call;
  d.ptrcall = &Inv::ptrcall;
  d.is_const = For::kConst;
  d.has_return = !std::is_void_v<R>;
  if constexpr (!std::is_void_v<R>) {
    d.return_type = Conv<R>::kType;
    d.return_meta = metadata_of<R>();
  } else {
    d.return_type = GDEXTENSION_VARIANT_TYPE_NIL;
    d.return_meta = GDEXTENSION_METHOD_ARGUMENT_METADATA_NONE;
  }
  d.arg_types = ArgsOf<decltype(M)>::types();
  d.arg_meta = ArgsOf<decltype(M)>::metadata();
  d.arg_names.assign(p_arg_names.begin(), p_arg_names.end());
  register_method(p_class, d);
}

// A property shown in the inspector, stored through its setter and getter methods.
void bind_property(const char* p_class, const char* p_name, GDExtensionVariantType p_type, const char* p_setter,
                   const char* p_getter, uint32_t p_hint = kHintNone, const char* p_hint_string = "",
                   uint32_t p_usage = kUsageDefault);
// An int property whose values are the constants of p_enum (bound with bind_integer_constant);
// p_hint_string labels them in order ("Passive,Policy,Puppet").
void bind_enum_property(const char* p_class, const char* p_name, const char* p_setter, const char* p_getter,
                        const char* p_enum, const char* p_hint_string);
// A constant of the class, in enum p_enum: ClassName.p_name in GDScript.
void bind_integer_constant(const char* p_class, const char* p_enum, const char* p_name, int64_t p_value);

struct SignalArg {
  const char* name;
  GDExtensionVariantType type;
};
void bind_signal(const char* p_class, const char* p_name, std::initializer_list<SignalArg> p_args = {});

// --- extension classes ---------------------------------------------------------------------

// Base of every class we expose: holds the engine object this instance extends.
class Wrapped {
 public:
  GDExtensionObjectPtr owner() const { return owner_; }
  void _notification(int32_t) {}
  // Adjusts how the inspector shows property p_name (a class hides this to change the hint of a
  // property from its state); true when it changed something.
  bool _validate_property(const std::string&, uint32_t*, std::string*) const { return false; }

 private:
  template <class T>
  friend struct ClassRegistrar;
  template <class T>
  friend T* instance_of(GDExtensionObjectPtr);
  GDExtensionObjectPtr owner_ = nullptr;
  const void* class_tag_ = nullptr;
};

// Live instances of our classes by engine object, so that an Object* from the engine (a child
// node, a parent) can be turned back into our C++ instance, checked for its class.
void registry_add(GDExtensionObjectPtr p_object, Wrapped* p_instance);
void registry_remove(GDExtensionObjectPtr p_object);
Wrapped* registry_find(GDExtensionObjectPtr p_object);

template <class T>
const void* class_tag() {
  static const char tag = 0;
  return &tag;
}

// The T behind an engine object, or null when it is not a T of ours.
template <class T>
T* instance_of(GDExtensionObjectPtr p_object) {
  Wrapped* w = p_object ? registry_find(p_object) : nullptr;
  return (w && w->class_tag_ == class_tag<T>()) ? static_cast<T*>(w) : nullptr;
}

using VirtualTable = std::vector<std::pair<std::string, GDExtensionClassCallVirtual>>;

template <class T>
struct ClassRegistrar {
  static VirtualTable& virtuals() {
    static VirtualTable table;
    return table;
  }

  static GDExtensionObjectPtr create(void*, GDExtensionBool p_notify_postinitialize) {
    StringName parent(T::kParentName), cls(T::kClassName);
    GDExtensionObjectPtr object = gi.classdb_construct_object2(parent.ptr());
    T* self = new T();
    self->owner_ = object;
    self->class_tag_ = class_tag<T>();
    registry_add(object, self);
    gi.object_set_instance(object, cls.ptr(), self);
    gi.object_set_instance_binding(object, g_library, self, &binding_callbacks());
    if (p_notify_postinitialize) object_notification(object, 0);  // NOTIFICATION_POSTINITIALIZE
    return object;
  }

  static void free(void*, GDExtensionClassInstancePtr p_instance) {
    T* self = static_cast<T*>(p_instance);
    registry_remove(self->owner_);
    delete self;
  }

  static GDExtensionClassCallVirtual get_virtual(void*, GDExtensionConstStringNamePtr p_name, uint32_t) {
    const std::string name = static_cast<const StringName*>(p_name)->utf8();
    for (const auto& entry : virtuals())
      if (entry.first == name) return entry.second;
    return nullptr;
  }

  static void notification(GDExtensionClassInstancePtr p_instance, int32_t p_what, GDExtensionBool) {
    static_cast<T*>(p_instance)->_notification(p_what);
  }

  static GDExtensionBool validate_property(GDExtensionClassInstancePtr p_instance, GDExtensionPropertyInfo* p_property) {
    if (!p_property || !p_property->name || !p_property->hint_string) return 0;
    const std::string name = static_cast<const StringName*>(p_property->name)->utf8();
    uint32_t hint = p_property->hint;
    std::string hint_string = static_cast<const String*>(p_property->hint_string)->utf8();
    if (!static_cast<const T*>(p_instance)->_validate_property(name, &hint, &hint_string)) return 0;
    p_property->hint = hint;
    *static_cast<String*>(p_property->hint_string) = String(hint_string);
    return 1;
  }

  static const GDExtensionInstanceBindingCallbacks& binding_callbacks() {
    static const GDExtensionInstanceBindingCallbacks callbacks = {
        [](void*, void*) -> void* { return nullptr; },
        [](void*, void*, void*) {},
        [](void*, void*, GDExtensionBool) -> GDExtensionBool { return 1; },
    };
    return callbacks;
  }
};

void register_class_info(const char* p_class, const char* p_parent, GDExtensionClassCreateInstance2 p_create,
                         GDExtensionClassFreeInstance p_free, GDExtensionClassGetVirtual2 p_get_virtual,
                         GDExtensionClassNotification2 p_notification, GDExtensionClassValidateProperty p_validate_property);

// Registers T (which defines kClassName, kParentName and static void bind()).
template <class T>
void register_class() {
  using Reg = ClassRegistrar<T>;
  register_class_info(T::kClassName, T::kParentName, &Reg::create, &Reg::free, &Reg::get_virtual, &Reg::notification,
                      &Reg::validate_property);
  T::bind();
}

// Makes a member function the implementation of an engine virtual such as _physics_process.
template <auto M>
void bind_virtual(const char* p_name) {
  using For = InvokerFor<M, decltype(M)>;
  ClassRegistrar<typename For::Class>::virtuals().emplace_back(p_name, &For::type::virtual_call);
}

void unregister_class(const char* p_class);

}  // namespace gdx
