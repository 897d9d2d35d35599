"""The Godot addon as a product: both libraries load, docs/addon.md works as written in a new
project, `make addon`'s zip holds what it should and installs, and the Godot conventions hold
(tests/godot/test_addon_api.gd)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from godot_env import ADDON, GodotRun, godot_binary, make_project, run_godot

REPO = Path(__file__).resolve().parents[2]
DOCS = REPO / "docs" / "addon.md"
POLICIES = REPO / "demo_project" / "policies"
LIBRARIES = {"template_debug": "libaip.linux.template_debug.x86_64.so",
             "template_release": "libaip.linux.template_release.x86_64.so"}  # fmt: skip
EXTENSION_LINE = "res://addons/aip/aip.gdextension"
TICKS = 420  # 7 s: the shipped pair lands its first hit 4.8 s into the bout (trainer/aip/closed_loop.py)

# Prints what a project sees of the extension: which AIP library the process mapped, the classes.
LOAD_PROBE = """extends SceneTree

func _process(_delta: float) -> bool:
	var maps := ""
	var f := FileAccess.open("/proc/self/maps", FileAccess.READ)  # size 0: read it line by line
	while f != null and not f.eof_reached():
		maps += f.get_line() + "\n"
	for lib in ["libaip.linux.template_debug.x86_64.so", "libaip.linux.template_release.x86_64.so"]:
		if maps.contains(lib):
			print("MAPPED " + lib)
	var arena = ClassDB.instantiate("AIPArena") if ClassDB.class_exists("AIPArena") else null
	if arena != null:
		arena.show_geoms = false
		arena.running = false
		arena.model_path = "res://addons/aip/models/arena.xml"
		root.add_child(arena)
		var ok: bool = arena.is_loaded() and arena.step(2) and arena.get_fighter_names() == ["red", "blue"]
		print("ARENA " + ("steps" if ok else "failed: " + arena.get_last_error()))
		arena.free()
	print("CLASSES %s %s %s" % [ClassDB.class_exists("AIPArena"), ClassDB.class_exists("AIPFighter"),
		ClassDB.class_exists("AIPPolicyModel")])
	quit(0)
	return true
"""

# Counts physics ticks and signals beside the documented scene, then prints where the boxers are.
TICK_PROBE = """extends Node

var ticks := 0
var signals := {"model_loaded": 0, "hit_landed": 0, "fighter_fell": 0, "bout_reset": 0}
var arena: AIPArena

func _ready() -> void:
	process_physics_priority = 100  # after the arena's own tick

func _physics_process(_delta: float) -> void:
	if arena == null:
		var main := get_tree().current_scene
		arena = main.get_node("Arena") if main != null else null
		if arena == null:
			return
		signals["model_loaded"] = 1 if arena.is_loaded() else 0
		for s in ["hit_landed", "fighter_fell", "bout_reset"]:
			arena.connect(s, func(_a = null, _b = null, _c = null, _d = null) -> void: signals[s] += 1)
	ticks += 1
	if ticks < __TICKS__:
		return
	for f in arena.get_children():
		if f is AIPFighter:
			var p: Vector3 = f.get_root_position()
			print("FIGHTER %s mode %d at %.4f %.4f %.4f" % [f.fighter, f.get_active_mode(), p.x, p.y, p.z])
	print("TIME %.4f" % arena.get_time())
	print("SIGNALS %s" % JSON.stringify(signals))
	get_tree().quit(0)
""".replace("__TICKS__", str(TICKS))


def godot_env(home: Path) -> dict[str, str]:
    home.mkdir(parents=True, exist_ok=True)
    return dict(os.environ, HOME=str(home), XDG_CONFIG_HOME=str(home / ".config"),
                XDG_DATA_HOME=str(home / ".local/share"), XDG_CACHE_HOME=str(home / ".cache"))  # fmt: skip


def new_project(root: Path, name: str) -> Path:
    """What Godot's project manager makes: a folder with a project.godot."""
    project = root / name
    project.mkdir(parents=True)
    (project / "project.godot").write_text(f'config_version=5\n\n[application]\n\nconfig/name="{name}"\n'
                                           'config/features=PackedStringArray("4.6")\n')  # fmt: skip
    return project


