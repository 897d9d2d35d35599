#include "interface.h"

namespace gdx {

Interface gi;
GDExtensionClassLibraryPtr g_library = nullptr;

bool load_interface(GDExtensionInterfaceGetProcAddress p_get_proc, GDExtensionClassLibraryPtr p_library,
                    std::string* r_missing) {
  g_library = p_library;
#define GDX_RESOLVE(name, type)                                   \
  gi.name = reinterpret_cast<type>(p_get_proc(#name));            \
  if (!gi.name) {                                                 \
    if (r_missing) *r_missing = #name;                            \
    return false;                                                 \
  }
  GDX_INTERFACE_FUNCTIONS(GDX_RESOLVE)
#undef GDX_RESOLVE
  return true;
}

}  // namespace gdx
