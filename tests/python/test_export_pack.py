"""A game exported as docs/addon.md's "Exporting your game" says runs from its .pck alone: the
documented install and scene, the documented preset and export commands, then the project folder
deleted and the pack started from another directory with the libraries beside the executable."""

from __future__ import annotations

import os
import re
import shutil
import subprocess

from test_addon import doc_block, godot_env, new_project, run_install_commands

from godot_env import godot_binary

TICKS = 300

# Beside the documented scene: where each boxer stands at the first tick and at the last, its mode.
PROBE = """extends Node

var ticks := 0
var start := {}

func _ready() -> void:
	process_physics_priority = 100  # after the arena's own tick

func _physics_process(_delta: float) -> void:
	var main := get_tree().current_scene
	if main == null or not main.has_node("Arena"):
		return
	ticks += 1
	var arena: AIPArena = main.get_node("Arena")
	for f in arena.get_children():
		if f is AIPFighter and ticks == 1:
			start[f.fighter] = f.get_root_position()
		elif f is AIPFighter and ticks == __TICKS__:
			var p: Vector3 = f.get_root_position()
			print("FIGHTER %s mode %d moved %.4f to %.4f %.4f %.4f" % [f.fighter, f.get_active_mode(),
				p.distance_to(start[f.fighter]), p.x, p.y, p.z])
	if ticks == __TICKS__:
		print("TIME %.4f" % arena.get_time())
		get_tree().quit(0)
""".replace("__TICKS__", str(TICKS))
LIBRARIES = ["libaip.linux.template_debug.x86_64.so", "libaip.linux.template_release.x86_64.so",
             "libmujoco.so.4.0.1", "libonnxruntime.so.1"]  # fmt: skip


def run_documented_export(project, home) -> subprocess.CompletedProcess:
    """docs/addon.md's export block, as written, with `godot` the Godot we test with."""
    script = f'godot() {{ "{godot_binary()}" "$@"; }}\nset -e\n' + doc_block(
        "# export: in your project's folder"
    )
    return subprocess.run(["bash", "-c", script], cwd=project, capture_output=True, text=True, timeout=300,
                          env=godot_env(home))  # fmt: skip


def link_or_copy(source, target):
    """The executable beside the pack: a hard link where the file system allows, else a copy."""
    try:
        os.link(source, target)
    except OSError:
        shutil.copy2(source, target)


def test_the_exported_pack_runs_from_another_directory(tmp_path):
    home = tmp_path / "home"
    project = new_project(tmp_path, "my_game")
    install = run_install_commands(project, home)
    assert install.returncode == 0, install.stderr[-3000:]
    for name in ("; res://main.tscn", "# res://main.gd"):
        (project / name.split("res://")[1]).write_text(doc_block(name))
    (project / "probe.gd").write_text(PROBE)
    text = (project / "project.godot").read_text()
    text = text.replace("[application]\n", '[application]\n\nrun/main_scene="res://main.tscn"\n')
    (project / "project.godot").write_text(text + '\n[autoload]\n\nProbe="*res://probe.gd"\n')
    (project / "export_presets.cfg").write_text(doc_block("; export_presets.cfg"))

    export = run_documented_export(project, home)
    assert export.returncode == 0, export.stdout[-3000:] + export.stderr[-3000:]
    dist = tmp_path / "dist"
    shutil.move(project / "export", dist)
    assert sorted(p.name for p in dist.iterdir()) == sorted(["my_game.pck", *LIBRARIES])
    # No library inside the pack (ONNX Runtime alone is larger): Godot loads them from beside the executable.
    assert (dist / "my_game.pck").stat().st_size < (dist / "libonnxruntime.so.1").stat().st_size
    link_or_copy(godot_binary(), dist / "my_game.x86_64")
    # Nothing but the pack holds the project now: no folder to fall back on.
    shutil.rmtree(project)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    cmd = [str(dist / "my_game.x86_64"), "--headless", "--main-pack", str(dist / "my_game.pck")]
    run = subprocess.run(
        cmd, cwd=elsewhere, capture_output=True, text=True, timeout=180, env=godot_env(home)
    )
    print(run.stdout[-3000:], run.stderr[-3000:], sep="\n")

    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert 'arena loaded: ["red", "blue"]' in run.stdout, run.stdout[-3000:] + run.stderr[-3000:]
    time = float(re.search(r"^TIME (\S+)", run.stdout, flags=re.M).group(1))
    assert abs(time - TICKS * 2 / 120) < 1e-6, (
        f"{TICKS} ticks of 2 physics steps at 120 Hz, got {time} s"
    )
    fighters = {m[0]: (int(m[1]), float(m[2]), float(m[3]), float(m[5]))
                for m in re.findall(r"^FIGHTER (\w+) mode (\d) moved (\S+) to (\S+) (\S+) (\S+)$", run.stdout, flags=re.M)}  # fmt: skip
    assert set(fighters) == {"red", "blue"}, run.stdout[-3000:]
    for name, (mode, moved, _, _) in fighters.items():
        assert mode == 1, (
            f"{name} does not run its policy (read from the pack): {run.stderr[-3000:]}"
        )
        assert moved > 0.1, f"{name}'s pelvis moved {moved} m in {TICKS} ticks"
    (_, _, rx, rz), (_, _, bx, bz) = fighters["red"], fighters["blue"]
    assert ((rx - bx) ** 2 + (rz - bz) ** 2) ** 0.5 < 1.6, (
        f"the boxers did not close in: {fighters}"
    )
    assert "ERROR" not in run.stderr and "drawn as capsules" not in run.stderr, run.stderr[-3000:]
