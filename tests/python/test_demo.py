"""The demo scene (demo_project/scenes/main.tscn) in headless Godot and under Xvfb.

Each test runs a copy of the demo project (project.godot copied for its input map; addons,
policies, puppet clips and scenes linked) with a GDScript driver from tests/godot/.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from godot_env import GodotRun, godot_binary, run_godot

REPO = Path(__file__).resolve().parents[2]
DEMO = REPO / "demo_project"
GODOT_TESTS = REPO / "tests" / "godot"
CLIPS = DEMO / "puppet" / "clips.txt"


def demo_project(root: Path, scripts: list[str]) -> Path:
    """A throw-away copy of the demo project holding the given test scripts."""
    if not list((DEMO / "addons" / "aip" / "bin").glob("libaip.linux.*.so")):
        raise RuntimeError("no built extension in demo_project/addons/aip/bin: run `make build` first")
    project = root / "project"
    project.mkdir(parents=True)
    shutil.copy(DEMO / "project.godot", project / "project.godot")
    for folder in ("addons", "policies", "puppet", "scenes"):
        if (DEMO / folder).exists():
            (project / folder).symlink_to(DEMO / folder, target_is_directory=True)
    (project / ".godot").mkdir()
    (project / ".godot" / "extension_list.cfg").write_text("res://addons/aip/aip.gdextension\n")
    for name in ["demo_test.gd", *scripts]:  # the tests' shared base, then the tests
        shutil.copy(GODOT_TESTS / name, project / name)
    return project


def errors_in(run: GodotRun) -> list[str]:
    return [line for line in (run.stdout + run.stderr).splitlines() if "SCRIPT ERROR" in line or "ERROR:" in line]


def assert_clean(run: GodotRun) -> None:
    detail = f"\n{run.stdout[-4000:]}\n{run.stderr[-4000:]}"
    assert run.returncode == 0, f"Godot exited {run.returncode}{detail}"
    assert not run.fails, "\n".join(run.fails) + detail
    assert not errors_in(run), "\n".join(errors_in(run)) + detail


def assert_passed(run: GodotRun, *checks: str) -> None:
    """Each check printed a PASS line."""
    for check in checks:
        assert any(line.startswith("PASS " + check) for line in run.passes), \
            f"no PASS line for {check!r}\n{run.stdout}\n{run.stderr[-3000:]}"


def run_test_script(root: Path, script: str, timeout_s: float = 90, demo_args: tuple[str, ...] = ()) -> GodotRun:
    """Run tests/godot/<script> in a fresh copy of the demo project (60 Hz fixed frames), the
    demo's own options demo_args after `--`."""
    project = demo_project(root, [script])
    extra = ["--", *demo_args] if demo_args else []
    run = run_godot(project, ["--fixed-fps", "60", "--script", f"res://{script}", *extra], timeout_s=timeout_s)
    print(run.stdout)
    return run


def require_puppet_clips() -> None:
    """Spar mode needs the puppet clips (`make puppet`); CI must have them, elsewhere skip."""
    if not CLIPS.exists():
        message = f"{CLIPS} missing: run `make data` and `.venv/bin/python -m aip.motion puppet -o {CLIPS.relative_to(REPO)}`"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)


# --- watch mode ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def watch_run(tmp_path_factory) -> GodotRun:
    # the PD-target pair (the default watch pair is the commanded one: test_watch_defaults_to_the_commanded_pair)
    return run_test_script(tmp_path_factory.mktemp("demo_watch"), "test_demo_watch.gd", demo_args=("--watch-pair=policy",))


def test_watch_mode_runs_600_frames_without_errors(watch_run):
    assert_clean(watch_run)
    for check in ("watch mode ran 600 physics frames", "both", "every knockdown is followed by a reset",
                  "watch mode: red on the watch pair's policy"):
        if check == "both":
            assert sum(line.startswith("PASS ") and "runs its shipped policy" in line for line in watch_run.passes) == 2
        else:
            assert_passed(watch_run, check)


