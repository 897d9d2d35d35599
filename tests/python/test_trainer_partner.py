"""Partners (aip.partner): the held fighter's spring-damper, and the arena's episodes with one."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from test_trainer_env import make_env

from aip import assist, partner
from aip.motion import rotations as rot

M, G = 70.0, 9.81
AT_REST = (np.zeros((1, 3)), np.zeros((1, 3)))
UPRIGHT = np.array([[1.0, 0.0, 0.0, 0.0]])


def wrench(pos, target, quat=UPRIGHT, target_quat=UPRIGHT, vel=AT_REST):
    return partner.root_wrench(
        np.array([pos], float), quat, vel[0], vel[1], np.array([target], float), target_quat, M, G
    )


def test_root_spring_pulls_toward_the_target_and_is_bounded():
    force, torque = wrench((0, 0, 1), (0, 0, 1))
    assert np.allclose(force, 0) and np.allclose(torque, 0)
    kp = M * (2 * np.pi * partner.ROOT_HZ) ** 2
    force, _ = wrench((0, 0, 1), (0.01, 0, 1))  # 1 cm behind its target
    assert force[0].tolist() == pytest.approx([kp * 0.01, 0, 0])
    force, _ = wrench((0, 0, 1), (0, -2.0, 1))  # far off: at most its weight
    assert np.linalg.norm(force) == pytest.approx(partner.MAX_FORCE_G * M * G)
    assert force[0, 1] < 0
    # moving toward the target at speed: the damper brakes
    force, _ = wrench((0, 0, 1), (0.01, 0, 1), vel=(np.array([[1.0, 0, 0]]), np.zeros((1, 3))))
    assert force[0, 0] < 0


def test_root_spring_turns_toward_the_target_heading():
    _, torque = wrench((0, 0, 1), (0, 0, 1), target_quat=rot.yaw_quat(np.array([0.1])))
    assert torque[0, 2] > 0 and abs(torque[0, 0]) < 1e-9 and abs(torque[0, 1]) < 1e-9
    # a turned body: the torque is in the world frame
    q = rot.yaw_quat(np.array([np.pi / 2]))
    target = rot.quat_mul(q, rot.quat_from_axis_angle(np.array([1.0, 0, 0]), np.array([0.1])))
    _, torque = wrench((0, 0, 1), (0, 0, 1), quat=q, target_quat=target)
    assert torque[0, 1] > 0 and abs(torque[0, 0]) < 1e-9  # about world y = the body's x


def test_face_turns_at_most_the_auto_face_rate_and_hold_within_keeps_the_lag():
    q = partner.face(UPRIGHT, np.zeros((1, 3)), np.array([[0.0, 1.0, 0.0]]), dt=0.1)
    assert rot.heading_yaw(q)[0] == pytest.approx(partner.MAX_TURN_RAD_S * 0.1)
    near = partner.face(UPRIGHT, np.zeros((1, 3)), np.array([[1.0, 0.01, 0.0]]), dt=0.1)
    assert rot.heading_yaw(near)[0] == pytest.approx(partner.TURN_GAIN * 0.01 * 0.1, rel=1e-3)
    held = partner.hold_within(np.array([[1.0, 0.0]]), np.zeros((1, 2)))
    assert held[0].tolist() == pytest.approx([partner.MAX_LAG_M, 0.0])
    assert partner.hold_within(np.array([[0.1, 0.0]]), np.zeros((1, 2))).tolist() == [[0.1, 0.0]]


def test_a_partner_plays_single_actor_clips_whatever_its_policy_asks_and_does_not_act():
    # falls do not end episodes here: the acting fighters, at their limits, go down
    env, _ = make_env("env.partner_frac=0.99", "env.episode_s=2.0", "env.fall_contact_margin_m=-1", n=8)
    state = env.reset(seed=0)
    who = env.partner.copy()
    ids = np.flatnonzero(who >= 0)
    assert len(ids) >= 6  # nearly every copy has one
    assert (env.partner_frame[ids] >= 0).all()
    acts = torch.ones(8, 2, env.act_size)  # every actuator to its limit
    for _ in range(20):  # 0.67 s
        before = env.partner_frame.copy()
        state = env.step(acts)
        for c in ids:
            assert state.acting[c].tolist() == [who[c] != 0, who[c] != 1]
            nxt = env.pool.single_next[before[c]]
            # on to the clip's next frame, or (at its end) a fresh clip
            assert env.partner_frame[c] == nxt or nxt < 0
        assert (env.partner[ids] == who[ids]).all()  # no episode ended
    for c in ids:
        f = who[c]
        q, target = env.qpos[c, env._qpos_idx[f]], env.partner_pose[c]
        assert np.linalg.norm(q[0:2] - target[0:2]) < 0.1  # the body follows its clip
        assert abs(q[2] - target[2]) < 0.1  # held up
        lo, hi = env.layout.fighters[f].ctrl_low, env.layout.fighters[f].ctrl_high
        assert np.abs(q[7:] - np.clip(target[7:], lo, hi)).mean() < 0.15  # its clip's pose
    assert state.acting[torch.from_numpy(env.partner < 0)].all()


def test_a_partner_without_clips_holds_its_starting_pose():
    env, _ = make_env("env.partner_frac=0.99", "env.episode_s=2.0", "env.fall_contact_margin_m=-1", n=4)
    env._single_next[:] = -1  # a pool whose frames have no next frame
    env._partners_play_clips = False
    env.reset(seed=1)
    ids = np.flatnonzero(env.partner >= 0)
    start = env.partner_pose.copy()
    for _ in range(20):
        env.step(torch.zeros(4, 2, env.act_size))
    assert (env.partner_frame[ids] == -1).all()
    for c in ids:
        q = env.qpos[c, env._qpos_idx[env.partner[c]]]
        assert np.linalg.norm(q[0:2] - start[c, 0:2]) < 0.1


def test_partner_turns_to_face_the_opponent():
    env, _ = make_env("env.partner_frac=0.99", "env.episode_s=3.0", n=4)
    env.reset(seed=2)
    ids = np.flatnonzero(env.partner >= 0)

    def facing_error():
        out = []
        for c in ids:
            f = env.partner[c]
            me, opp = env.qpos[c, env._qpos_idx[f]], env.qpos[c, env._qpos_idx[1 - f]]
            wanted = np.arctan2(opp[1] - me[1], opp[0] - me[0])
            out.append(abs(rot.wrap_angle(wanted - rot.heading_yaw(me[3:7]))))
        return np.array(out)

    # turn every partner 90 degrees away first
    for c in ids:
        f = env.partner[c]
        idx = env._qpos_idx[f][3:7]
        env.qpos[c, idx] = rot.quat_mul(rot.yaw_quat(np.array(np.pi / 2)), env.qpos[c, idx])
        env.partner_pose[c, 3:7] = env.qpos[c, idx]
    env.batch.forward()
    before = facing_error()
    for _ in range(45):
        env.step(torch.zeros(4, 2, env.act_size))
    assert (before > 1.0).all() and (facing_error() < 0.35).all()


def test_a_ghost_partner_collides_with_nothing_and_the_model_is_restored():
    import evaluate

    env, _ = make_env(n=2)
    blue = np.isin(env.model.geom_bodyid, env._subtree[1])
    before = env.model.geom_contype.copy(), env.model.geom_conaffinity.copy()
    with evaluate._ghost(env, 1):
        assert (env.model.geom_contype[blue] == 0).all()
        assert (env.model.geom_conaffinity[blue] == 0).all()
        assert (env.model.geom_contype[~blue] == before[0][~blue]).all()
    assert (env.model.geom_contype == before[0]).all()
    assert (env.model.geom_conaffinity == before[1]).all()


def lean_torque(com, w_local=(0.0, 0.0, 0.0), strength=0.5, quat=UPRIGHT):
    return assist.balance_torque(
        np.array([com], float), np.zeros((1, 3)), quat, np.array([w_local], float), M, G, strength
    )[0]


def test_balance_assist_cancels_part_of_the_lean_beyond_the_free_lean_only():
    free = np.tan(np.radians(assist.FREE_LEAN_DEG))  # at 1 m height
    assert np.allclose(lean_torque((0.9 * free, 0, 1)), 0)  # within the free lean: nothing
    assert np.allclose(lean_torque((0.2, 0, 1), strength=0), 0)
    # 5 cm beyond it toward +x: gravity's moment there is about +y (0.05 M g); half of it back
    t = lean_torque((free + 0.05, 0, 1))
    assert t.tolist() == pytest.approx([0, -0.5 * 0.05 * M * G, 0])
    t = lean_torque((0, -(free + 0.05), 1), strength=1.0)  # toward -y: gravity turns it about +x
    assert t.tolist() == pytest.approx([-0.05 * M * G, 0, 0])


def test_balance_assist_damps_tipping_further_but_not_recovering():
    lean = (np.tan(np.radians(assist.FREE_LEAN_DEG)) + 0.05, 0, 1)
    at_rest = lean_torque(lean)[1]
    tipping = lean_torque(lean, w_local=(0, 1.0, 0))[1]  # turning on toward +x
    recovering = lean_torque(lean, w_local=(0, -1.0, 0))[1]
    assert tipping < at_rest < 0
    assert recovering == pytest.approx(at_rest)
    # the root's rate is read in the body frame: a body turned 90 degrees about z
    q = rot.yaw_quat(np.array([np.pi / 2]))
    turned = lean_torque(lean, w_local=(1.0, 0, 0), quat=q)[1]  # body x = world y
    assert turned == pytest.approx(tipping)


def test_partner_assist_pushes_on_the_acting_fighter_only_in_partner_episodes():
    env, _ = make_env(
        "env.partner_frac=0.5", "env.partner_assist=1.0", "env.fall_contact_margin_m=-1", n=8
    )
    env.reset(seed=1)
    who = env.partner.copy()
    assert (who >= 0).any() and (who < 0).any()
    helped = 0.0
    acts = torch.zeros(8, 2, env.act_size)
    for _ in range(25):  # actuators at mid range (action 0): they sag and lean over
        env.step(acts)
        ids = np.arange(8)
        env._apply_help(ids)
        for f in range(env.num_fighters):
            root = env._body_idx[f, 0]
            com = env.subtree_com[:, root]
            feet = env.xpos[:, env._foot_idx[f]].mean(1)
            q, v = env.qpos[:, env._qpos_idx[f]], env.qvel[:, env._qvel_idx[f]]
            mass = env._fighter_mass[f]
            want = assist.balance_torque(com, feet, q[:, 3:7], v[:, 3:6], mass, env._gravity, 1.0)
            acting = (who >= 0) & (who != f)
            assert np.allclose(env.xfrc[acting, root, 3:6], want[acting])
            assert np.allclose(env.xfrc[who < 0, root], 0)  # no partner: no help
            helped = max(helped, float(np.abs(want[acting]).max(initial=0.0)))
    assert helped > 1.0  # some acting fighter leaned past the free lean (N m)


def test_partner_fighters_limits_who_may_be_the_partner():
    env, _ = make_env("env.partner_frac=0.9", 'env.partner_fighters=["blue"]', n=16)
    env.reset(seed=2)
    assert (env.partner == 1).sum() >= 10 and set(env.partner.tolist()) <= {-1, 1}
    with pytest.raises(ValueError, match="partner_fighters"):
        make_env('env.partner_fighters=["green"]')


def test_partner_task_scale_multiplies_the_strike_terms_of_the_fighter_facing_a_partner():
    env, _ = make_env("env.partner_frac=0.5", "env.task_w_strike=1.0", "env.task_w_hit=0.0", n=8)
    scaled, _ = make_env(
        "env.partner_frac=0.5", "env.task_w_strike=1.0", "env.task_w_hit=0.0",
        "env.partner_task_scale=3.0", n=8,
    )
    env.reset(seed=4)
    scaled.reset(seed=4)
    assert (env.partner == scaled.partner).all()
    who = env.partner
    acts = torch.rand(8, 2, env.act_size) * 2 - 1  # flailing: the gloves move
    checked = 0
    for _ in range(6):
        a, b = env.step(acts).task.numpy(), scaled.step(acts).task.numpy()
        for c in range(8):
            for f in range(2):
                if who[c] >= 0 and who[c] != f:
                    assert b[c, f] == pytest.approx(3 * a[c, f], abs=1e-6)
                    checked += int(a[c, f] > 0)
                elif who[c] < 0:
                    assert b[c, f] == pytest.approx(a[c, f], abs=1e-6)
    assert checked > 0


def test_partner_help_is_recomputed_before_every_physics_step():
    """The physical partners' drive and the assist follow the body step by step, as the runtime's
    Arena::tick applies them (docs/rules.md); copies without a partner step a policy step at once."""
    env, _ = make_env("env.partner_frac=0.5", "env.partner_assist=0.6", "env.fall_contact_margin_m=-1", n=8)
    env.reset(seed=3)
    helped = np.flatnonzero(env.partner >= 0)
    assert 0 < len(helped) < 8
    calls, steps = [], []
    apply_help, batch_step = env._apply_help, env.batch.step
    env._apply_help = lambda ids, partners=True: (calls.append(ids.copy()), apply_help(ids, partners))[1]
    env.batch.step = lambda ids=None, nstep=1, stage=None: (steps.append(nstep), batch_step(ids=ids, nstep=nstep, stage=stage))[1]
    env.step(torch.zeros(8, 2, env.act_size))
    assert len(calls) == env.substeps and all((c == helped).all() for c in calls)
    assert sorted(steps) == [1] * env.substeps + [env.substeps]
    root = env._body_idx[:, 0]  # and help was applied
    assert np.abs(env.xfrc[helped][:, root]).max() > 0.0
