#include "classdb.h"

#include <mutex>
#include <unordered_map>

namespace gdx {

namespace {
std::mutex g_registry_mutex;
std::unordered_map<GDExtensionObjectPtr, Wrapped*> g_registry;
}  // namespace

void registry_add(GDExtensionObjectPtr p_object, Wrapped* p_instance) {
  std::lock_guard<std::mutex> lock(g_registry_mutex);
  g_registry[p_object] = p_instance;
}

void registry_remove(GDExtensionObjectPtr p_object) {
  std::lock_guard<std::mutex> lock(g_registry_mutex);
  g_registry.erase(p_object);
}

Wrapped* registry_find(GDExtensionObjectPtr p_object) {
  std::lock_guard<std::mutex> lock(g_registry_mutex);
  auto it = g_registry.find(p_object);
  return it == g_registry.end() ? nullptr : it->second;
}

void register_class_info(const char* p_class, const char* p_parent, GDExtensionClassCreateInstance2 p_create,
                         GDExtensionClassFreeInstance p_free, GDExtensionClassGetVirtual2 p_get_virtual,
                         GDExtensionClassNotification2 p_notification, GDExtensionClassValidateProperty p_validate_property) {
  StringName cls(p_class), parent(p_parent);
  GDExtensionClassCreationInfo5 info = {};
  info.is_virtual = 0;
  info.is_abstract = 0;
  info.is_exposed = 1;
  info.is_runtime = 0;
  info.notification_func = p_notification;
  info.validate_property_func = p_validate_property;
  info.create_instance_func = p_create;
  info.free_instance_func = p_free;
  info.get_virtual_func = p_get_virtual;
  gi.classdb_register_extension_class5(g_library, cls.ptr(), parent.ptr(), &info);
}

void unregister_class(const char* p_class) {
  StringName cls(p_class);
  gi.classdb_unregister_extension_class(g_library, cls.ptr());
}

static GDExtensionPropertyInfo property_info(GDExtensionVariantType p_type, StringName* p_name, StringName* p_class_name,
                                             String* p_hint_string, uint32_t p_hint, uint32_t p_usage) {
  GDExtensionPropertyInfo info = {};
  info.type = p_type;
  info.name = p_name->ptr();
  info.class_name = p_class_name->ptr();
  info.hint = p_hint;
  info.hint_string = p_hint_string->ptr();
  info.usage = p_usage | (p_type == GDEXTENSION_VARIANT_TYPE_NIL ? kUsageNilIsVariant : 0);
  return info;
}

void register_method(const char* p_class, const MethodDesc& p_desc) {
  StringName cls(p_class), name(p_desc.name), empty_class;
  String empty;
  const size_t n = p_desc.arg_types.size();
  // Argument names default to arg0, arg1, ... when fewer are given.
  std::vector<StringName> arg_names;
  arg_names.reserve(n);
  for (size_t i = 0; i < n; ++i)
    arg_names.emplace_back(i < p_desc.arg_names.size() ? p_desc.arg_names[i] : ("arg" + std::to_string(i)).c_str());
  std::vector<GDExtensionPropertyInfo> args(n);
  for (size_t i = 0; i < n; ++i) args[i] = property_info(p_desc.arg_types[i], &arg_names[i], &empty_class, &empty, 0, kUsageDefault);
  StringName ret_name;
  GDExtensionPropertyInfo ret = property_info(p_desc.return_type, &ret_name, &empty_class, &empty, 0, kUsageDefault);
  std::vector<GDExtensionClassMethodArgumentMetadata> meta = p_desc.arg_meta;

  GDExtensionClassMethodInfo info = {};
  info.name = name.ptr();
  info.method_userdata = nullptr;
  info.call_func = p_desc.call;
  info.ptrcall_func = p_desc.ptrcall;
  info.method_flags = GDEXTENSION_METHOD_FLAGS_DEFAULT | (p_desc.is_const ? GDEXTENSION_METHOD_FLAG_CONST : 0);
  info.has_return_value = p_desc.has_return ? 1 : 0;
  info.return_value_info = p_desc.has_return ? &ret : nullptr;
  info.return_value_metadata = p_desc.return_meta;
  info.argument_count = uint32_t(n);
  info.arguments_info = n ? args.data() : nullptr;
  info.arguments_metadata = n ? meta.data() : nullptr;
  gi.classdb_register_extension_class_method(g_library, cls.ptr(), &info);
}

void bind_property(const char* p_class, const char* p_name, GDExtensionVariantType p_type, const char* p_setter,
                   const char* p_getter, uint32_t p_hint, const char* p_hint_string, uint32_t p_usage) {
  StringName cls(p_class), name(p_name), setter(p_setter), getter(p_getter), empty_class;
  String hint_string(p_hint_string);
  GDExtensionPropertyInfo info = property_info(p_type, &name, &empty_class, &hint_string, p_hint, p_usage);
  gi.classdb_register_extension_class_property(g_library, cls.ptr(), &info, setter.ptr(), getter.ptr());
}

void bind_enum_property(const char* p_class, const char* p_name, const char* p_setter, const char* p_getter,
                        const char* p_enum, const char* p_hint_string) {
  StringName cls(p_class), name(p_name), setter(p_setter), getter(p_getter);
  StringName enum_name((std::string(p_class) + "." + p_enum).c_str());
  String hint_string(p_hint_string);
  GDExtensionPropertyInfo info = property_info(GDEXTENSION_VARIANT_TYPE_INT, &name, &enum_name, &hint_string, kHintEnum,
                                               kUsageDefault | kUsageClassIsEnum);
  gi.classdb_register_extension_class_property(g_library, cls.ptr(), &info, setter.ptr(), getter.ptr());
}

void bind_integer_constant(const char* p_class, const char* p_enum, const char* p_name, int64_t p_value) {
  StringName cls(p_class), enum_name(p_enum), name(p_name);
  gi.classdb_register_extension_class_integer_constant(g_library, cls.ptr(), enum_name.ptr(), name.ptr(), p_value, 0);
}

void bind_signal(const char* p_class, const char* p_name, std::initializer_list<SignalArg> p_args) {
  StringName cls(p_class), name(p_name), empty_class;
  String empty;
  std::vector<StringName> names;
  names.reserve(p_args.size());
  for (const SignalArg& a : p_args) names.emplace_back(a.name);
  std::vector<GDExtensionPropertyInfo> args;
  size_t i = 0;
  for (const SignalArg& a : p_args) args.push_back(property_info(a.type, &names[i++], &empty_class, &empty, 0, kUsageDefault));
  gi.classdb_register_extension_class_signal(g_library, cls.ptr(), name.ptr(), args.empty() ? nullptr : args.data(),
                                             GDExtensionInt(args.size()));
}

}  // namespace gdx
