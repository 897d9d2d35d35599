"""tools/godot_bouts.py: the demo's bouts recorded in headless Godot (godot_plugin/bench/godot_bouts.gd)
and measured by the bench's rules; its recording cut into bouts as the bench's bouts end."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))

import godot_bouts  # noqa: E402


def q(tick: int, phase: int, x: float) -> str:
    pose = [x, 0.0, 0.9, 1.0, 0.0, 0.0, 0.0] + [0.0] * 28
    other = [x + 1.5, 0.0, 0.9, 0.0, 0.0, 0.0, 1.0] + [0.0] * 28
    return " ".join(["q", str(tick), str(phase), *(f"{v:g}" for v in pose + other)])


def test_a_recording_is_cut_into_bouts_as_the_bench_cuts_them():
    lines = ["aip-godot-bouts 1 spar 2", q(2, 0, 0.0),  # before the first reset: not a bout
             "reset 3", q(4, 0, 0.0), q(6, 0, 0.1), "hit 7 blue", q(8, 0, 0.2), q(10, 0, 0.3), "fell 11 red",
             q(12, 0, 0.3),  # the count after a fall: not part of the bout
             "reset 13", q(14, 0, 0.0), q(16, 0, 0.0), q(18, 0, 0.0), q(20, 2, 0.0), q(22, 0, 0.0),  # a break ends it
             "reset 23", q(24, 0, 0.0)]  # too short to measure
    bouts, per_step = godot_bouts.parse("\n".join(lines), "rec.txt")
    assert per_step == 2 and len(bouts) == 2
    first, second = bouts
    assert len(first["qpos"]) == 4 and first["fell"] == [True, False]
    assert first["hits"][1] == [False, True] and first["last_hit"] == [1, -1], "blue's hit, taken by red at step 1"
    assert len(second["qpos"]) == 3 and second["fell"] == [False, False]
    b = godot_bouts.as_bouts(bouts)
    assert b.qpos.shape == (4, 2, 2, 35) and b.length.tolist() == [4, 3] and b.fell[:, 0].tolist() == [True, False]
    with pytest.raises(SystemExit, match="rec.txt:1: expected 'aip-godot-bouts 1"):
        godot_bouts.parse("nonsense\n", "rec.txt")


def test_the_demo_in_godot_gives_the_spar_figures():
    """20 s of the demo's spar mode under its autoplay: the figures are printed, finite."""
    proc = subprocess.run([sys.executable, str(REPO / "tools" / "godot_bouts.py"), "--seconds", "20", "--bench-bouts", "0"],
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    lines = dict(line.split(": ", 1) for line in proc.stdout.splitlines() if ": " in line)
    for key in ("knockdowns_unhit_per_min", "attack_rate_over_data", "hits_per_min"):
        value = float(lines["godot_spar_ai_" + key].split()[0])
        assert math.isfinite(value) and value >= 0, (key, lines)
    assert "s of fight" in lines["godot_spar_ai_knockdowns_unhit_per_min"]