def test_watch_mode_reports_standing_time(watch_run):
    # The scene must keep going and reset its bouts after every knockdown.
    stand = [line for line in watch_run.stdout.splitlines() if line.startswith("STAND ")]
    assert stand, watch_run.stdout
    fields = dict(item.split("=", 1) for item in re.findall(r"\w+=(?:\[[^\]]*\]|\{[^}]*\}|\S+)", stand[0]))
    falls, bouts = int(fields["falls"]), int(fields["bouts"])
    print(f"both boxers stood at most {fields['longest_s']} s; {falls} falls, {bouts} bouts in 10 s")
    assert falls == 0 or bouts >= 2, "a knockdown must reset the bout"
    # The shipped policies' evaluation from the demo's start (the stand keyframe, the state every
    # bout starts from): when no evaluated copy fell within its episode, none may fall here.
    report = json.loads((DEMO / "policies" / "evaluation.json").read_text())
    start = report["policy"]["demo_start"]
    if start["fall_frac"] == 0.0 and start["episode_s"] >= 10.0:
        assert falls == 0, (f"the shipped policies stood {start['episode_s']} s from the demo's start in "
                            f"evaluation, but fell in the 10 s watch test:\n{watch_run.stdout}")


def test_reset_and_pause_actions(watch_run):
    assert_passed(watch_run, "the reset_bout action resets the bout", "each bout starts with its own joint-velocity noise",
                  "the pause action stops the simulation",
                  "pausing again resumes it")


# --- spar mode -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def spar_run(tmp_path_factory) -> GodotRun:
    require_puppet_clips()
    # the spar policy with its balance help against the physical puppet (the default spar AI is
    # the commanded one: test_spar_defaults_to_the_commanded_ai)
    return run_test_script(tmp_path_factory.mktemp("demo_spar"), "test_demo_spar.gd", demo_args=("--spar-ai=policy",))


def test_spar_mode_runs_without_errors(spar_run):
    assert_clean(spar_run)


@pytest.mark.parametrize("check", [
    "blue is a puppet in spar mode, red keeps its policy",
    "a standing puppet stays where it is",
    "move_forward (W key event) steps the puppet towards its facing",
    "move_left steps the puppet to its left",
    "the jab key plays the jab",
    "turn_left turns the puppet left",
    "the bout is deterministic (two standing runs agree)",
    "the red AI moves differently when the puppet steps",
    "the red AI has its balance help in spar mode, the puppet none",
    "the B key turns the AI's balance help off",
    "spar mode: red on the spar policy",
])
def test_spar_check_passed(spar_run, check):
    assert_passed(spar_run, check)


def test_autoplay_plays_every_move_of_its_script(tmp_path):
    require_puppet_clips()
    run = run_test_script(tmp_path, "test_demo_autoplay.gd", timeout_s=120, demo_args=("--spar-ai=policy",))
    assert_clean(run)
    assert_passed(run, "autoplay drives the blue puppet in spar mode", "the puppet played every move of the script",
                  "the puppet moved about the ring", "a key of the player's stops the autoplay",
                  "a scored hit flashes on the struck body", "the flash fades out",
                  "the thud and the bell are synthesised", "the bell rang at the start of the round",
                  "a scored hit plays a thud")


def test_watch_defaults_to_the_commanded_pair(tmp_path):
    """With no --watch-pair the watch pair is the shipped commanded pair (policies/commanded/: both
    commanders and their tracker), their clip players changing commands (tests/godot/test_demo_commanded.gd)."""
    require_puppet_clips()
    shipped = REPO / "demo_project" / "policies" / "commanded"
    if not all((shipped / f).is_file() for f in ("red_commander.onnx", "blue_commander.onnx", "tracker.onnx")):
        pytest.fail(f"{shipped}: no commanded pair shipped (make ship-commanded)")
    run = run_test_script(tmp_path, "test_demo_commanded.gd", timeout_s=120, demo_args=("--spar-ai=policy",))
    assert_clean(run)
    assert_passed(run, "watch: red is commanded", "watch: blue is commanded", "watch: red's clip player changed commands",
                  "watch: blue's clip player changed commands")


