# Builds the AIP boxers GDExtension.
#
#   scons [target=template_debug|template_release] [godot=PATH] [compiledb=yes] [tests=yes] [-j2]
#
# Outputs (demo_project/addons/aip/bin/):
#   libaip.linux.<target>.x86_64.so   the extension (rpath $ORIGIN)
#   libmujoco.so.4.0.1, libonnxruntime.so.1   the native libraries it loads, copied beside it
# and build/<target>/:
#   libaip_core.a      the plain C++ core (MuJoCo world, ONNX model; no Godot headers)
#   core_tests         GoogleTest executable for the core (tests=yes, the default)
#   runtime_bench      per-tick cost of physics and policies (make bench)
#
# Dependencies come from .deps/ (made by tools/setup.sh): MuJoCo and ONNX Runtime headers and
# libraries, and gdextension_interface.h + extension_api.json dumped from the Godot binary.
# godot=PATH dumps those two files from another Godot 4.6+ binary into build/godot_api/.
import os
import subprocess
import sys

vars = Variables(None, ARGUMENTS)
vars.Add(EnumVariable("target", "build flavour", "template_debug", allowed_values=("template_debug", "template_release")))
vars.Add(PathVariable("godot", "Godot binary to dump the extension API from (default: the one tools/setup.sh chose)", "", PathVariable.PathAccept))
vars.Add(BoolVariable("compiledb", "write compile_commands.json for editors", False))
vars.Add(BoolVariable("tests", "build the core's GoogleTest executable", True))
vars.Add(PathVariable("deps", "folder with mujoco/, onnxruntime/, godot/", "#.deps", PathVariable.PathAccept))

env = Environment(variables=vars, ENV=os.environ, tools=["default"])
Help(vars.GenerateHelpText(env))
if env.GetOption("num_jobs") == 1:
    SetOption("num_jobs", os.cpu_count() or 2)

target = env["target"]
deps = Dir(env["deps"]).abspath
build = Dir("#build/" + target).abspath
bin_dir = Dir("#demo_project/addons/aip/bin").abspath

for needed in ("mujoco/include/mujoco/mujoco.h", "onnxruntime/include/onnxruntime_c_api.h",
               "mujoco/lib/libmujoco.so.4.0.1", "onnxruntime/lib/libonnxruntime.so.1"):
    if not os.path.exists(os.path.join(deps, needed)):
        print(f"SConstruct: {os.path.join(deps, needed)} is missing: run tools/setup.sh (or make setup) first")
        Exit(1)

# --- Godot's interface: the dumped header and API description -------------------------------
if env["godot"]:
    api_dir = Dir("#build/godot_api").abspath
    os.makedirs(api_dir, exist_ok=True)
    rc = subprocess.call([env["godot"], "--headless", "--dump-extension-api", "--dump-gdextension-interface"], cwd=api_dir)
    if rc != 0:
        print(f"SConstruct: {env['godot']} could not dump the extension API (exit {rc})")
        Exit(1)
else:
    api_dir = os.path.join(deps, "godot")
for needed in ("gdextension_interface.h", "extension_api.json"):
    if not os.path.exists(os.path.join(api_dir, needed)):
        print(f"SConstruct: {os.path.join(api_dir, needed)} is missing: run tools/setup.sh first")
        Exit(1)

gen_dir = os.path.join(build, "gen")
sys.path.insert(0, Dir("#godot_plugin/tools").abspath)
import gen_godot_api  # noqa: E402


def generate_api_header(target, source, env):
    import json
    text = gen_godot_api.generate(json.loads(open(str(source[0])).read()))
    with open(str(target[0]), "w") as f:
        f.write(text)


api_header = env.Command(os.path.join(gen_dir, "godot_api.gen.h"),
                         [os.path.join(api_dir, "extension_api.json"), "#godot_plugin/tools/gen_godot_api.py"],
                         generate_api_header)

# --- flags -----------------------------------------------------------------------------------
env.Append(CXXFLAGS=["-std=c++17", "-Wall", "-Wextra", "-fPIC", "-fvisibility=hidden"])
if target == "template_debug":
    env.Append(CXXFLAGS=["-O2", "-g"], CPPDEFINES=["AIP_DEBUG"])
else:
    env.Append(CXXFLAGS=["-O2"], CPPDEFINES=["NDEBUG"])
