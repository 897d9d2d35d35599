"""Strikes and hits (aip.strikes): the geometry on made-up poses, and the arena's wiring of it."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from test_trainer_env import make_env

from aip import strikes
from aip.env import StrikeStep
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


def landed(before, after, speed=2.0, touching_before=None):
    """(n, F) the rule's hits of a step from before to after (aip.strikes)."""
    touching, closing = strikes.touches(before, after, GEO, DT)
    was = np.zeros_like(touching) if touching_before is None else touching_before
    return strikes.new_hits(touching, closing, was, speed).any(axis=(-1, -2)), touching, closing


def test_hits_need_touch_and_speed_on_head_or_torso():
    # 3 m/s, but 14 cm from the head's surface: no hit
    hit, _, _ = landed(poses((0.6, 0.0, 1.6)), poses((0.7, 0.0, 1.6)))
    assert not hit.any()
    # the glove surface reaches the head surface (0.84 = 1.0 - 0.10 - 0.06) at 3 m/s: a hit
    hit, touching, closing = landed(poses((0.74, 0.0, 1.6)), poses((0.84, 0.0, 1.6)))
    assert hit.tolist() == [[True, False]]
    assert closing[0, 0, 0, 0] == pytest.approx(3.0, rel=1e-6)
    # the same touch a step later, the glove still pressing at 3 m/s: it scored already
    again, _, _ = landed(poses((0.74, 0.0, 1.6)), poses((0.84, 0.0, 1.6)), touching_before=touching)
    assert not again.any()
    assert strikes.pressing(touching, closing).tolist() == [[True, False]]
    # touching but slow (1.5 m/s): no hit
    slow, _, _ = landed(poses((0.79, 0.0, 1.6)), poses((0.84, 0.0, 1.6)))
    assert not slow.any()
    # fast but stopping 5 cm short: no hit
    short, _, _ = landed(poses((0.69, 0.0, 1.6)), poses((0.79, 0.0, 1.6)))
    assert not short.any()
    # the side of the torso capsule, 10 cm below its centre (on the segment, not the centre)
    hit, _, _ = landed(poses((0.73, 0.0, 1.2)), poses((0.83, 0.0, 1.2)))
    assert hit.tolist() == [[True, False]]
    # the target moving away as fast as the glove: no closing speed
    moving = poses((0.84, 0.0, 1.6), blue_head=(1.1, 0.0, 1.6))
    moving.target[0, 1, 1] += (0.1, 0.0, 0.0)
    hit, _, _ = landed(poses((0.74, 0.0, 1.6)), moving)
    assert not hit.any()
    # grazing: 5 m/s across the head's surface, closing at nothing: no hit
    graze0, graze1 = poses((0.84, -0.08, 1.6)), poses((0.84, 0.08, 1.6))
    hit, touching, _ = landed(graze0, graze1)
    assert touching[0, 0, 0, 0] and not hit.any()
    # exactly at the threshold scores (closing at least hit_speed)
    at, _, _ = landed(poses((0.84 - 2.0 * DT, 0.0, 1.6)), poses((0.84, 0.0, 1.6)), speed=2.0 - 1e-9)
    assert at.tolist() == [[True, False]]


def test_a_touch_of_several_geoms_of_one_body_scores_once():
    # two target geoms of one body (torso and chest), the glove touching both at once
    geo = StrikeGeometry(np.array([0.06, 0.06]), np.array([0.10, 0.11, 0.11]), np.array([0.0, 0.12, 0.12]),
                         target_body=np.array([0, 1, 1]))
    def two(red_glove):
        p = poses(red_glove)
        target = np.concatenate([p.target, p.target[:, :, 1:2] + (0.0, 0.0, 0.05)], axis=2)
        axis = np.concatenate([p.target_axis, p.target_axis[:, :, 1:2]], axis=2)
        return GeomPoses(p.root, p.glove, target, axis)
    touching, closing = strikes.touches(two((0.73, 0.0, 1.25)), two((0.83, 0.0, 1.25)), geo, DT)
    assert touching.shape == (1, 2, 2, 2)
    assert touching[0, 0, 0].tolist() == [False, True]
    assert strikes.new_hits(touching, closing, np.zeros_like(touching)).sum() == 1


def test_arena_reads_glove_and_target_geoms_and_scores_a_hit():
    env, _ = make_env("env.task_w_hit=1.0", "env.task_w_hit_taken=0.5", n=2)
    env.reset(seed=0)
    geo = env.strike_geometry
    # the head, then the torso bodies' geoms: pelvis, torso and chest (docs/rules.md)
    assert geo.glove_radius.tolist() == pytest.approx([0.06, 0.06])
    assert geo.target_radius.tolist() == pytest.approx([0.10, 0.09, 0.11, 0.075])
    assert geo.target_half_length.tolist() == pytest.approx([0.0, 0.07, 0.12, 0.12])
    assert geo.bodies().tolist() == [0, 1, 2, 2]
    ids = np.arange(2)
    now = env.geom_poses(ids)
    glove = env.layout.fighters[0].glove_geom_ids[0]
    head = env.layout.fighters[1].target_geom_ids[0]
    assert np.allclose(now.glove[:, 0, 0], env.geom_xpos[:, glove])
    assert np.allclose(now.target[:, 1, 0], env.geom_xpos[:, head])
    # the torso capsule's axis (either sign: a segment) is about vertical in a standing reset
    assert abs(now.target_axis[0, 0, 2, 2]) > 0.9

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
    terms = env._strike_terms(ids)
    assert terms.landed.tolist() == [[False, False], [True, False]]
    taken = strikes.opponent(terms.landed).copy()
    r = env.task_reward(env.gather(), terms.strike, terms.landed, taken)
    assert r.tolist() == [[0.0, 0.0], [1.0, -0.5]]
    # the glove stays on the head: the touch scored already
    env.touching[ids] = terms.touching
    env._remember_poses(ids)
    env._poses_before.glove[1, 0, 0] = env.geom_xpos[1, glove] - direction * 3.0 * DT
    assert not env._strike_terms(ids).landed.any()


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
def test_hit_terms_pay_every_pressing_step_or_only_the_rules_hits(onset_only):
    env, _ = make_env(
        "env.task_w_hit=1.0", "env.task_w_hit_taken=0.5",
        f"env.task_hit_onset_only={'true' if onset_only else 'false'}", n=2,
    )
    env.reset(seed=0)
    # red's glove lands on blue in copy 0 and presses for a second step, lets go, and lands again
    pressing = [True, True, False, True]
    hits = [True, False, False, True]
    paid = []
    for now, hit in zip(pressing, hits):
        press = np.array([[now, False], [False, False]])
        landed = np.array([[hit, False], [False, False]])
        env._strike_terms = lambda ids, press=press, landed=landed: StrikeStep(
            np.zeros((2, 2)), landed.copy(), press.copy(), env.touching[ids]
        )
        state = env.step(torch.zeros(2, 2, env.act_size))
        assert state.hits[0].tolist() == [hit, False]  # the evaluation's hits are the rule's
        paid.append(state.task[0].tolist())
    if onset_only:
        assert paid == [[1.0, -0.5], [0.0, 0.0], [0.0, 0.0], [1.0, -0.5]]
    else:
        assert paid == [[1.0, -0.5], [1.0, -0.5], [0.0, 0.0], [1.0, -0.5]]