def doc_blocks() -> dict[str, str]:
    """docs/addon.md's code blocks, keyed by their first line."""
    text = DOCS.read_text()
    return {body.split("\n", 1)[0]: body for body in re.findall(r"```\w*\n(.*?)```", text, flags=re.S)}


def doc_block(first_line_start: str) -> str:
    found = [body for first, body in doc_blocks().items() if first.startswith(first_line_start)]
    assert len(found) == 1, f"docs/addon.md: expected one code block starting {first_line_start!r}"
    return found[0]


def run_install_commands(project: Path, home: Path) -> subprocess.CompletedProcess:
    """docs/addon.md's install block, as written: AIP the checkout, `godot` the Godot we test with."""
    script = f'godot() {{ "{godot_binary()}" "$@"; }}\nset -e\n' + doc_block("# in your project's folder")
    return subprocess.run(["bash", "-c", script], cwd=project, capture_output=True, text=True, timeout=300,
                          env=dict(godot_env(home), AIP=str(REPO)))  # fmt: skip


# --- both libraries -------------------------------------------------------------------------


@pytest.mark.parametrize("target", sorted(LIBRARIES))
def test_each_library_loads(tmp_path, target):
    """make build builds both; each loads in Godot and runs the arena (a .gdextension naming that one)."""
    lib = LIBRARIES[target]
    assert (ADDON / "bin" / lib).is_file(), f"{lib} missing: make build builds both flavours"
    project = new_project(tmp_path, "load")
    addon = project / "addons" / "aip"
    shutil.copytree(ADDON, addon)
    ext = (addon / "aip.gdextension").read_text()
    libs = f'[libraries]\nlinux.x86_64 = "res://addons/aip/bin/{lib}"\n\n[dependencies]'
    (addon / "aip.gdextension").write_text(re.sub(r"\[libraries\].*?\[dependencies\]", libs, ext, flags=re.S))
    (project / ".godot").mkdir()
    (project / ".godot" / "extension_list.cfg").write_text(EXTENSION_LINE + "\n")
    (project / "probe.gd").write_text(LOAD_PROBE)
    run = run_godot(project, ["--script", "res://probe.gd"])
    assert run.returncode == 0, run.stdout + run.stderr[-3000:]
    assert f"MAPPED {lib}" in run.stdout and run.stdout.count("MAPPED ") == 1, run.stdout
    assert "CLASSES true true true" in run.stdout and "ARENA steps" in run.stdout, run.stdout + run.stderr[-3000:]


def test_the_gdextension_names_both_libraries_and_their_dependencies():
    ext = (ADDON / "aip.gdextension").read_text()
    for key, target in (("linux.debug.x86_64", "template_debug"), ("linux.release.x86_64", "template_release")):
        assert f'{key} = "res://addons/aip/bin/{LIBRARIES[target]}"' in ext
        assert re.search(rf"^{re.escape(key)} = \{{.*libmujoco\.so\.4\.0\.1.*libonnxruntime\.so\.1", ext, flags=re.M)
    icons = re.search(r"\[icons\]\n(.*?)(\n\[|\Z)", ext, flags=re.S)
    assert icons, "the .gdextension has no [icons] section"
    for cls in ("AIPArena", "AIPFighter", "AIPPolicyModel"):
        m = re.search(rf'^{cls} = "res://addons/aip/(icons/{cls}\.svg)"$', icons.group(1), flags=re.M)
        assert m and (ADDON / m.group(1)).is_file(), f"no icon for {cls}"
        assert "<svg" in (ADDON / m.group(1)).read_text()


# --- docs/addon.md in a new project ---------------------------------------------------------------


@pytest.fixture(scope="module")
def fresh_project(tmp_path_factory):
    """A new project set up and run exactly as docs/addon.md says: (install output, import, run)."""
    root = tmp_path_factory.mktemp("fresh")
    project = new_project(root, "my_game")
    install = run_install_commands(project, root / "home")
    for name in ("; res://main.tscn", "# res://main.gd"):
        body = doc_block(name)
        (project / name.split("res://")[1]).write_text(body)
    # the probe beside the scene: counts TICKS physics ticks and the signals, prints, quits
    (project / "tick_probe.gd").write_text(TICK_PROBE)
    with (project / "project.godot").open("a") as f:
        f.write('\n[autoload]\n\nTickProbe="*res://tick_probe.gd"\n')
    run = run_godot(project, ["res://main.tscn"], timeout_s=180)
    print(install.stdout[-2000:], install.stderr[-2000:], run.stdout[-4000:], sep="\n")
    return project, install, run


