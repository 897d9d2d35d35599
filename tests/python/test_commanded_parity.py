"""Commanded fighters, exporter and trainer against runtime: a smoke commander pair (decisive
logits, tests/python/commanded_fixture.py) exported by export_onnx.py; the C++ core reproduces its
logits (CommanderParity), refuses the wrong kinds and missing parts (CommanderModel, CommandedMode),
and plays the trainer's closed loop of two commanded fighters on the shipped tracker with the same
actions and state (CommandedParity, godot_plugin/tests/test_commanded_parity.cpp). The demo and
spar_bench run it as watch pair (--watch-pair, --commanders) and red as spar AI (--spar-ai,
--spar-commander)."""

from __future__ import annotations

import math
import os
import subprocess
from pathlib import Path

import onnx
import pytest
from commanded_fixture import export_commander_pair, write_commanded_fixture
from test_core_cpp import core_tests_binary

from godot_env import make_project, run_godot

REPO = Path(__file__).resolve().parents[2]
ARENA = REPO / "trainer" / "aip" / "assets" / "arena.xml"
CLIPS = REPO / "demo_project" / "puppet" / "clips.txt"
TRACKER = REPO / "demo_project" / "policies" / "tracker.onnx"
FIGHTER = REPO / "demo_project" / "policies" / "red.onnx"


@pytest.fixture(scope="module")
def exported(tmp_path_factory) -> Path:
    if not CLIPS.exists():
        pytest.fail(f"{CLIPS} missing: run `make puppet` first")
    out = tmp_path_factory.mktemp("commander")
    proc = export_commander_pair(out, CLIPS, 16)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    print(proc.stdout)
    return out


def test_export_writes_a_commander_per_fighter(exported):
    for fighter in ("red", "blue"):
        model = onnx.load(str(exported / f"{fighter}_commander.onnx"))
        meta = {p.key: p.value for p in model.metadata_props}
        assert meta["aip/kind"] == "commander" and meta["aip/fighter"] == fighter
        commands = meta["aip/commands"].split()
        assert commands[0] == "keep" and "jab" in commands and meta["aip/decision_steps"] == "2"
        assert meta["aip/commit_moves"] == "0"  # the smoke config decides at every decision step
        assert len(meta["aip/tracker_sha256"]) == 64 and meta["aip/tracker_run_id"]
        tracker = {p.key: p.value for p in onnx.load(str(TRACKER)).metadata_props}
        assert (meta["aip/tracker_run_id"], meta["aip/tracker_iteration"]) == (tracker["aip/run_id"], tracker["aip/iteration"])
        assert [o.name for o in model.graph.output] == ["logits"]
        dims = [d.dim_value for d in model.graph.output[0].type.tensor_type.shape.dim]
        assert dims == [1, len(commands)]
    assert (exported / "parity" / "commander_states.txt").is_file()


def test_core_commander_and_commanded_closed_loop_parity(exported):
    fixture = write_commanded_fixture(exported, exported / "policy.pt", CLIPS)
    steps = int(fixture.read_text().split()[2])
    assert steps >= 30, f"a commanded fighter fell after {steps} policy steps: too short a comparison"
    proc = subprocess.run([str(core_tests_binary()), "--gtest_filter=CommanderParity.*:CommanderModel.ReadsItsCommandsAndRefusesTheOtherKinds:CommandedMode.*:CommandedParity.*"],
                          capture_output=True, text=True, timeout=300,
                          env=dict(os.environ, AIP_COMMANDER_DIR=str(exported), AIP_COMMANDED_DIR=str(exported),
                                   AIP_ARENA_XML=str(ARENA), AIP_PUPPET_CLIPS=str(CLIPS), AIP_TRACKER_ONNX=str(TRACKER),
                                   AIP_FIGHTER_ONNX=str(FIGHTER)))  # fmt: skip
    print(proc.stdout[-4000:])
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-3000:]
    assert "SKIPPED" not in proc.stdout and "[  PASSED  ] 4 tests" in proc.stdout, proc.stdout[-3000:]


