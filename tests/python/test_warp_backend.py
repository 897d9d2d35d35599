"""The MuJoCo Warp backend (sim.backend = "warp", aip.warp_env) on Warp's CPU device, against the
CPU backend (classic MuJoCo) on the same actions: qpos, falls, resets, terminations, the state
layout, capacities, and a short training run. Warp compiles its kernels once into
~/.cache/aip/warp (about 16 s on an idle core; later runs load them in well under a second)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from aip import names
from aip.config import ConfigError, load_config
from aip.demo_data import build_demo_data, synthetic_sets
from aip.env import ArenaEnv, ArenaLayout, load_arena, make_env
from aip.warp_env import WarpArenaEnv, compare, toppling_actions

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "trainer"))
import train  # noqa: E402  (trainer/train.py)

N, STEPS = 4, 100


# every task term on, so that the rules behind them run on both backends
TASK = ["env.task_w_facing=0.1", "env.task_w_distance=0.1", "env.task_w_strike=0.5", "env.task_w_hit=1.0",
        "env.task_w_hit_taken=0.5"]


def arena(backend: str, *overrides: str):
    cfg = load_config(None, [f"env.num_envs={N}", "env.episode_s=1.0", "sim.num_threads=1", f"sim.backend={backend}",
                             *TASK, *overrides])
    model, _ = load_arena(cfg)
    single, pairs = synthetic_sets(0)
    demo = build_demo_data(model, ArenaLayout.from_model(model, names), single, pairs, cfg.sim.policy_hz)
    return make_env(cfg, model, demo.pool, names, "cpu")


@pytest.fixture(scope="module")
def pair() -> tuple[WarpArenaEnv, ArenaEnv]:
    torch.set_num_threads(1)
    return arena("warp"), arena("cpu")


def test_qpos_within_1e5_every_policy_step(pair):
    """100 policy steps of toppling actions along the CPU trajectory (falls and resets included):
    each step from the same state, the warp copies' qpos within 1e-5 of classic MuJoCo's."""
    warp, cpu = pair
    warp.reset(seed=1), cpu.reset(seed=1)
    r = compare(cpu, warp, toppling_actions(N, 2, warp.act_size, STEPS), resync=True)
    assert r["resets"] >= 4, r  # the actions topple the boxers: the case holds falls
    assert r["max_dqpos"] <= 1e-5, r
    assert r["first_flag_diff"] == -1, r
    assert r["max_dtask"] <= 1e-3, r  # the strike term differentiates positions over a step


def test_falls_resets_terminations_identical(pair):
    """The same run without re-syncing: every step's done, terminated, truncated, failed and hits
    equal, the same fresh episodes drawn (same seed), the generators in step."""
    warp, cpu = pair
    warp.reset(seed=1), cpu.reset(seed=1)
    r = compare(cpu, warp, toppling_actions(N, 2, warp.act_size, STEPS), resync=False)
    assert r["first_flag_diff"] == -1, r
    assert r["resets"] >= 4 and r["reset_max_dqpos"] == 0.0, r
    assert warp.rng.bit_generator.state == cpu.rng.bit_generator.state
    assert r["max_dqpos"] < 1e-3, r  # float32 against float64 through falls: drifts, stays close


def test_state_layout_capacity_error_and_refusals(pair):
    warp, cpu = pair
    cpu.reset(seed=2)
    warp.load_state_dict(cpu.state_dict())  # the CPU backend's checkpoint resumes on warp
    assert np.allclose(warp.state_dict()["sim_state"], cpu.state_dict()["sim_state"], atol=1e-5)
    assert torch.equal(warp.gather().qpos, cpu.gather().qpos)
    small = arena("warp", "sim.warp_njmax=16")
    small.reset(seed=1)
    with pytest.raises(ConfigError, match=r"^sim.warp_njmax = 16: .* raise sim.warp_njmax above 16$"):
        small.step(torch.zeros(N, 2, small.act_size))
    # every fighter and partner drive runs on warp (test_warp_partners.py, test_warp_commanded.py),
    # one step of every copy at a time
    with pytest.raises(ConfigError, match=r"^sim.pipeline_groups = 2: must be 1 when sim.backend = 'warp'"):
        load_config(None, ["sim.backend=warp", "sim.pipeline_groups=2"])


def test_smoke_training_on_warp_and_resume(tmp_path):
    """trainer/configs/smoke_warp.toml: 3 iterations straight == 2, resume, 1 more (bit for bit)."""
    smoke = ROOT / "trainer" / "configs" / "smoke_warp.toml"
    over = [f"run.runs_dir={json.dumps(str(tmp_path))}", "run.iterations=3", "run.checkpoint_every_iters=2"]
    straight_dir, split_dir = tmp_path / "straight", tmp_path / "split"
    straight_dir.mkdir(), split_dir.mkdir()
    straight = train.train(load_config(smoke, over), straight_dir, resume=False)
    assert isinstance(straight.env, WarpArenaEnv)
    train.train(load_config(smoke, over + ["run.iterations=2"]), split_dir, resume=False)
    train.main(["--resume", str(split_dir), "--set", "run.iterations=3"])
    resumed = torch.load(split_dir / "checkpoint.pt", weights_only=False)
    expect = straight.state_dict()
    assert resumed["iteration"] == 3
    for a, b in zip(expect["actors"], resumed["actors"]):
        for name in a:
            assert torch.isfinite(a[name]).all() and torch.equal(a[name], b[name]), name
    for name in expect["critic"]:
        assert torch.equal(expect["critic"][name], resumed["critic"][name]), name
