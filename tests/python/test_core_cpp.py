"""Runs the C++ core's GoogleTest executable (built by scons) with fixtures made here."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import onnxruntime as ort
import pytest
from test_clip_player import write_clip_player_fixture
from tracker_fixture import ARENA, write_tracker_fixtures

from test_godot_runtime import write_fixtures

REPO = Path(__file__).resolve().parents[2]
CLIPS = REPO / "demo_project" / "puppet" / "clips.txt"


def core_tests_binary() -> Path:
    for target in ("template_debug", "template_release"):
        exe = REPO / "build" / target / "core_tests"
        if exe.exists():
            return exe
    pytest.fail("build/<target>/core_tests missing: run scons (make build) first")


def test_core_cpp(tmp_path):
    write_fixtures(tmp_path)
    session = ort.InferenceSession(str(tmp_path / "tiny.onnx"), providers=["CPUExecutionProvider"])
    obs = np.random.default_rng(3).normal(size=(6, 4)).astype(np.float32)
    act = np.concatenate([session.run(["act"], {"obs": o[None]})[0] for o in obs])
    np.savetxt(tmp_path / "tiny_obs.txt", obs, fmt="%.9g")
    np.savetxt(tmp_path / "tiny_act.txt", act, fmt="%.9g")
    # PolicyParity.* needs an exported pair: tests/python/test_export.py runs it; TrackerParity.* an
    # exported tracker: test_core_tracker_parity.py; TrackedPartnerParity.* a trainer's tracked
    # partner: test_tracked_partner_parity.py; CommandPlayerParity.* the Python command players'
    # traces: test_command_player_parity.py; RulesParity.* the rules fixtures: test_rules_parity.py; the other tracker tests, PolicyRole.* and ClipPlayerParity.* run
    # below.
    proc = subprocess.run([str(core_tests_binary()), "--gtest_brief=0", "--gtest_filter=-PolicyParity.*:RulesParity.*:TrackerModel.*:TrackedDrive.*:ClipPlayerParity.*:TrackerParity.*:TrackedPartnerParity.*:CommandPlayerParity.*:PolicyRole.*:CommanderParity.*:CommanderModel.*:CommandedMode.*:CommandedParity.*"],
                          capture_output=True, text=True,
                          timeout=300, env=dict(os.environ, AIP_TEST_FIXTURES=str(tmp_path)))
    print(proc.stdout[-6000:])
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-3000:]
    assert "[  PASSED  ]" in proc.stdout
    assert "SKIPPED" not in proc.stdout, "a core test was skipped although fixtures were given"


def test_core_tracker(tmp_path):
    """Tracker and the tracked puppet drive on the real arena, with a zero-residual tracker."""
    if not CLIPS.exists():
        pytest.fail(f"{CLIPS} missing: run `make puppet` first")
    write_tracker_fixtures(tmp_path, ARENA)
    proc = subprocess.run([str(core_tests_binary()), "--gtest_filter=TrackerModel.*:TrackedDrive.*"], capture_output=True, text=True,
                          timeout=300, env=dict(os.environ, AIP_TRACKER_DIR=str(tmp_path), AIP_ARENA_XML=str(ARENA),
                                                AIP_PUPPET_CLIPS=str(CLIPS)))
    print(proc.stdout[-6000:])
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-3000:]
    assert "SKIPPED" not in proc.stdout and "[  PASSED  ] 7 tests" in proc.stdout, proc.stdout[-3000:]


def test_core_policy_role(tmp_path):
    """A policy trained as red (aip/fighter) is refused for blue, with the reason."""
    write_tracker_fixtures(tmp_path, ARENA)
    proc = subprocess.run([str(core_tests_binary()), "--gtest_filter=PolicyRole.*"], capture_output=True, text=True,
                          timeout=120, env=dict(os.environ, AIP_TRACKER_DIR=str(tmp_path), AIP_ARENA_XML=str(ARENA)))
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-3000:]
    assert "SKIPPED" not in proc.stdout and "[  PASSED  ] 1 test" in proc.stdout, proc.stdout[-3000:]


def test_core_clip_player_parity(tmp_path):
    """aip::Puppet replays the Python clip player's script (tests/python/test_clip_player.py) pose for pose."""
    write_clip_player_fixture(tmp_path)
    proc = subprocess.run([str(core_tests_binary()), "--gtest_filter=ClipPlayerParity.*"], capture_output=True, text=True,
                          timeout=300, env=dict(os.environ, AIP_CLIP_PLAYER_DIR=str(tmp_path), AIP_PUPPET_CLIPS=str(CLIPS)))
    print(proc.stdout[-3000:])
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-3000:]
    assert "SKIPPED" not in proc.stdout and "[  PASSED  ] 1 test" in proc.stdout, proc.stdout[-3000:]


def test_spar_bench_tracked_drive(tmp_path):
    """spar_bench --tracker prints the tracked figures (a short run with the zero-residual tracker and
    a script file), and refuses a fighter policy as the tracker."""
    if not CLIPS.exists():
        pytest.fail(f"{CLIPS} missing: run `make puppet` first")
    write_tracker_fixtures(tmp_path, ARENA)
    script = tmp_path / "script.txt"
    script.write_text("# a step and two punches\nstep_forward 0.5 0.7\njab 0 0.5\ncross 0 0.8  # tapped\n")
    bench = core_tests_binary().parent / "spar_bench"
    policies = REPO / "demo_project" / "policies"
    args = [str(bench), str(ARENA), str(policies), str(CLIPS), "3", "1", "--script", str(script)]
    proc = subprocess.run([*args, "--tracker", str(tmp_path / "tracker_zero.onnx")], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    figures = dict(line.split(": ", 1) for line in proc.stdout.splitlines() if ": " in line)
    assert figures["player_script"].endswith("(3 entries)")
    for key in ("tracked_blue_knockdowns_per_min", "tracked_puppet_lag_cm", "tracked_player_falls_per_min"):
        assert key in figures, proc.stdout
    latency = float(figures["tracked_player_punch_latency_ms"].split()[0])
    assert 0 < latency <= 100, figures["tracked_player_punch_latency_ms"]
    # a step's input to a foot moving: measured in the same lockstep copies, within its 0.5 s window
    step = float(figures["tracked_player_step_latency_ms"].split()[0])
    assert 0 < step <= 500 and "of 4 commands" in figures["tracked_player_step_latency_ms"], figures
    refused = subprocess.run([*args, "--tracker", str(policies / "red.onnx")], capture_output=True, text=True, timeout=60)
    assert refused.returncode == 1 and "is a fighter policy" in refused.stderr, refused.stderr
