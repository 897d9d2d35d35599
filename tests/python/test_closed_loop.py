"""Closed loop, trainer against Godot: the shipped watch pair plays the same bout from the stand
keyframe in the trainer's environment (aip.closed_loop: ArenaEnv, ONNX Runtime) and in headless
Godot (tests/godot/closed_loop.gd: AIPArena + two AIPFighter); every body must agree to 1e-3 m
over 2 s, and so must the events (hits, falls). `make bench` prints the same for 10 s."""

from __future__ import annotations

from pathlib import Path

from aip import closed_loop
from godot_env import make_project, run_godot

REPO = Path(__file__).resolve().parents[2]
ARENA = REPO / "trainer" / "aip" / "assets" / "arena.xml"
POLICIES = REPO / "demo_project" / "policies"
SECONDS = 2.0


def godot_bout(tmp_path: Path, seconds: float) -> closed_loop.Bout:
    project = make_project(tmp_path, [REPO / "tests" / "godot" / "closed_loop.gd"])
    out = tmp_path / "godot_bout.txt"
    run = run_godot(project, ["--script", "res://closed_loop.gd", "--", str(POLICIES), str(ARENA), str(seconds), str(out)])
    assert run.returncode == 0 and "DONE" in run.stdout, run.stdout[-3000:] + run.stderr[-3000:]
    return closed_loop.read_bout(out)


def test_trainer_and_godot_play_the_same_bout(tmp_path):
    trainer = closed_loop.trainer_bout(POLICIES, SECONDS)
    runtime = godot_bout(tmp_path, SECONDS)
    assert len(trainer.xpos) == len(runtime.xpos) == round(SECONDS * 30), "both bouts last 2 s (no fall)"
    result = closed_loop.compare(trainer, runtime, 30.0, (SECONDS,))
    print(result)
    assert result[SECONDS] <= 1e-3, result
    assert result["first_difference"] == "none", result
    # the comparison can tell: the bodies moved far more than the tolerance
    moved = max(abs(trainer.xpos[-1] - trainer.xpos[0]).max(), 0.0)
    assert moved > 0.05, moved
