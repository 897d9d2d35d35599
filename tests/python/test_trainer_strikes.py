"""Strikes and hits (aip.strikes): the geometry on made-up poses, and the arena's wiring of it."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from test_trainer_env import make_env

from aip import strikes
from aip.strikes import GeomPoses, StrikeGeometry

DT = 1 / 30
# gloves of radius 6 cm; a head sphere of 10 cm and a torso capsule of 11 cm, 12 cm half length
GEO = StrikeGeometry(np.array([0.06, 0.06]), np.array([0.10, 0.11]), np.array([0.0, 0.12]))


def poses(red_glove, blue_head=(1.0, 0.0, 1.6), red_root=(0.0, 0.0, 1.0)):
    """One copy: red's right glove where given (left glove far behind red), blue facing red."""
    root = np.array([red_root, (1.0, 0.0, 1.0)])[None]
    glove = np.array([[red_glove, (-1.0, 0.0, 1.0)], [(2.0, 0.0, 1.0), (2.0, 0.3, 1.0)]])[None]
    head_red, torso = (0.0, 0.0, 1.6), (0.0, 0.0, 1.3)
    target = np.array([[head_red, torso], [blue_head, (1.0, 0.0, 1.3)]])[None]
    axis = np.broadcast_to(np.array([0.0, 0.0, 1.0]), (1, 2, 2, 3)).copy()
    return GeomPoses(root, glove, target, axis)


def test_strike_rewards_a_glove_moving_toward_the_head_relative_to_the_own_root():
    before = poses((0.5, 0.0, 1.6))
    toward = poses((0.6, 0.0, 1.6))  # 3 m/s toward blue's head, 0.34 m from it: no fade
    away = poses((0.4, 0.0, 1.6))
    carried = poses((0.6, 0.0, 1.6), red_root=(0.1, 0.0, 1.0))  # the whole body moves: no punch
    s = strikes.strike_speed(before, toward, DT, v_max=4.0, reach=0.8)
    assert s[0, 0] == pytest.approx(0.75, rel=1e-6)
    assert strikes.strike_speed(before, away, DT, 4.0, 0.8)[0, 0] == 0.0
    assert strikes.strike_speed(before, carried, DT, 4.0, 0.8)[0, 0] == pytest.approx(0.0, abs=1e-9)
    # from 1.5 m away the same arm speed fades
    far0, far1 = poses((-0.5, 0.0, 1.6)), poses((-0.4, 0.0, 1.6))
    far = strikes.strike_speed(far0, far1, DT, 4.0, 0.8)[0, 0]
    assert 0.0 < far < 0.75 * np.exp(-0.7**2 / (2 * 0.3**2)) * 1.0001


def test_hits_need_touch_and_speed_on_head_or_torso():
    # 3 m/s, but 14 cm from the head's surface: no hit
    landed, _ = strikes.hits(poses((0.6, 0.0, 1.6)), poses((0.7, 0.0, 1.6)), GEO, DT, 2.0)
    assert not landed.any()
    # the glove surface reaches the head surface (0.84 = 1.0 - 0.10 - 0.06) at 3 m/s: a hit
    landed, speed = strikes.hits(poses((0.74, 0.0, 1.6)), poses((0.84, 0.0, 1.6)), GEO, DT, 2.0)
    assert landed.tolist() == [[True, False]]
    assert speed[0, 0] == pytest.approx(3.0, rel=1e-6)
    # touching but slow (1.5 m/s): no hit
    slow, _ = strikes.hits(poses((0.79, 0.0, 1.6)), poses((0.84, 0.0, 1.6)), GEO, DT, 2.0)
    assert not slow.any()
    # fast but stopping 5 cm short: no hit
    short, _ = strikes.hits(poses((0.69, 0.0, 1.6)), poses((0.79, 0.0, 1.6)), GEO, DT, 2.0)
    assert not short.any()
    # the side of the torso capsule, 10 cm below its centre (on the segment, not the centre)
    body0, body1 = poses((0.73, 0.0, 1.2)), poses((0.83, 0.0, 1.2))
    landed, _ = strikes.hits(body0, body1, GEO, DT, 2.0)
    assert landed.tolist() == [[True, False]]
    # the target moving away as fast as the glove: no closing speed
    moving = poses((0.84, 0.0, 1.6), blue_head=(1.1, 0.0, 1.6))
    moving.target[0, 1, 1] += (0.1, 0.0, 0.0)
    landed, _ = strikes.hits(poses((0.74, 0.0, 1.6)), moving, GEO, DT, 2.0)
    assert not landed.any()


