"""The behaviour-cloning warm start: its data set (observation -> next-frame joint angles) and
the pretraining that fits the actors to it before RL."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from aip import features as feat
from aip.agent import AIPAgent
from aip.config import load_config
from aip.demo_data import BC_SINGLE_DISTANCE_M, build_demo_data, synthetic_sets
from aip.env import ArenaLayout, load_arena

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "trainer"))
import train  # noqa: E402

SMOKE = ROOT / "trainer" / "configs" / "smoke.toml"


def overrides(tmp_path: Path, *extra: str) -> list[str]:
    return [
        "env.data_source=synthetic",
        "env.num_envs=4",
        f"run.runs_dir={json.dumps(str(tmp_path))}",
        "run.progress_bar=false",
        *extra,
    ]


@pytest.fixture(scope="module")
def demo():
    cfg = load_config(SMOKE, ["env.data_source=synthetic"])
    model, _ = load_arena(cfg)
    from aip import names

    layout = ArenaLayout.from_model(model, names)
    single, pairs = synthetic_sets(0)
    return build_demo_data(model, layout, single, pairs, cfg.sim.policy_hz), single, pairs, layout


def test_bc_set_has_one_row_per_transition_of_every_actor(demo):
    data, single, pairs, layout = demo
    transitions = sum(len(c.resample(30.0).qpos) - 1 for c, _ in single)
    transitions += sum(
        (min(len(a.resample(30.0).qpos) for a in p.actors) - 1) * len(p.actors) for p, _ in pairs
    )
    assert data.bc_obs.shape == (transitions, layout.spec.obs_size)
    assert data.bc_target.shape == (transitions, layout.spec.num_joints)
    assert torch.isfinite(data.bc_obs).all() and torch.isfinite(data.bc_target).all()


def test_bc_targets_are_the_next_frames_joint_angles(demo):
    data, single, _, _ = demo
    clip = single[0][0].resample(30.0)
    got = data.bc_target[: len(clip.qpos) - 1].numpy()
    np.testing.assert_allclose(got, clip.qpos[1:, feat.QPOS_JOINTS_START :], atol=1e-6)
    # and the row's observation is the current frame: its joint block equals frame t's angles
    spec = demo[3].spec
    lo, hi = spec.layout()["self/joint_pos"]
    np.testing.assert_allclose(
        data.bc_obs[: len(clip.qpos) - 1, lo:hi].numpy(),
        clip.qpos[:-1, feat.QPOS_JOINTS_START :],
        atol=1e-5,
    )


def test_single_actor_rows_face_a_copy_at_the_set_distance(demo):
    data, single, _, layout = demo
    n = len(single[0][0].resample(30.0).qpos) - 1
    lay = layout.spec.layout()
    lo, hi = lay["rel/root_pos"]
    rel = data.bc_obs[:n, lo:hi]
    # the copy stands straight ahead (heading frame +x) at the distance, facing back (cos = -1)
    np.testing.assert_allclose(rel[:, 0].numpy(), BC_SINGLE_DISTANCE_M, atol=1e-4)
    np.testing.assert_allclose(rel[:, 1].numpy(), 0.0, atol=1e-4)
    lo, hi = lay["rel/heading_cos_sin"]
    np.testing.assert_allclose(data.bc_obs[:n, lo].numpy(), -1.0, atol=1e-4)


def bc_loss(agent: AIPAgent, f: int) -> float:
    target = feat.ctrl_to_action(
        agent.demo.bc_target, agent.env.ctrl_low[f], agent.env.ctrl_high[f]
    ).clamp(-1, 1)
    with torch.no_grad():
        return float(torch.mean((agent.actors[f](agent.demo.bc_obs) - target) ** 2))


def test_pretraining_fits_the_actors_to_the_data(tmp_path):
    cfg = load_config(SMOKE, overrides(tmp_path, "ppo.bc_pretrain_iters=300"))
    agent = AIPAgent(cfg)
    before = [bc_loss(agent, f) for f in range(len(agent.fighters))]
    result = agent.pretrain_actors()
    after = [bc_loss(agent, f) for f in range(len(agent.fighters))]
    for f, name in enumerate(agent.fighters):
        assert after[f] < 0.1 * before[f], (name, before[f], after[f])
        assert math.isfinite(result[f"bc/loss/{name}"])


def test_train_runs_the_warm_start_once_and_records_it(tmp_path):
    cfg = load_config(
        SMOKE, overrides(tmp_path, "ppo.bc_pretrain_iters=50", "run.iterations=2")
    )
    run_dir = tmp_path / "bc"
    run_dir.mkdir()
    train.train(cfg, run_dir, resume=False)
    info = json.loads((run_dir / "run.json").read_text())
    assert set(info["bc_pretrain"]) == {"bc/loss/red", "bc/loss/blue"}
    # resuming does not clone again: the resumed run keeps the record and the checkpoint's actors
    cfg2 = load_config(run_dir / "config.toml", ["run.iterations=3"])
    agent = train.train(cfg2, run_dir, resume=True)
    assert agent.iteration == 3
    resumed = json.loads((run_dir / "run.json").read_text())
    assert resumed["bc_pretrain"] == info["bc_pretrain"]
    assert resumed["resumed_at"][0]["iteration"] == 2