def test_core_commits_to_moves_as_the_trainer(tmp_path):
    """env.commit_moves (aip/commit_moves "1"): a commander decides only while its clip player
    plays the guard; the core skips the same decision steps as the trainer and plays the same
    closed loop (CommandedParity counts the core's decisions step by step)."""
    proc = export_commander_pair(tmp_path, CLIPS, 16, commit_moves=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    meta = {p.key: p.value for p in onnx.load(str(tmp_path / "red_commander.onnx")).metadata_props}
    assert meta["aip/commit_moves"] == "1"
    fixture = write_commanded_fixture(tmp_path, tmp_path / "policy.pt", CLIPS, commit_moves=True)
    lines = fixture.read_text().splitlines()
    every, fighters = int(lines[0].split()[5]), int(lines[0].split()[6])
    rows = [[int(a) for a in line.split()[:fighters]] for line in lines[1:]]
    assert len(rows) >= 30, f"a commanded fighter fell after {len(rows)} policy steps: too short a comparison"
    skipped = sum(a < 0 for k, row in enumerate(rows) if k % every == 0 for a in row)
    moves = sum(a > 0 for row in rows for a in row)
    assert skipped > 0 and moves > 0, f"{skipped} decision steps skipped in a move, {moves} commands: the rule is not exercised"
    bad = onnx.load(str(tmp_path / "red_commander.onnx"))
    next(p for p in bad.metadata_props if p.key == "aip/commit_moves").value = "yes"
    onnx.save(bad, str(tmp_path / "bad_commit.onnx"))
    proc = subprocess.run([str(core_tests_binary()), "--gtest_filter=CommandedParity.*:CommanderModel.RefusesAnUnknownCommitMoves"],
                          capture_output=True, text=True, timeout=300,
                          env=dict(os.environ, AIP_COMMANDED_DIR=str(tmp_path), AIP_ARENA_XML=str(ARENA),
                                   AIP_PUPPET_CLIPS=str(CLIPS), AIP_TRACKER_ONNX=str(TRACKER),
                                   AIP_BAD_COMMIT_ONNX=str(tmp_path / "bad_commit.onnx")))  # fmt: skip
    print(proc.stdout[-2000:])
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert "SKIPPED" not in proc.stdout and "[  PASSED  ] 2 tests" in proc.stdout, proc.stdout[-3000:]


def test_godot_commanded_fighters(exported, tmp_path):
    """Two commanded AIPFighters in headless Godot change their commands over 300 ticks
    (tests/godot/test_commanded.gd); the wrong models and missing parts are refused."""
    project = make_project(tmp_path, [REPO / "tests" / "godot" / "test_commanded.gd"])
    run = run_godot(project, ["--script", "res://test_commanded.gd", "--", str(exported), str(ARENA), str(CLIPS), str(TRACKER)])
    print(run.stdout)
    assert run.returncode == 0 and not run.fails, run.stdout + run.stderr[-4000:]
    assert len(run.passes) == 11, run.stdout


def test_demo_watches_a_commanded_pair(exported, tmp_path):
    """The demo's --watch-pair=DIR (tests/godot/test_demo_commanded.gd): both boxers on the
    smoke commanders and the tracker in watch mode, changing commands; spar mode puts red on
    its policy and blue on the puppet; watch again restores the pair."""
    from test_demo import assert_clean, demo_project

    pair = tmp_path / "pair"
    pair.mkdir()
    for name in ("red_commander.onnx", "blue_commander.onnx"):
        (pair / name).symlink_to(exported / name)
    (pair / "tracker.onnx").symlink_to(TRACKER)
    project = demo_project(tmp_path, ["test_demo_commanded.gd"])
    run = run_godot(project, ["--fixed-fps", "60", "--script", "res://test_demo_commanded.gd", "--", f"--watch-pair={pair}",
                              "--spar-ai=policy"])
    print(run.stdout)
    assert_clean(run)
    assert len(run.passes) == 11, run.stdout


def spar_ai_folder(exported: Path, root: Path) -> Path:
    """The smoke red commander with the shipped tracker beside it (the folder --spar-ai reads)."""
    folder = root / "spar_ai"
    folder.mkdir()
    (folder / "red_commander.onnx").symlink_to(exported / "red_commander.onnx")
    (folder / "tracker.onnx").symlink_to(TRACKER)
    return folder


def test_demo_spars_a_commanded_ai(exported, tmp_path):
    """The demo's --spar-ai=PATH (tests/godot/test_demo_spar_commanded.gd): spar mode's red on the
    smoke commander and the tracker beside it, no help, changing commands, against blue on the
    tracked drive; watch mode restores red's policy; missing files fall back to the policy."""
    from test_demo import assert_clean, demo_project

    commander = spar_ai_folder(exported, tmp_path) / "red_commander.onnx"
    project = demo_project(tmp_path, ["test_demo_spar_commanded.gd"])
    run = run_godot(project, ["--fixed-fps", "60", "--script", "res://test_demo_spar_commanded.gd", "--",
                              f"--spar-ai={commander}", "--player-drive=tracked", "--watch-pair=policy"])  # fmt: skip
    print(run.stdout)
    assert_clean(run)
    assert len(run.passes) == 16, run.stdout


def test_spar_bench_commanded_spar(exported, tmp_path):
    """spar_bench --spar-commander: red commanded by the smoke commander against the tracked player
    under each player prints finite figures with commands issued; without --tracker it is refused."""
    bench = core_tests_binary().parent / "spar_bench"
    args = [str(bench), str(ARENA), str(REPO / "demo_project" / "policies"), str(CLIPS), "4", "1",
            "--spar-commander", str(exported / "red_commander.onnx")]  # fmt: skip
    proc = subprocess.run([*args, "--tracker", str(TRACKER)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    figures = dict(line.split(": ", 1) for line in proc.stdout.splitlines() if ": " in line)
    keys = ("red_knockdowns_per_min", "red_knockdowns_unhit_per_min", "blue_knockdowns_per_min", "red_hits_per_min",
            "blue_hits_per_min", "mean_distance_m", "red_commands_per_min")  # fmt: skip
    for player in ("script", "random", "pressing"):
        values = {k: float(figures[f"commanded_spar_{player}_{k}"]) for k in keys}
        assert all(math.isfinite(v) and v >= 0 for v in values.values()), (player, values)
        assert values["red_commands_per_min"] > 0, (player, values)
        assert values["red_knockdowns_unhit_per_min"] <= values["red_knockdowns_per_min"], (player, values)
        assert 0.3 < values["mean_distance_m"] < 10, (player, values)
    refused = subprocess.run(args, capture_output=True, text=True, timeout=60)
    assert refused.returncode == 2 and "--spar-commander" in refused.stderr and "needs --tracker" in refused.stderr, refused.stderr
    blue = subprocess.run([*args[:-1], str(exported / "blue_commander.onnx"), "--tracker", str(TRACKER)],
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert blue.returncode == 1 and "trained as blue" in blue.stderr, blue.stderr
