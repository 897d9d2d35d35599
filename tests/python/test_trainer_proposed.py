"""Proposed fighters (env.fighter_drive = "proposed", the kinematic-proposal route): each boxer's
Gaussian action composes the reference its tracker follows (aip.proposed_fighters): a zero
proposal is the clip player's guard, the root velocity moves the clips in the heading frame,
the hinge residual stays in the joint ranges; train.py trains it, resumes it exactly, and starts
it from a commanded run's critic and discriminators."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from drive_checks import assert_resume_is_exact, overrides, smoke_env

from aip.config import ConfigError, load_config
from aip.env import ArenaEnv
from aip.runlog import read_metrics

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "trainer"))
import train  # noqa: E402  (trainer/train.py, the CLI, after its folder is on sys.path)

SMOKE = ROOT / "trainer" / "configs" / "smoke_proposed.toml"
PROPOSED_TRACKER = ROOT / "trainer" / "weights" / "tracker_dur" / "policy.pt"
SMOKE_COMMANDED = ROOT / "trainer" / "configs" / "smoke_commanded.toml"


def make_env(*more, n=2) -> ArenaEnv:
    return smoke_env(SMOKE, *more, n=n)


def peeked(env: ArenaEnv, slots) -> np.ndarray:
    d = env.proposed.drive
    return d.batch.peek(np.array(d.offsets, dtype=np.float64) * env.substeps * d.dt, d.dt, slots)


def test_a_zero_proposal_is_the_guard_and_the_velocity_moves_the_clips():
    env = make_env(n=1)
    env.reset(seed=0)
    p = env.proposed
    H = p.num_hinges
    assert env.act_size == p.act_size == H + 2 == len(env.layout.fighters[0].actuator_ids) + 2
    slots = np.arange(2)
    refs = peeked(env, slots)
    pose = p.drive.batch.pose[slots].copy()
    assert np.array_equal(p.propose(slots, refs, np.zeros((2, p.act_size))), refs), "a zero proposal changes nothing"
    assert np.array_equal(p.drive.batch.pose[slots], pose)
    # red forward at half speed, blue to its left at full speed
    a = np.zeros((2, p.act_size))
    a[0, H], a[1, H + 1] = 0.5, 1.0
    out = p.propose(slots, refs, a)
    step = env.substeps * p.drive.dt
    yaw = p.drive.batch.facings(slots)
    want = np.stack([0.5 * p.root_mps * np.array([np.cos(yaw[0]), np.sin(yaw[0])]),
                     p.root_mps * np.array([-np.sin(yaw[1]), np.cos(yaw[1])])]) * step  # fmt: skip
    assert np.allclose(p.drive.batch.pose[slots, 0:2] - pose[:, 0:2], want, atol=1e-12)
    for i, k in enumerate(p.offsets):  # the frame k steps ahead is k steps further on
        assert np.allclose(out[:, i, 0:2] - refs[:, i, 0:2], want * (1 + k), atol=1e-12)
    assert np.array_equal(out[:, :, 2:], refs[:, :, 2:]), "the velocity moves the root's xy only"
    # the clips moved with their anchors: the next peek starts from the moved pose
    assert np.allclose(peeked(env, slots)[:, :, 0:2] - refs[:, :, 0:2], want[:, None, :], atol=1e-12)


def test_the_hinge_residual_is_scaled_and_clipped_to_the_joint_ranges():
    env = make_env(n=1)
    env.reset(seed=0)
    p = env.proposed
    slots = np.arange(2)
    refs = peeked(env, slots)
    a = np.zeros((2, p.act_size))
    a[0, 0] = 0.2
    a[1, : p.num_hinges] = 5.0  # beyond the action bound: taken as 1
    out = p.propose(slots, refs, a)
    assert np.allclose(out[0, :, 7] - refs[0, :, 7], 0.2 * p.hinge_rad, atol=1e-12) or out[0, 0, 7] == p.hinge_high[0]
    assert np.array_equal(out[0, :, 8:], refs[0, :, 8:])
    want = np.clip(refs[1, :, 7:] + p.hinge_rad, p.hinge_low, p.hinge_high)
    assert np.allclose(out[1, :, 7:], want)
    assert (out[1, :, 7:] <= p.hinge_high + 1e-12).all() and (out[1, :, 7:] == p.hinge_high).any()


def test_the_tracker_follows_the_proposal():
    """A boxer asked forward walks forward; one given no proposal holds its guard. On tracker_dur,
    trained on the capture alone: the trackers trained on the clip player's references too
    (tracker_clinch, the distilled one) walk 0.27-0.28 m of the 0.75 m asked here."""
    env = make_env(f"env.fighter_tracker={PROPOSED_TRACKER}", n=1)
    state = env.reset(seed=0)
    x0 = state.raw.qpos[0, :, 0:2].numpy().copy()
    a = torch.zeros(1, 2, env.act_size)
    a[0, 0, env.proposed.num_hinges] = 0.5  # red: 0.5 m/s forward, toward blue
    for _ in range(45):
        state = env.step(a)
        assert not state.done.any()
    x1 = state.raw.qpos[0, :, 0:2].numpy()
    toward = (x0[1] - x0[0]) / np.linalg.norm(x0[1] - x0[0])
    assert (x1[0] - x0[0]) @ toward > 0.4, "red walked toward blue (1.5 s at 0.5 m/s)"
    assert np.linalg.norm(x1[1] - x0[1]) < 0.3, "blue kept its place"
    with pytest.raises(ValueError, match=r"proposals have shape \(1, 2, 3\), expected \(1, 2, 30\)"):
        env.step(torch.zeros(1, 2, 3))


def test_smoke_training_resumes_exactly_and_says_what_it_proposes(tmp_path):
    over = overrides(tmp_path, 4) + ["run.checkpoint_every_iters=2", "sim.pipeline_groups=2"]
    split_dir, _, resumed = assert_resume_is_exact(SMOKE, over, tmp_path)
    rows = read_metrics(split_dir)
    assert len(rows) == 4 and all(math.isfinite(r["reward/style/red"]) for r in rows)
    policy = torch.load(split_dir / "policy.pt", weights_only=False)
    mapping = policy["action_mapping"]
    assert policy["drive"] == "proposed" and policy["act_size"] == mapping["num_hinges"] + 2
    assert mapping["function"] == "aip.proposed_fighters.ProposedFighters.propose"
    assert mapping["hinge_rad"] == 0.5 and mapping["root_mps"] == 1.0 and len(mapping["tracker_sha256"]) == 64
    # evaluate.py's watch figures of the run (the zero proposal is its own standing baseline)
    import evaluate

    agent = train.make_agent(load_config(split_dir / "config.toml"))
    agent.load_state_dict(resumed)
    w = evaluate.watch_figures(agent, split_dir / "config.toml", 2, 2.0, seed=5)
    assert 0.0 <= w["pair"]["both_standing_frac"] <= 1.0 and w["pair"]["distance_median_m"] > 0.3
    assert evaluate.standing_fn(agent)(torch.zeros(3, 2, 5)).shape == (3, 2, 30)


def test_init_from_a_commanded_run_takes_all_but_the_actors(tmp_path):
    assert train.main(["--config", str(SMOKE_COMMANDED), *sum((["--set", o] for o in overrides(tmp_path, 1)), [])]) == 0
    (source_dir,) = tmp_path.glob("smoke_commanded-*")
    source = torch.load(source_dir / "checkpoint.pt", weights_only=False)
    agent = train.make_agent(load_config(SMOKE, overrides(tmp_path, 1)))
    origin = agent.load_weights(source)
    assert origin["actors"] == "fresh (the checkpoint's drove 'commanded')" and origin["iteration"] == 1
    mine = agent.state_dict()
    for key in ("critic", "disc_common", "value_norm"):
        for name in source[key]:
            assert torch.equal(source[key][name], mine[key][name]), f"{key}.{name}"
    for a, b in zip(source["actors"], mine["actors"]):
        assert torch.equal(a["obs_norm.mean"], b["obs_norm.mean"]) and a["obs_norm.mean"].any()
        assert b["net.2.bias"].shape == (30,) and not b["net.2.bias"].any(), "the actor is fresh"


def test_config_errors_name_key_value_and_what_is_allowed():
    with pytest.raises(ConfigError, match=r"env.partner_frac = 0.3: must be 0 when env.fighter_drive = 'proposed'"):
        load_config(SMOKE, ["env.partner_frac=0.3", "env.partner_drive=tracked", "env.partner_tracker=x.pt"])
    with pytest.raises(ConfigError, match=r"env.proposal_hinge_rad = 0.0: must be"):
        load_config(SMOKE, ["env.proposal_hinge_rad=0"])


def test_init_actors_takes_the_actors_from_a_policy_snapshot(tmp_path):
    """--init-from CHECKPOINT --init-actors POLICY: the critic and discriminators of the
    checkpoint, the actors of the (earlier) policy snapshot; another drive's actors are refused."""
    over = overrides(tmp_path, 2) + ["run.snapshot_every_iters=1"]
    assert train.main(["--config", str(SMOKE_COMMANDED), *sum((["--set", o] for o in over), [])]) == 0
    (source_dir,) = tmp_path.glob("smoke_commanded-*")
    checkpoint, early = source_dir / "checkpoint.pt", source_dir / "policy_000001.pt"
    source, snapshot = (torch.load(p, weights_only=False) for p in (checkpoint, early))
    assert not torch.equal(source["actors"][0]["net.2.weight"], snapshot["actors"][0]["net.2.weight"])
    out = tmp_path / "tuned"
    assert train.main(["--config", str(SMOKE_COMMANDED), "--init-from", str(checkpoint), "--init-actors", str(early),
                       *sum((["--set", o] for o in overrides(out, 1)), [])]) == 0  # fmt: skip
    (run_dir,) = out.glob("smoke_commanded-*")
    info = json.loads((run_dir / "run.json").read_text())
    assert info["init_from"]["actors_from"] == str(early) and info["init_from"]["actors"].endswith("iteration 1")
    agent = train.make_agent(load_config(SMOKE_COMMANDED, overrides(out, 1)))
    agent.load_weights(source)
    agent.load_actors(snapshot)
    mine = agent.state_dict()
    for a, b in zip(snapshot["actors"], mine["actors"]):
        assert all(torch.equal(a[k], b[k]) for k in a)
    assert all(torch.equal(source["critic"][k], mine["critic"][k]) for k in source["critic"])
    proposed = train.make_agent(load_config(SMOKE, overrides(out, 1)))
    with pytest.raises(ValueError, match=r"its actors drove 'commanded', this config's env.fighter_drive is 'proposed'"):
        proposed.load_actors(snapshot)
