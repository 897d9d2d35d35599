// The Godot C interface functions this extension uses, resolved by name once at start-up.
// The list is an X-macro so that adding a function is one line; a function the engine does not
// provide stops initialisation with its name.
#pragma once

#include <string>

#include <gdextension_interface.h>

#define GDX_INTERFACE_FUNCTIONS(X)                                                   \
  X(get_godot_version2, GDExtensionInterfaceGetGodotVersion2)                        \
  X(mem_alloc2, GDExtensionInterfaceMemAlloc2)                                       \
  X(mem_free2, GDExtensionInterfaceMemFree2)                                         \
  X(print_error_with_message, GDExtensionInterfacePrintErrorWithMessage)             \
  X(print_warning_with_message, GDExtensionInterfacePrintWarningWithMessage)         \
  X(variant_new_copy, GDExtensionInterfaceVariantNewCopy)                            \
  X(variant_new_nil, GDExtensionInterfaceVariantNewNil)                              \
  X(variant_destroy, GDExtensionInterfaceVariantDestroy)                             \
  X(variant_get_type, GDExtensionInterfaceVariantGetType)                            \
  X(variant_stringify, GDExtensionInterfaceVariantStringify)                         \
  X(variant_get_ptr_constructor, GDExtensionInterfaceVariantGetPtrConstructor)       \
  X(variant_get_ptr_destructor, GDExtensionInterfaceVariantGetPtrDestructor)         \
  X(variant_get_ptr_builtin_method, GDExtensionInterfaceVariantGetPtrBuiltinMethod)  \
  X(variant_get_ptr_utility_function, GDExtensionInterfaceVariantGetPtrUtilityFunction) \
  X(get_variant_from_type_constructor, GDExtensionInterfaceGetVariantFromTypeConstructor) \
  X(get_variant_to_type_constructor, GDExtensionInterfaceGetVariantToTypeConstructor) \
  X(string_new_with_utf8_chars_and_len2, GDExtensionInterfaceStringNewWithUtf8CharsAndLen2) \
  X(string_to_utf8_chars, GDExtensionInterfaceStringToUtf8Chars)                     \
  X(string_name_new_with_utf8_chars_and_len, GDExtensionInterfaceStringNameNewWithUtf8CharsAndLen) \
  X(packed_float32_array_operator_index, GDExtensionInterfacePackedFloat32ArrayOperatorIndex) \
  X(packed_float64_array_operator_index, GDExtensionInterfacePackedFloat64ArrayOperatorIndex) \
  X(packed_string_array_operator_index, GDExtensionInterfacePackedStringArrayOperatorIndex) \
  X(packed_int32_array_operator_index, GDExtensionInterfacePackedInt32ArrayOperatorIndex) \
  X(packed_vector3_array_operator_index, GDExtensionInterfacePackedVector3ArrayOperatorIndex) \
  X(packed_color_array_operator_index, GDExtensionInterfacePackedColorArrayOperatorIndex) \
  X(packed_byte_array_operator_index_const, GDExtensionInterfacePackedByteArrayOperatorIndexConst) \
  X(array_operator_index, GDExtensionInterfaceArrayOperatorIndex)                    \
  X(dictionary_operator_index, GDExtensionInterfaceDictionaryOperatorIndex)          \
  X(classdb_construct_object2, GDExtensionInterfaceClassdbConstructObject2)          \
  X(classdb_get_method_bind, GDExtensionInterfaceClassdbGetMethodBind)               \
  X(classdb_register_extension_class5, GDExtensionInterfaceClassdbRegisterExtensionClass5) \
  X(classdb_register_extension_class_method, GDExtensionInterfaceClassdbRegisterExtensionClassMethod) \
  X(classdb_register_extension_class_property, GDExtensionInterfaceClassdbRegisterExtensionClassProperty) \
  X(classdb_register_extension_class_property_group, GDExtensionInterfaceClassdbRegisterExtensionClassPropertyGroup) \
  X(classdb_register_extension_class_signal, GDExtensionInterfaceClassdbRegisterExtensionClassSignal) \
  X(classdb_register_extension_class_integer_constant, GDExtensionInterfaceClassdbRegisterExtensionClassIntegerConstant) \
  X(classdb_unregister_extension_class, GDExtensionInterfaceClassdbUnregisterExtensionClass) \
  X(object_set_instance, GDExtensionInterfaceObjectSetInstance)                      \
  X(object_set_instance_binding, GDExtensionInterfaceObjectSetInstanceBinding)       \
  X(object_get_instance_binding, GDExtensionInterfaceObjectGetInstanceBinding)       \
  X(object_method_bind_ptrcall, GDExtensionInterfaceObjectMethodBindPtrcall)         \
  X(object_method_bind_call, GDExtensionInterfaceObjectMethodBindCall)               \
  X(object_destroy, GDExtensionInterfaceObjectDestroy)                               \
  X(global_get_singleton, GDExtensionInterfaceGlobalGetSingleton)                    \
  X(editor_help_load_xml_from_utf8_chars, GDExtensionsInterfaceEditorHelpLoadXmlFromUtf8Chars)

namespace gdx {

struct Interface {
#define GDX_DECLARE(name, type) type name = nullptr;
  GDX_INTERFACE_FUNCTIONS(GDX_DECLARE)
#undef GDX_DECLARE
};

// The resolved functions and the library token; valid after load_interface().
extern Interface gi;
extern GDExtensionClassLibraryPtr g_library;

// Resolves every function; on failure names the first missing one in r_missing.
bool load_interface(GDExtensionInterfaceGetProcAddress p_get_proc, GDExtensionClassLibraryPtr p_library,
                    std::string* r_missing);

}  // namespace gdx
