"""What the drives' tests share: the overrides of a smoke run in a test folder, an env of a smoke
config on synthetic data, and the exact-resume check (N iterations straight equal N/2, a resume
through train.py's CLI, and N/2 more, networks and simulator bit for bit)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from aip import names
from aip.config import load_config
from aip.demo_data import build_demo_data, synthetic_sets
from aip.env import ArenaEnv, ArenaLayout, load_arena
from aip.runlog import read_metrics
from aip.tracked_drive import DEFAULT_CLIPS

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "trainer"))
import train  # noqa: E402  (trainer/train.py)


def overrides(tmp_path: Path, iterations: int) -> list[str]:
    """A smoke run on synthetic data in tmp_path, `iterations` long, no progress bar."""
    return ["env.data_source=synthetic", f"run.runs_dir={json.dumps(str(tmp_path))}",
            f"run.iterations={iterations}", "run.progress_bar=false"]  # fmt: skip


def smoke_env(config: Path, *more, n: int = 2) -> ArenaEnv:
    """An env of n copies of a clip-player drive's smoke config on synthetic data."""
    if not DEFAULT_CLIPS.exists():
        pytest.fail(f"{DEFAULT_CLIPS} missing: run `make puppet` first")
    cfg = load_config(config, [f"env.num_envs={n}", "env.data_source=synthetic", *more])
    model, _ = load_arena(cfg)
    layout = ArenaLayout.from_model(model, names)
    single, pairs = synthetic_sets(0)
    return ArenaEnv(cfg, model, build_demo_data(model, layout, single, pairs, cfg.sim.policy_hz).pool, names)


def assert_resume_is_exact(config: Path, over: list[str], root: Path, iterations: int = 4) -> tuple[Path, dict, dict]:
    """Train `iterations` straight and in two halves with a resume between (over must set
    run.checkpoint_every_iters to a divisor of the half); the split run's folder, the straight
    run's state and the resumed checkpoint, for more checks."""
    half = iterations // 2
    straight_dir, split_dir = root / "straight", root / "split"
    straight_dir.mkdir()
    split_dir.mkdir()
    straight = train.train(load_config(config, [*over, f"run.iterations={iterations}"]), straight_dir, resume=False)
    train.train(load_config(config, [*over, f"run.iterations={half}"]), split_dir, resume=False)
    train.main(["--resume", str(split_dir), "--set", f"run.iterations={iterations}"])
    resumed = torch.load(split_dir / "checkpoint.pt", weights_only=False)
    assert resumed["iteration"] == iterations
    expect = straight.state_dict()
    for key in ("actors", "disc_int"):
        for a, b in zip(expect[key], resumed[key]):
            for name in a:
                assert torch.equal(a[name], b[name]), f"{key}.{name} differs after resume"
    for key in ("critic", "disc_common", "value_norm"):
        for name in expect[key]:
            assert torch.equal(expect[key][name], resumed[key][name]), f"{key}.{name} differs after resume"
    assert np.array_equal(expect["env"]["sim_state"], resumed["env"]["sim_state"])
    assert torch.equal(expect["replay_common"]["data"], resumed["replay_common"]["data"])
    rows_a, rows_b = read_metrics(straight_dir), read_metrics(split_dir)
    assert [r["reward/total/red"] for r in rows_a] == [r["reward/total/red"] for r in rows_b]
    return split_dir, expect, resumed
