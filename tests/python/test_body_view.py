"""AIPArena's body view in headless Godot: the skinned boxers follow MuJoCo, the capsules still work."""

from __future__ import annotations

from pathlib import Path

import pytest

from godot_env import make_project, run_godot

GODOT_TESTS = Path(__file__).resolve().parent.parent / "godot"


@pytest.fixture(scope="module")
def godot_run(tmp_path_factory):
    project = make_project(tmp_path_factory.mktemp("body_view"), [GODOT_TESTS / "test_body_view.gd"])
    run = run_godot(project, ["--script", "res://test_body_view.gd"])
    print(run.stdout)
    return run


def test_body_view_passes(godot_run):
    assert godot_run.returncode == 0, f"Godot exited {godot_run.returncode}\n{godot_run.stdout}\n{godot_run.stderr[-4000:]}"
    assert not godot_run.fails, "\n".join(godot_run.fails)
    assert len(godot_run.passes) >= 14, godot_run.stdout


def test_missing_mesh_is_reported(godot_run):
    assert "no_such_body.bin: cannot be read" in godot_run.stderr and "drawn as capsules" in godot_run.stderr, \
        godot_run.stderr[-3000:]
