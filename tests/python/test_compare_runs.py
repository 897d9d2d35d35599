"""tools/compare_runs.py: curves of runs side by side, a lineage counted on in env steps."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))
import compare_runs  # noqa: E402


def fake_run(path: Path, steps: list[int], style: float) -> Path:
    path.mkdir(parents=True)
    rows = [{"iter": i + 1, "env_steps": s, "reward/style/red": style + 0.01 * i} for i, s in enumerate(steps)]
    (path / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    return path


def test_a_lineage_counts_on_and_the_figure_is_written(tmp_path):
    a = fake_run(tmp_path / "a", [100, 200], 0.5)
    b = fake_run(tmp_path / "b", [50, 100, 150], 0.2)
    label, rows = compare_runs.lineage(f"first then second={a}+{b}")
    assert label == "first then second" and [r["env_steps"] for r in rows] == [100, 200, 250, 300, 350]
    out = tmp_path / "out" / "curves.png"
    assert compare_runs.main([f"one={a}", f"two={b}", "--out", str(out), "--metrics", "reward/style/red"]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_mistakes_are_one_line():
    run = subprocess.run([sys.executable, str(REPO / "tools" / "compare_runs.py"), "x=/nonexistent", "--out", "/tmp/x.png"],
                         capture_output=True, text=True)  # fmt: skip
    assert run.returncode == 1 and run.stderr.strip() == "compare_runs.py: error: /nonexistent/metrics.jsonl: no such file (not a run folder?)"
    run = subprocess.run([sys.executable, str(REPO / "tools" / "compare_runs.py"), "nolabel", "--out", "/tmp/x.png"],
                         capture_output=True, text=True)  # fmt: skip
    assert run.returncode == 1 and "'nolabel': expected LABEL=RUN_DIR" in run.stderr