# Third-party headers as system headers: their warnings are not ours.
env.Append(CXXFLAGS=["-isystem", os.path.join(deps, "mujoco/include"),
                     "-isystem", os.path.join(deps, "onnxruntime/include")])
env.Append(CPPPATH=["#godot_plugin/src"])

if env["compiledb"]:
    env.Tool("compilation_db")
    env.Alias("compiledb", env.CompilationDatabase("#compile_commands.json"))
    Default("compiledb")

# --- the core: plain C++ ---------------------------------------------------------------------
core_env = env.Clone()
core_sources = ["mujoco_world.cpp", "onnx_model.cpp", "sha256.cpp", "policy.cpp", "puppet.cpp", "arena.cpp"]
core_objs = [core_env.SharedObject(os.path.join(build, "core", s.replace(".cpp", ".os")), "#godot_plugin/src/core/" + s)
             for s in core_sources]
core_lib = core_env.StaticLibrary(os.path.join(build, "aip_core"), core_objs)

# --- native libraries beside the extension ---------------------------------------------------
libs = [env.Command(os.path.join(bin_dir, "libmujoco.so.4.0.1"), os.path.join(deps, "mujoco/lib/libmujoco.so.4.0.1"), Copy("$TARGET", "$SOURCE")),
        env.Command(os.path.join(bin_dir, "libonnxruntime.so.1"), os.path.join(deps, "onnxruntime/lib/libonnxruntime.so.1"), Copy("$TARGET", "$SOURCE"))]

# --- the Godot glue --------------------------------------------------------------------------
glue_env = env.Clone()
glue_env.Append(CXXFLAGS=["-isystem", api_dir, "-isystem", gen_dir],
                CPPPATH=["#godot_plugin/src/godot"])
glue_sources = ["gdx/interface.cpp", "gdx/types.cpp", "gdx/engine.cpp", "gdx/classdb.cpp",
                "arena_node.cpp", "fighter_node.cpp", "policy_model.cpp", "register.cpp"]
glue_objs = []
for s in glue_sources:
    obj = glue_env.SharedObject(os.path.join(build, "godot", s.replace(".cpp", ".os")), "#godot_plugin/src/godot/" + s)
    glue_env.Depends(obj, api_header)
    glue_objs.append(obj)

glue_env.Append(LIBPATH=[bin_dir], LIBS=[core_lib, File(os.path.join(bin_dir, "libmujoco.so.4.0.1")), File(os.path.join(bin_dir, "libonnxruntime.so.1"))],
                LINKFLAGS=["-Wl,-rpath,'$$ORIGIN'", "-Wl,--no-undefined", "-Wl,-z,origin"])
extension = glue_env.SharedLibrary(os.path.join(bin_dir, f"libaip.linux.{target}.x86_64.so"), glue_objs, SHLIBPREFIX="", SHLIBSUFFIX="")
glue_env.Depends(extension, libs)
Default(extension)

# --- core tests --------------------------------------------------------------------------------
if env["tests"]:
    test_env = core_env.Clone()
    test_env.Append(LIBS=[core_lib, File(os.path.join(bin_dir, "libmujoco.so.4.0.1")), File(os.path.join(bin_dir, "libonnxruntime.so.1")),
                          "gtest", "gtest_main", "pthread"],
                    LINKFLAGS=["-Wl,-rpath," + bin_dir])
    test_sources = sorted(Glob("#godot_plugin/tests/test_*.cpp", strings=True))
    test_objs = [test_env.Object(os.path.join(build, "tests", os.path.basename(s).replace(".cpp", ".o")), s) for s in test_sources]
    core_tests = test_env.Program(os.path.join(build, "core_tests"), test_objs)
    test_env.Depends(core_tests, libs)
    Default(core_tests)

# --- runtime benchmark -------------------------------------------------------------------------
bench_env = core_env.Clone()
bench_env.Append(LIBS=[core_lib, File(os.path.join(bin_dir, "libmujoco.so.4.0.1")), File(os.path.join(bin_dir, "libonnxruntime.so.1")), "pthread"],
                 LINKFLAGS=["-Wl,-rpath," + bin_dir])
runtime_bench = bench_env.Program(os.path.join(build, "runtime_bench"),
                                  [bench_env.Object(os.path.join(build, "bench", "runtime_bench.o"), "#godot_plugin/bench/runtime_bench.cpp")])
bench_env.Depends(runtime_bench, libs)
Default(runtime_bench)
