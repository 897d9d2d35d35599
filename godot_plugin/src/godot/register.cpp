// Entry point of the AIP boxers GDExtension: resolves Godot's interface, then registers our
// classes at the SCENE level.
#include <cstdio>
#include <string>

#include "arena_node.h"
#include "fighter_node.h"
#include "core/mujoco_world.h"
#include "gdx/classdb.h"
#include "gdx/engine.h"
#include "gdx/interface.h"
#include "policy_model.h"

namespace aip {
extern const char* const kDocClasses[];
extern const size_t kDocClassCount;
}  // namespace aip

namespace {

bool g_ready = false;

void initialize(void*, GDExtensionInitializationLevel p_level) {
  // The class reference for the editor's help (godot_plugin/doc_classes/).
  if (p_level == GDEXTENSION_INITIALIZATION_EDITOR && g_ready) {
    for (size_t i = 0; i < aip::kDocClassCount; ++i) gdx::gi.editor_help_load_xml_from_utf8_chars(aip::kDocClasses[i]);
    return;
  }
  if (p_level != GDEXTENSION_INITIALIZATION_SCENE) return;
  std::string missing;
  if (!gdx::init_types(&missing) || !gdx::init_engine(&missing)) {
    gdx::report_error("AIP extension: this Godot lacks " + missing + "; the AIP classes are not registered",
                      __func__, __FILE__, __LINE__);
    return;
  }
  aip::install_mujoco_handlers();
  gdx::register_class<aip::AIPArena>();
  gdx::register_class<aip::AIPFighter>();
  gdx::register_class<aip::AIPPolicyModel>();
  g_ready = true;
}

void deinitialize(void*, GDExtensionInitializationLevel p_level) {
  if (p_level != GDEXTENSION_INITIALIZATION_SCENE || !g_ready) return;
  gdx::unregister_class(aip::AIPPolicyModel::kClassName);
  gdx::unregister_class(aip::AIPFighter::kClassName);
  gdx::unregister_class(aip::AIPArena::kClassName);
  g_ready = false;
}

}  // namespace

extern "C" __attribute__((visibility("default"))) GDExtensionBool aip_library_init(
    GDExtensionInterfaceGetProcAddress p_get_proc_address, GDExtensionClassLibraryPtr p_library,
    GDExtensionInitialization* r_initialization) {
  std::string missing;
  if (!gdx::load_interface(p_get_proc_address, p_library, &missing)) {
    // Without the interface there is no way to print through Godot; stderr is all we have.
    std::fprintf(stderr, "AIP extension: Godot interface function '%s' not found (Godot 4.6+ needed)\n", missing.c_str());
    return 0;
  }
  r_initialization->initialize = initialize;
  r_initialization->deinitialize = deinitialize;
  r_initialization->userdata = nullptr;
  r_initialization->minimum_initialization_level = GDEXTENSION_INITIALIZATION_SCENE;
  return 1;
}
