"""AIPFighter.tracker_path and the tracked puppet drive in headless Godot (tests/godot/test_tracker.gd)."""

from __future__ import annotations

from pathlib import Path

import pytest
from tracker_fixture import ARENA, write_tracker_fixtures

from godot_env import make_project, run_godot

REPO = Path(__file__).resolve().parents[2]
CLIPS = REPO / "demo_project" / "puppet" / "clips.txt"


def test_godot_tracker_path_and_refusals(tmp_path):
    if not CLIPS.exists():
        pytest.fail(f"{CLIPS} missing: run `make puppet` first")
    fixtures = tmp_path / "fixtures"
    write_tracker_fixtures(fixtures, ARENA)
    project = make_project(tmp_path, [REPO / "tests" / "godot" / "test_tracker.gd"])
    run = run_godot(project, ["--script", "res://test_tracker.gd", "--", str(fixtures), str(ARENA), str(CLIPS)])
    print(run.stdout)
    assert run.returncode == 0 and not run.fails, run.stdout + run.stderr[-4000:]
    assert len(run.passes) == 8, run.stdout
    assert "AIPFighter 'red'" in run.stderr, "refusals must go through Godot's error output"
