#!/usr/bin/env python3
"""The runtime measured inside Godot, and held to the trainer (`make bench`), as `name: value`:

  godot_*           the demo's scene in headless Godot (godot_plugin/bench/godot_bench.gd): TICKS
                    physics ticks with both boxers passive, then TICKS on their policies; the
                    arena's own clocks and the whole frame's time (docs/godot_runtime.md)
  godot_bare_*      the same for an arena and its two fighters alone (the addon's minimal scene)
  trainer_godot_*   the closed-loop bout of the shipped watch pair from the stand keyframe, in the
                    trainer's environment and in headless Godot (aip.closed_loop): the largest body
                    deviation after 2 s and after SECONDS, the first event that differs

    python tools/godot_bench.py [--ticks 600] [--seconds 10]
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "python"))  # the headless Godot runner of the tests

from aip import closed_loop  # noqa: E402
from godot_env import make_project, run_godot  # noqa: E402

DEMO = REPO / "demo_project"
ARENA = REPO / "trainer" / "aip" / "assets" / "arena.xml"
POLICIES = DEMO / "policies"


def demo_copy(root: Path, script: Path) -> Path:
    """A throw-away copy of the demo project (project.godot copied, the rest linked) with script."""
    project = root / "demo"
    project.mkdir(parents=True)
    shutil.copy(DEMO / "project.godot", project / "project.godot")
    for folder in ("addons", "policies", "puppet", "scenes"):
        if (DEMO / folder).exists():
            (project / folder).symlink_to(DEMO / folder, target_is_directory=True)
    (project / ".godot").mkdir()
    (project / ".godot" / "extension_list.cfg").write_text("res://addons/aip/aip.gdextension\n")
    shutil.copy(script, project / script.name)
    return project


def godot_costs(root: Path, ticks: int) -> list[str]:
    project = demo_copy(root, REPO / "godot_plugin" / "bench" / "godot_bench.gd")
    lines = []
    for extra in ([], ["bare"]):  # the demo's scene, then an arena with its fighters alone
        run = run_godot(project, ["--fixed-fps", "60", "--script", "res://godot_bench.gd", "--", str(ticks), *extra],
                        timeout_s=600)  # fmt: skip
        found = [line for line in run.stdout.splitlines() if line.startswith("godot_")]
        if run.returncode != 0 or not found:
            raise SystemExit(f"godot_bench.gd failed ({run.returncode}):\n{run.stdout[-3000:]}\n{run.stderr[-3000:]}")
        lines += found
    return lines


def closed_loop_figures(root: Path, seconds: float) -> list[str]:
    trainer = closed_loop.trainer_bout(POLICIES, seconds)
    project = make_project(root / "loop", [REPO / "tests" / "godot" / "closed_loop.gd"])
    out = root / "godot_bout.txt"
    run = run_godot(project, ["--script", "res://closed_loop.gd", "--", str(POLICIES), str(ARENA), str(seconds), str(out)])
    if run.returncode != 0:
        raise SystemExit(f"closed_loop.gd failed ({run.returncode}):\n{run.stdout[-3000:]}\n{run.stderr[-3000:]}")
    result = closed_loop.compare(trainer, closed_loop.read_bout(out), 30.0, (2.0, seconds))
    whole = f"{seconds:g}s"
    return [
        f"trainer_godot_max_dev_m_2s: {result[2.0]:.3g}",
        f"trainer_godot_max_dev_m_{whole}: {result[seconds]:.3g}",
        f"trainer_godot_compared_s: {result['steps'] / 30.0:.2f}",
        f"trainer_godot_events: {result['trainer_events']} trainer, {result['runtime_events']} godot (first: {result['first_event']})",
        f"trainer_godot_first_difference: {result['first_difference']}",
    ]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ticks", type=int, default=600, help="physics ticks per phase")
    ap.add_argument("--seconds", type=float, default=10.0, help="length of the closed-loop bout")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="aip-godot-bench-") as tmp:
        for line in godot_costs(Path(tmp), args.ticks) + closed_loop_figures(Path(tmp), args.seconds):
            print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
