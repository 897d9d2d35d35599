"""Closed loop, trainer against runtime: the trainer's tracked partner (aip.tracked_partner) and
the C++ core's tracked drive play the demo's script from the stand keyframe with the same tracker
(torch in the trainer, its ONNX export in C++); the body positions must agree
(tests/python/tracked_partner_fixture.py, godot_plugin/tests/test_tracked_partner_parity.cpp)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from test_core_cpp import core_tests_binary
from tracked_partner_fixture import write_tracked_partner_fixture

from aip.config import load_config
from aip.tracker.agent import TrackerAgent

REPO = Path(__file__).resolve().parents[2]
ARENA = REPO / "trainer" / "aip" / "assets" / "arena.xml"
CLIPS = REPO / "demo_project" / "puppet" / "clips.txt"


def test_tracked_partner_closed_loop_parity(tmp_path):
    if not CLIPS.exists():
        pytest.fail(f"{CLIPS} missing: run `make puppet` first")
    cfg = load_config(None, ["run.kind=tracker", "env.num_envs=2", "env.data_source=synthetic",
                             "ppo.actor_hidden=[32]", "ppo.critic_hidden=[32]"])  # fmt: skip
    policy = tmp_path / "policy.pt"
    torch.save(TrackerAgent(cfg).policy_payload(), policy)
    subprocess.run([sys.executable, str(REPO / "export" / "export_onnx.py"), str(policy), "-o", str(tmp_path)],
                   check=True, capture_output=True, timeout=300)  # fmt: skip
    fixture = write_tracked_partner_fixture(tmp_path, policy, CLIPS)
    steps = int(fixture.read_text().split()[2])
    assert steps >= 20, f"the tracked partner fell after {steps} policy steps: too short a comparison"
    proc = subprocess.run([str(core_tests_binary()), "--gtest_filter=TrackedPartnerParity.*"], capture_output=True,
                          text=True, timeout=300,
                          env=dict(os.environ, AIP_TRACKED_PARTNER_DIR=str(tmp_path), AIP_ARENA_XML=str(ARENA),
                                   AIP_PUPPET_CLIPS=str(CLIPS)))  # fmt: skip
    print(proc.stdout[-3000:])
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-3000:]
    assert "SKIPPED" not in proc.stdout and "[  PASSED  ] 1 test" in proc.stdout, proc.stdout[-3000:]