def test_spar_defaults_to_the_commanded_ai(tmp_path):
    """With no options spar mode's red is the shipped commanded spar AI
    (policies/commanded/red_commander.onnx and its tracker, no help) and the player's boxer is on
    the tracked drive with the AI's tracker (tests/godot/test_demo_spar_commanded.gd)."""
    require_puppet_clips()
    shipped = REPO / "demo_project" / "policies" / "commanded"
    if not (shipped / "red_commander.onnx").is_file() or not (shipped / "tracker.onnx").is_file():
        pytest.fail(f"{shipped}: no commanded spar AI shipped (make ship-commanded)")
    run = run_test_script(tmp_path, "test_demo_spar_commanded.gd", timeout_s=120, demo_args=("--watch-pair=policy",))
    assert_clean(run)
    assert len(run.passes) == 16, run.stdout
    assert_passed(run, "spar: red is commanded", "spar: blue is the player's puppet on the tracked drive",
                  "spar: the player's boxer follows the AI's tracker", "spar: no balance help for the commanded red")


# --- a picture under Xvfb --------------------------------------------------------------------


def test_screenshot_shows_both_boxers(tmp_path):
    if not shutil.which("Xvfb"):
        message = "Xvfb missing: run tools/setup.sh --pictures"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    import matplotlib.image

    project = demo_project(tmp_path, [])
    home = tmp_path / "home"
    home.mkdir()
    shot = tmp_path / "shot.png"
    display = next(n for n in range(90, 80, -1) if not Path(f"/tmp/.X{n}-lock").exists())
    xvfb = subprocess.Popen(["Xvfb", f":{display}", "-screen", "0", "1280x720x24", "+extension", "GLX", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(1.0)
        env = dict(os.environ, DISPLAY=f":{display}", HOME=str(home), XDG_CONFIG_HOME=str(home / ".config"),
                   XDG_DATA_HOME=str(home / ".local/share"), XDG_CACHE_HOME=str(home / ".cache"))
        cmd = [str(godot_binary()), "--path", str(project), "--rendering-driver", "opengl3", "--audio-driver", "Dummy",
               "--fixed-fps", "30", "--quit-after", "50", "--",
               "--mode=watch", f"--screenshot={shot}", "--screenshot-frame=40"]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env)
    finally:
        xvfb.terminate()
        xvfb.wait(timeout=10)
    run = GodotRun(proc.returncode, proc.stdout, proc.stderr)
    assert_clean(run)
    assert shot.exists(), f"no screenshot written\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"

    rgb = matplotlib.image.imread(str(shot))[..., :3].astype(np.float64)  # floats in [0, 1]
    assert rgb.shape[:2] == (720, 1280), rgb.shape
    assert rgb.std() > 0.05, f"the picture is nearly uniform (std {rgb.std():.3f})"
    # The scene prints where each boxer's bodies are in the picture; its gloves and trunks must
    # show there in its colour (the HUD's red and blue names and the corner pads lie elsewhere).
    boxes = {m[0]: [int(v) for v in m[1:]] for m in re.findall(r"screenshot-boxer (\w+) (-?\d+) (-?\d+) (-?\d+) (-?\d+)", proc.stdout)}
    assert set(boxes) == {"red", "blue"}, proc.stdout[-2000:]
    found = {}
    for name, (x0, y0, x1, y1) in boxes.items():
        crop = rgb[max(0, y0 - 12):y1 + 12, max(0, x0 - 12):x1 + 12]
        assert crop.size, f"{name} is outside the picture: {boxes[name]}"
        r, g, b = crop[..., 0], crop[..., 1], crop[..., 2]
        if name == "red":
            found[name] = int(((r > 0.3) & (r > 1.8 * g) & (r > 1.8 * b)).sum())
        else:
            found[name] = int(((b > 0.3) & (b > 1.6 * r) & (b > 1.2 * g)).sum())
    print(f"screenshot {shot}: std {rgb.std():.3f}, boxers at {boxes}, own-colour pixels {found}")
    for name, count in found.items():
        assert count > 150, f"the {name} boxer's colour is missing where it stands ({count} pixels in {boxes[name]})"


# --- the editor ------------------------------------------------------------------------------


def test_editor_opens_the_project_and_main_scene(tmp_path):
    """What a person does first: open demo_project/ in the Godot editor. The extension loads in
    the editor, main.tscn (with its AIPArena and AIPFighter nodes) opens, nothing is reported."""
    project = demo_project(tmp_path, [])
    run = run_godot(project, ["--editor", "res://scenes/main.tscn", "--quit-after", "600"],
                    timeout_s=150)
    assert_clean(run)
    opened = list((project / ".godot" / "editor").glob("main.tscn-folding-*.cfg"))
    assert opened, f"the editor did not open scenes/main.tscn\n{run.stdout[-3000:]}"
