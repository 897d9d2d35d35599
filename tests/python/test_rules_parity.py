"""The rules trainer and runtime both implement (docs/rules.md), proved equal on shared fixtures:
tests/python/rules_fixture.py records arena states with the trainer's answers, the core's
RulesParity.* (godot_plugin/tests/test_rules_parity.cpp) replays them. The fixtures' edge cases are
checked here too, so that a fixture which no longer holds them fails instead of passing blind."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from rules_fixture import write_rules_fixtures
from test_core_cpp import core_tests_binary

REPO = Path(__file__).resolve().parents[2]
ARENA = REPO / "trainer" / "aip" / "assets" / "arena.xml"


@pytest.fixture(scope="module")
def fixtures(tmp_path_factory):
    out = tmp_path_factory.mktemp("rules")
    return out, write_rules_fixtures(out)


def test_hit_fixture_holds_the_edge_cases(fixtures):
    _, facts = fixtures
    hits = {name: [len(h) for h in steps] for name, steps in facts["hits"].items()}
    assert hits["head_2.2_rest_again_3.0"] == [0, 1, 0, 0, 0, 0, 1]  # resting scores once, a new touch again
    assert sum(hits["head_1.9"]) == 0
    assert sum(hits["head_just_above"]) == 1 and sum(hits["head_just_below"]) == 0
    assert sum(hits["graze_3.0"]) == 0  # fast, touching, but not closing
    assert hits["slow_then_push"] == [0, 0, 0, 0, 1]  # a touch begun slowly never scores
    assert sum(hits["thigh_3.0"]) == 0 and sum(hits["forearm_3.0"]) == 0  # no target
    assert sum(hits["torso_and_chest"]) == 1  # two geoms of one body: one hit
    assert sum(hits["blue_on_red_3.0"]) == 1
    assert sum(hits["both_moving_1.5_each"]) == 1  # closing 3 m/s, neither faster than 2 alone


def test_fall_fixture_holds_the_edge_cases(fixtures):
    _, facts = fixtures
    fallen = facts["fallen"]
    assert fallen["stand"] == [False, False] and fallen["lying"] == [True, False]
    assert fallen["bounce_up"] == [False, False] and fallen["bounce_down"] == [True, False]
    for k in range(6):  # 1e-7 m either side of the margin
        assert not any(fallen[f"pose{k}_above"]) and any(fallen[f"pose{k}_below"])


def test_assist_and_puppet_fixtures_hold_the_edge_cases(fixtures):
    _, facts = fixtures
    torque = {(c.name, c.fighter): np.abs(c.numbers[1:]).max() for c in facts["assist"]}
    for f in (0, 1):
        assert torque[("free_lean_within_tipping_s1.0", f)] == 0.0
        assert torque[("free_lean_beyond_tipping_s1.0", f)] > 100.0  # the damping of a tip past the free lean
        assert torque[("free_lean_beyond_recovering_s1.0", f)] < 1e-3  # recovering is not resisted
        assert torque[("lean_15deg_still_s0.0", f)] == 0.0
        assert torque[("lean_15deg_still_s1.0", f)] > torque[("lean_15deg_still_s0.3", f)] > 1.0
    wrench = {(c.name, c.fighter): np.asarray(c.numbers) for c in facts["puppet"]}
    weight = 9.81 * 60  # the force cap is one body weight (M g, M about 70 kg)
    assert np.linalg.norm(wrench[("near_still", 0)][:3]) < weight
    assert np.linalg.norm(wrench[("far_still", 0)][:3]) > weight  # capped
    # 170 and 190 degrees about z turn the shortest way: opposite torques about z
    assert wrench[("turned_170_still", 0)][5] > 0 > wrench[("turned_190_still", 0)][5]


def test_core_replays_the_trainers_rules(fixtures):
    out, _ = fixtures
    proc = subprocess.run([str(core_tests_binary()), "--gtest_filter=RulesParity.*"], capture_output=True, text=True,
                          timeout=300, env=dict(os.environ, AIP_RULES_DIR=str(out), AIP_ARENA_XML=str(ARENA)))
    print(proc.stdout[-4000:])
    assert proc.returncode == 0, proc.stdout[-8000:] + proc.stderr[-3000:]
    assert "SKIPPED" not in proc.stdout and "[  PASSED  ] 6 tests" in proc.stdout, proc.stdout[-3000:]
