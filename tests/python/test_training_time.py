"""export/ship_tracker.training_time: a shipped run's hours and steps summed over its lineage, the
shipped weights it started from counted by the record they had when it started."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "export"))

from ship_tracker import training_time  # noqa: E402


def run_folder(root: Path, name: str, iters: int, step_s: float, init_from: dict | None = None) -> Path:
    run = root / name
    run.mkdir()
    rows = [{"iter": i, "env_steps": 1000 * i, "perf/iteration_s": step_s} for i in range(1, iters + 1)]
    (run / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    (run / "run.json").write_text(json.dumps({"init_from": init_from} if init_from else {}))
    return run


def test_lineage_through_shipped_weights_and_a_second_ship(tmp_path):
    weights = tmp_path / "weights"
    weights.mkdir()
    old = {"run_id": "old", "iteration": 50, "env_steps": 7000, "train_hours": 2.0, "lineage": ["old to iteration 50"]}
    (weights / "training.json").write_text(json.dumps(old))
    parent = {"checkpoint": str(weights / "checkpoint.pt"), "iteration": 50, "run_id": "old"}
    run = run_folder(tmp_path, "new", 10, 360.0, parent)  # 10 iterations of 0.1 h
    info = training_time(run, 10)
    assert info["train_hours"] == pytest.approx(3.0) and info["env_steps"] == 17000
    assert info["lineage"][0] == "new to iteration 10" and "old to iteration 50 (recorded in" in info["lineage"][1]
    # the weights shipped from this run: their record now counts this run itself
    (weights / "training.json").write_text(json.dumps({**info, "lineage": info["lineage"]}))
    with pytest.raises(ValueError, match="records run new, which this lineage already counts"):
        training_time(run, 8)
    # a run that kept the record it started from (run.json, from train.py) needs no file
    run2 = run_folder(tmp_path, "new2", 10, 360.0, {**parent, "shipped_training": old})
    assert training_time(run2, 10)["train_hours"] == pytest.approx(3.0)


def test_the_lineage_names_actors_taken_from_a_snapshot(tmp_path):
    first = run_folder(tmp_path, "first", 20, 36.0)
    parent = {"checkpoint": str(first / "checkpoint.pt"), "iteration": 20, "run_id": "first",
              "actors_from": str(first / "policy_000010.pt")}  # fmt: skip
    run = run_folder(tmp_path, "tuned", 5, 36.0, parent)
    info = training_time(run, 5)
    assert info["lineage"] == [f"tuned to iteration 5 (started with the actors of {first / 'policy_000010.pt'})",
                               "first to iteration 20"]  # fmt: skip
    assert info["train_hours"] == pytest.approx(0.25) and info["env_steps"] == 25000
