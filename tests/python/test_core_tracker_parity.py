"""The C++ core's Tracker against the tracker exporter: a smoke-trained tracker exported by
export/export_onnx.py, its parity fixtures replayed by the core tests (TrackerParity.*)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from test_core_cpp import core_tests_binary
from tracker_fixture import ARENA

REPO = Path(__file__).resolve().parents[2]


def test_core_tracker_parity_with_the_exporter(tmp_path):
    runs = tmp_path / "runs"
    subprocess.run([sys.executable, str(REPO / "trainer/train.py"), "--config", str(REPO / "trainer/configs/smoke_tracker.toml"),
                    "--set", "run.iterations=2", "--set", "run.checkpoint_every_iters=2", "--set", "env.data_source=synthetic",
                    "--set", f"run.runs_dir={runs}", "--set", "run.progress_bar=false"],
                   check=True, capture_output=True, timeout=600)  # fmt: skip
    out = tmp_path / "export"
    export = subprocess.run([sys.executable, str(REPO / "export/export_onnx.py"), str(next(runs.glob("*/checkpoint.pt"))), "-o", str(out)],
                            capture_output=True, text=True, timeout=600)  # fmt: skip
    assert export.returncode == 0, export.stdout + export.stderr
    proc = subprocess.run([str(core_tests_binary()), "--gtest_filter=TrackerParity.*"], capture_output=True, text=True, timeout=300,
                          env=dict(os.environ, AIP_TRACKER_EXPORT_DIR=str(out), AIP_ARENA_XML=str(ARENA)))
    print(proc.stdout[-3000:])
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-2000:]
    assert "SKIPPED" not in proc.stdout and "[  PASSED  ] 2 tests" in proc.stdout, proc.stdout[-3000:]
