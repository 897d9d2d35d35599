"""Runs the C++ core's GoogleTest executable (built by scons) with fixtures made here."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import onnxruntime as ort
import pytest

from test_godot_runtime import write_fixtures

REPO = Path(__file__).resolve().parents[2]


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
    # PolicyParity.* needs an exported pair: tests/python/test_export.py runs it.
    proc = subprocess.run([str(core_tests_binary()), "--gtest_brief=0", "--gtest_filter=-PolicyParity.*"], capture_output=True, text=True,
                          timeout=300, env=dict(os.environ, AIP_TEST_FIXTURES=str(tmp_path)))
    print(proc.stdout[-6000:])
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-3000:]
    assert "[  PASSED  ]" in proc.stdout
    assert "SKIPPED" not in proc.stdout, "a core test was skipped although fixtures were given"