def test_arena_reads_glove_and_target_geoms_and_scores_a_hit():
    env, _ = make_env("env.task_w_hit=1.0", "env.task_w_hit_taken=0.5", n=2)
    env.reset(seed=0)
    geo = env.strike_geometry
    assert geo.glove_radius.tolist() == pytest.approx([0.06, 0.06])
    assert geo.target_radius.tolist() == pytest.approx([0.10, 0.11])
    assert geo.target_half_length.tolist() == pytest.approx([0.0, 0.12])
    ids = np.arange(2)
    now = env.geom_poses(ids)
    glove = env.layout.fighters[0].glove_geom_ids[0]
    head = env.layout.fighters[1].target_geom_ids[0]
    assert np.allclose(now.glove[:, 0, 0], env.geom_xpos[:, glove])
    assert np.allclose(now.target[:, 1, 0], env.geom_xpos[:, head])
    # the torso capsule's axis (either sign: a segment) is about vertical in a standing reset
    assert abs(now.target_axis[0, 0, 1, 2]) > 0.9

    # copy 1: red's right glove on blue's head surface, arriving at 3 m/s (everything else still);
    # copy 0 as it was
    target = env.geom_xpos[1, head]
    g = env.geom_xpos[1, glove]
    direction = (target - g) / np.linalg.norm(target - g)
    end = target - direction * (0.10 + 0.06 - 0.005)
    red = env.layout.fighters[0].qpos_idx
    qpos = env.qpos.copy()
    qpos[1, red[:3]] += end - g
    env.qpos[:] = qpos
    env.batch.forward()
    env._remember_poses(ids)
    env._poses_before.glove[1, 0, 0] = env.geom_xpos[1, glove] - direction * 3.0 * DT
    strike, landed, taken = env._strike_terms(ids)
    assert landed.tolist() == [[False, False], [True, False]]
    assert taken.tolist() == [[False, False], [False, True]]
    r = env.task_reward(env.gather(), strike, landed, taken)
    assert r.tolist() == [[0.0, 0.0], [1.0, -0.5]]


def test_step_reports_hits_and_strike_terms():
    env, _ = make_env("env.task_w_strike=0.5", n=4)
    state = env.reset(seed=1)
    assert state.hits.shape == (4, 2) and state.hits.dtype == torch.bool
    for _ in range(3):
        state = env.step(torch.zeros(4, 2, env.act_size))
        assert state.hits.shape == (4, 2)
        assert torch.isfinite(state.task).all()
        assert (state.task >= 0).all() and (state.task <= 0.5 + 1e-6).all()


@pytest.mark.parametrize("onset_only", [False, True])
def test_hit_terms_pay_every_touching_step_or_only_its_first(onset_only):
    env, _ = make_env(
        "env.task_w_hit=1.0", "env.task_w_hit_taken=0.5",
        f"env.task_hit_onset_only={'true' if onset_only else 'false'}", n=2,
    )
    env.reset(seed=0)
    # red's glove lands on blue in copy 0 for two steps, lets go, and lands again
    touching = [True, True, False, True]
    paid = []
    for now in touching:
        landed = np.array([[now, False], [False, False]])
        env._strike_terms = lambda ids, landed=landed: (
            np.zeros((2, 2)), landed.copy(), strikes.opponent(landed).copy()
        )
        state = env.step(torch.zeros(2, 2, env.act_size))
        assert state.hits[0].tolist() == [now, False]  # the evaluation's hits are the touches
        paid.append(state.task[0].tolist())
    if onset_only:
        assert paid == [[1.0, -0.5], [0.0, 0.0], [0.0, 0.0], [1.0, -0.5]]
    else:
        assert paid == [[1.0, -0.5], [1.0, -0.5], [0.0, 0.0], [1.0, -0.5]]