def test_the_readme_install_is_the_documented_one():
    readme = (REPO / "README.md").read_text()
    block = readme[readme.index("### Use it in your game"):]
    block = re.search(r"```sh\n(.*?)```", block, flags=re.S).group(1)
    documented = doc_block("# in your project's folder")

    def commands(text: str) -> list[str]:
        joined = re.sub(r"\\\n\s*", " ", text)
        return [re.sub(r"\s+#.*$", "", line).strip() for line in joined.splitlines() if line.strip() and not line.startswith("#")]

    assert commands(block) == commands(documented)


def test_the_documented_install_imports_without_the_first_import_abort(fresh_project):
    project, install, _ = fresh_project
    assert install.returncode == 0, f"the install commands failed ({install.returncode}): {install.stderr[-3000:]}"
    assert (project / ".godot" / "extension_list.cfg").read_text().split() == [EXTENSION_LINE]
    assert (project / "addons" / "aip" / "bin" / LIBRARIES["template_release"]).is_file()
    assert (project / ".godot" / "imported").is_dir(), "the import did not run"


def test_the_documented_scene_runs_420_ticks_with_its_signals(fresh_project):
    _, _, run = fresh_project
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert "arena loaded: [\"red\", \"blue\"]" in run.stdout, run.stdout[-3000:]
    time = float(re.search(r"^TIME (\S+)", run.stdout, flags=re.M).group(1))
    assert abs(time - TICKS * 2 / 120) < 1e-6, f"{TICKS} ticks of 2 physics steps at 120 Hz, got {time} s"
    fighters = {m[0]: (int(m[1]), float(m[2]), float(m[3]), float(m[4]))
                for m in re.findall(r"^FIGHTER (\w+) mode (\d) at (\S+) (\S+) (\S+)$", run.stdout, flags=re.M)}  # fmt: skip
    assert set(fighters) == {"red", "blue"}, run.stdout[-3000:]
    for name, (mode, x, y, z) in fighters.items():
        assert mode == 1, f"{name} does not run its policy: {run.stderr[-3000:]}"
        assert 0.5 < y < 1.3 and abs(x) < 3 and abs(z) < 3, f"{name}'s pelvis at ({x}, {y}, {z}): down or out of the ring"
    (_, rx, _, rz), (_, bx, _, bz) = fighters["red"], fighters["blue"]
    assert ((rx - bx) ** 2 + (rz - bz) ** 2) ** 0.5 < 1.6, "the boxers did not close in"
    signals = json.loads(re.search(r"^SIGNALS (.*)$", run.stdout, flags=re.M).group(1))
    assert signals["model_loaded"] == 1 and signals["hit_landed"] >= 1, signals
    lines = re.findall(r"^(red|blue) hits (red|blue) on (\S+) at ([\d.]+) m/s$", run.stdout, flags=re.M)
    assert len(lines) == signals["hit_landed"] and all(a != t for a, t, _, _ in lines), (lines, signals)
    assert signals["fighter_fell"] == run.stdout.count(" is down"), run.stdout[-3000:]
    assert "SCRIPT ERROR" not in run.stderr and "ERROR" not in run.stderr, run.stderr[-3000:]


# --- make addon --------------------------------------------------------------------------------


