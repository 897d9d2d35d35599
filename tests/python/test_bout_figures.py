"""Bout figures of exported models (aip.bout_figures, trainer/bout_bench.py): the rules on a
hand-made record, and a short run of the shipped watch pair through ONNX Runtime."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from aip import bout_figures as bf

REPO = Path(__file__).resolve().parents[2]


def record(T=60, N=2) -> bf.Bouts:
    q = np.zeros((T, N, 2, 35))
    q[..., 3] = 1.0
    q[:, :, 0, 0], q[:, :, 1, 0] = -0.5, 0.5  # 1 m apart
    q[:, :, 1, 3], q[:, :, 1, 6] = 0.0, 1.0  # blue faces red
    return bf.Bouts(q, [np.zeros((N, 2, 4))] * T, np.zeros((T, N, 2), dtype=bool), np.full(N, T),
                    np.zeros((N, 2), dtype=bool), np.full((N, 2), -10**9), 30.0)  # fmt: skip


def test_knockdowns_soon_after_a_hit_taken_are_the_hits():
    b = record()
    b.fell[0, 0] = b.fell[1, 0] = True
    b.last_hit_taken[0, 0] = 55  # 4 steps before the end: the hit's knockdown
    f = bf.figures(b, fighters=(0,))
    minutes = 2 * 60 / 30 / 60
    assert np.isclose(f["knockdowns_unhit_per_min"], 1 / minutes)
    assert f["both_standing_frac"] == 0.0 and np.isclose(f["distance_median_m"], 1.0)


def test_frechet_of_a_sample_with_itself_is_zero_and_grows_with_a_shift():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(500, 3))
    assert abs(bf.frechet(a, a)) < 1e-9 and bf.frechet(a, a + 1.0) > 2.9


def test_bout_bench_runs_the_shipped_watch_pair(tmp_path):
    proc = subprocess.run([sys.executable, str(REPO / "trainer" / "bout_bench.py"), "--bouts", "2", "--seconds", "2",
                           "--tracker", str(tmp_path / "none.pt"), "--spar-commander", "policy"],
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = dict(line.split(": ", 1) for line in proc.stdout.splitlines() if ": " in line)
    for key in ("data_distance_median_m", "data_response_frac", "watch_both_standing_frac", "watch_distance_median_m",
                "watch_attack_rate_over_data", "watch_response_frac", "watch_contacts_per_min", "watch_style_over_standing"):
        value = float(lines[key].split()[0])
        # no attack within reach in a short bout: no response fraction to give
        assert key in lines and (np.isfinite(value) or "(0 attacks" in lines[key]), key
    assert "spar_ai figures skipped: no tracker" in proc.stdout
    spar_only = subprocess.run([sys.executable, str(REPO / "trainer" / "bout_bench.py"), "--bouts", "1", "--seconds", "2",
                                "--tracker", str(tmp_path / "none.pt"), "--spar-commander", "policy", "--spar-only"],
                               capture_output=True, text=True, timeout=600)  # fmt: skip
    assert spar_only.returncode == 0, spar_only.stdout + spar_only.stderr
    assert "watch_" not in spar_only.stdout and "spar_ai figures skipped" in spar_only.stdout, spar_only.stdout
