"""The batched arena: shapes, falls, reference-state resets, auto-reset, exact state restore."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import torch

from aip import features as feat
from aip import names
from aip.config import load_config
from aip.demo_data import build_demo_data, synthetic_sets
from aip.env import ArenaEnv, ArenaLayout, load_arena, swap_fighters


def make_env(*overrides, n=8):
    cfg = load_config(None, [f"env.num_envs={n}", "env.episode_s=1.0", *overrides])
    model, _ = load_arena(cfg)
    layout = ArenaLayout.from_model(model, names)
    single, pairs = synthetic_sets(0)
    demo = build_demo_data(model, layout, single, pairs, cfg.sim.policy_hz)
    return ArenaEnv(cfg, model, demo.pool, names), demo


@pytest.fixture(scope="module")
def env_demo():
    return make_env()


def test_reset_shapes_and_no_fall(env_demo):
    env, _ = env_demo
    state = env.reset(seed=3)
    assert state.raw.qpos.shape == (8, 2, 35)
    assert state.raw.qvel.shape == (8, 2, 34)
    assert state.raw.xpos.shape == (8, 2, len(names.BODIES), 3)
    assert all(torch.isfinite(t).all() for t in state.raw)
    assert not env.fallen().any(), "reference states from standing clips must not touch the floor"


def test_fall_detection_by_geom_lowest_point():
    env, _ = make_env(n=2)
    env.reset(seed=0)
    key = env.model.key_qpos[0]
    qpos = env.qpos.copy()
    qpos[:] = key
    # copy 1: red lies on its back (turned 90 degrees about y, pelvis capsule (radius 9 cm) resting on the floor)
    red = env.layout.fighters[0].qpos_idx
    qpos[1, red[2]] = 0.085
    qpos[1, red[3:7]] = [math.cos(math.pi / 4), 0.0, -math.sin(math.pi / 4), 0.0]
    env.qpos[:] = qpos
    env.qvel[:] = 0
    env.batch.forward()
    fallen = env.fallen()
    assert fallen.tolist() == [[False, False], [True, False]]


def test_single_actor_resets_face_each_other(env_demo):
    env, _ = env_demo
    env.cfg.env.rsi_interaction_frac = 0.0
    try:
        state = env.reset(seed=5)
    finally:
        env.cfg.env.rsi_interaction_frac = 0.5
    me, opp = state.raw, swap_fighters(state.raw)
    d = feat.root_distance(me, opp)[:, 0]
    lo, hi = env.cfg.env.rsi_distance_m
    assert ((d >= lo - 1e-4) & (d <= hi + 1e-4)).all()
    assert (feat.facing_cos(me, opp) > 0.99).all()


def test_pair_resets_keep_the_pair_geometry(env_demo):
    env, demo = env_demo
    env.cfg.env.rsi_interaction_frac = 1.0
    try:
        state = env.reset(seed=6)
    finally:
        env.cfg.env.rsi_interaction_frac = 0.5
    d = feat.root_distance(state.raw, swap_fighters(state.raw))[:, 0].numpy()
    # every distance is one of the pair frames' distances (the pair is turned and moved as one)
    nearest = np.abs(demo.pair_distance_m[None, :] - d[:, None]).min(1)
    assert nearest.max() < 1e-4
    # and the yaw is random: headings differ between copies
    c, s = feat.heading_cos_sin(state.raw.qpos[:, 0, 3:7])
    assert torch.atan2(s, c).std() > 0.5


def test_step_auto_resets_and_truncates():
    env, _ = make_env(n=4)
    env.reset(seed=1)
    steps = env.cfg.derived.episode_steps
    saw_done = False
    for _ in range(steps):
        actions = torch.zeros(4, 2, env.act_size)
        state = env.step(actions)
        assert state.raw.qpos.shape == (4, 2, 35) and state.task.shape == (4, 2)
        if state.done.any():
            saw_done = True
            assert (env.steps[state.done.numpy()] == 0).all()
            # an episode ends by a fall or by time, never by neither
            assert (state.terminated.any(-1) | state.truncated)[state.done].all()
    assert saw_done, f"no episode ended within the {steps}-step episode length"


def test_terminated_is_per_fighter():
    env, _ = make_env(n=2)
    env.reset(seed=0)
    red = env.layout.fighters[0].qpos_idx
    env.qpos[0, red[2]] = 0.085
    env.qpos[0, red[3:7]] = [math.cos(math.pi / 4), 0.0, -math.sin(math.pi / 4), 0.0]
    env.qvel[0] = 0
    env.batch.forward()
    state = env.step(torch.zeros(2, 2, env.act_size))
    assert bool(state.done[0]) and bool(state.terminated[0, 0])
    assert not bool(state.terminated[0, 1]), "blue did not fall: its episode is cut, not failed"


def test_state_restore_is_exact():
    env, _ = make_env(n=4)
    env.reset(seed=2)
    gen = torch.Generator().manual_seed(0)
    act = [torch.randn(4, 2, env.act_size, generator=gen) * 0.3 for _ in range(12)]
    for a in act[:4]:
        env.step(a)
    saved = env.state_dict()
    first = [env.step(a).raw.qpos.clone() for a in act[4:]]
    env2, _ = make_env(n=4)
    env2.reset(seed=99)
    env2.load_state_dict(saved)
    second = [env2.step(a).raw.qpos.clone() for a in act[4:]]
    for a, b in zip(first, second):
        assert torch.equal(a, b)


def test_failed_simulation_is_reset_and_counted(tmp_path):
    env, _ = make_env(n=2)
    env.reset(seed=0)
    env.qvel[1] = 1e12  # a copy that will diverge
    log = mujoco.MjLogConfig.get()
    quiet = mujoco.MjLogConfig.get()
    quiet.logfile = str(tmp_path / "MUJOCO_LOG.TXT")  # keep MuJoCo's warning out of the checkout
    quiet.set()
    try:
        state = env.step(torch.zeros(2, 2, env.act_size))
    finally:
        log.set()
    assert all(torch.isfinite(t).all() for t in state.raw)
    assert state.sim_failed.tolist() == [False, True]
    assert bool(state.done[1]) and bool(state.terminated[1].all()) and env.sim_failures == 1
    assert env.steps[1] == 0, "the failed copy starts a fresh episode"
    assert np.isfinite(env.qpos).all()


def test_lowest_point_matches_mujoco_geom_distance():
    """The fall check's lowest point of every geom = MuJoCo's distance from the floor plane."""
    env, _ = make_env(n=4)
    env.reset(seed=4)
    rng = np.random.default_rng(0)
    for f in env.layout.fighters:  # arbitrary root orientations, high enough to float
        quat = rng.normal(size=(4, 4))
        env.qpos[:, f.qpos_idx[3:7]] = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
        env.qpos[:, f.qpos_idx[2]] = 1.5
    env.batch.forward()
    floor = mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_GEOM, names.FLOOR_GEOM)
    data = mujoco.MjData(env.model)
    fromto = np.zeros(6)
    for f in range(2):
        geoms = env.layout.fighters[f].fall_geom_ids
        ours = env.lowest_point(geoms)
        for i in range(4):
            env.batch.get_data(i, data)
            ref = [
                mujoco.mj_geomDistance(env.model, data, floor, int(g), 10.0, fromto) for g in geoms
            ]
            np.testing.assert_allclose(ours[i], ref, atol=1e-6)


def test_keyframe_resets_start_on_the_demos_marks():
    env, _ = make_env("env.rsi_keyframe_frac=1.0", "env.rsi_keyframe_qvel_noise=0.05", n=6)
    state = env.reset(seed=2)
    key = env.model.key("stand").id
    for f, fighter in enumerate(env.layout.fighters):
        expect = torch.tensor(env.model.key_qpos[key][fighter.qpos_idx], dtype=torch.float32)
        assert torch.allclose(state.raw.qpos[:, f], expect.expand_as(state.raw.qpos[:, f]), atol=1e-6)
    qvel = state.raw.qvel
    assert 0.01 < float(qvel.std()) < 0.1  # the noise, different per copy
    assert float((qvel[0] - qvel[1]).abs().max()) > 0.0
    # with the default fraction 0 no reset comes from the keyframe
    env0, _ = make_env(n=6)
    raw0 = env0.reset(seed=2).raw
    key_root = torch.tensor(env0.model.key_qpos[key][env0.layout.fighters[0].qpos_idx][:3])
    assert float((raw0.qpos[:, 0, :3] - key_root.float()).abs().max()) > 1e-3