def test_make_addon_zip_holds_the_addon_the_libraries_and_the_licences(tmp_path):
    proc = subprocess.run([sys.executable, str(REPO / "tools" / "package_addon.py"), "-o", str(tmp_path)],
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    import tomllib

    version = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"]
    path = tmp_path / f"aip-addon-{version}.zip"
    assert path.is_file(), proc.stdout
    top = f"aip-addon-{version}/addons/aip/"
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
        expected = {top + n for n in ["aip.gdextension", "aip.gdextension.uid", "README.md", "models/arena.xml",
                                      "models/boxer_body.bin",
                                      *(f"icons/{c}.svg{i}" for c in ("AIPArena", "AIPFighter", "AIPPolicyModel")
                                        for i in ("", ".import")),
                                      *(f"bin/{lib}" for lib in LIBRARIES.values()),
                                      "bin/libmujoco.so.4.0.1", "bin/libonnxruntime.so.1",
                                      "licenses/MuJoCo-LICENSE.txt", "licenses/MuJoCo-THIRD_PARTY.md",
                                      "licenses/onnxruntime-LICENSE.txt",
                                      "licenses/onnxruntime-ThirdPartyNotices.txt"]}  # fmt: skip
        if (REPO / "LICENSE").exists():
            expected.add(top + "licenses/LICENSE.txt")
        assert names == expected, f"missing {sorted(expected - names)}, extra {sorted(names - expected)}"
        assert "Apache License" in z.read(top + "licenses/MuJoCo-LICENSE.txt").decode()
        assert "MIT License" in z.read(top + "licenses/onnxruntime-LICENSE.txt").decode()
        for lib in [*LIBRARIES.values(), "libmujoco.so.4.0.1", "libonnxruntime.so.1"]:
            assert z.read(top + f"bin/{lib}") == (ADDON / "bin" / lib).read_bytes(), lib
            assert (z.getinfo(top + f"bin/{lib}").external_attr >> 16) & 0o111, f"{lib} not executable"
        assert z.read(top + "aip.gdextension") == (ADDON / "aip.gdextension").read_bytes()
        # installs as the Asset Library would (its addons/ into a project) and loads
        project = new_project(tmp_path, "from_zip")
        for name in names:
            rel = name.split("/", 1)[1]
            (project / rel).parent.mkdir(parents=True, exist_ok=True)
            (project / rel).write_bytes(z.read(name))
            (project / rel).chmod((z.getinfo(name).external_attr >> 16) & 0o777)
    (project / ".godot").mkdir()
    (project / ".godot" / "extension_list.cfg").write_text(EXTENSION_LINE + "\n")
    (project / "probe.gd").write_text(LOAD_PROBE)
    run = run_godot(project, ["--script", "res://probe.gd"])
    assert run.returncode == 0 and "CLASSES true true true" in run.stdout and "ARENA steps" in run.stdout, \
        run.stdout + run.stderr[-3000:]  # fmt: skip
    # the same inputs give the same zip
    again = tmp_path / "again"
    subprocess.run([sys.executable, str(REPO / "tools" / "package_addon.py"), "-o", str(again)], check=True,
                   capture_output=True, timeout=300)  # fmt: skip
    assert (again / path.name).read_bytes() == path.read_bytes()


# --- Godot conventions ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def api_run(tmp_path_factory) -> GodotRun:
    root = tmp_path_factory.mktemp("addon_api")
    project = make_project(root, [REPO / "tests" / "godot" / "test_addon_api.gd"])
    run = run_godot(project, ["--script", "res://test_addon_api.gd", "--", str(POLICIES)])
    print(run.stdout)
    return run


def test_godot_conventions(api_run):
    assert api_run.returncode == 0 and not api_run.fails, api_run.stdout + api_run.stderr[-4000:]
    assert len(api_run.passes) >= 25, api_run.stdout


def test_refusals_go_through_godots_error_output(api_run):
    err = api_run.stderr
    for text in ("control_mode 7 refused: expected AIPFighter.CONTROL_PASSIVE (0), CONTROL_POLICY (1), CONTROL_PUPPET (2) or CONTROL_COMMANDED (3)",
                 "substeps 0 refused", "step(-5) refused", "get_body_name(", "refused: no body",
                 "refused for fighter 'red': it was trained as blue"):  # fmt: skip
        assert text in err, f"{text!r} not in Godot's error output:\n{err[-4000:]}"


def test_no_demo_script_uses_magic_mode_numbers():
    """The demo names modes and drives by AIPFighter's constants."""
    pattern = re.compile(r"(control_mode|puppet_drive|get_active_mode\(\))\s*(==|!=|=)\s*\d")
    offenders = []
    for script in (REPO / "demo_project" / "scenes").glob("*.gd"):
        for no, line in enumerate(script.read_text().splitlines(), 1):
            if pattern.search(line) or re.search(r"const (PUPPET|POLICY|TRACKED|PASSIVE) := \d", line):
                offenders.append(f"{script.relative_to(REPO)}:{no}: {line.strip()}")
    assert not offenders, "\n".join(offenders)
