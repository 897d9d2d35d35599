"""Partners: training episodes in which one fighter does not act but is moved like the demo's
puppet.

Trained only against each other, two policies can learn an exchange that works only against
each other: in ours each leaned toward the other, expecting it to come in. The player's puppet
does not, and such a policy falls there (the runtime's `spar_bench` counts it: about 20
knockdowns a minute against a puppet that only stands in guard, none in watch mode). So in a
fraction `env.partner_frac` of the episodes one fighter, drawn at random, is a partner: it plays
the single-actor clips (the material the puppet's clips are cut from) on from a drawn frame,
placed where it stands, turned to face the opponent as the demo's auto-face turns the player,
with the next clip starting where the last one ended. It follows its clip by the runtime's
physical puppet drive (`PuppetDrive::kPhysical`, `puppet_root_wrench` in
godot_plugin/src/core/rules.h; one definition in docs/rules.md, the constants of aip.rules, the
PuppetDriveParity test): its actuators track the clip's joint angles, gravity is cancelled on its
bodies and a bounded spring-damper pulls its pelvis toward the clip's root, recomputed before
every physics step as at runtime. The targets are the data's frames at the policy rate, held
over each policy step (the runtime's clip player moves its target every physics step). Without
single-actor clips (`ResetPool.single_next` None) a partner holds its starting pose.

A partner's steps are not data for its own policy or discriminators: `EnvState.acting` says
which fighters acted, and the agent leaves the others out of its PPO batch, its replay buffers and
its observation normalisers.

`root_wrench` takes numpy arrays (the CPU backend) or torch tensors (the warp backend, on its
device) through aip.xp; `face` and `hold_within` move the partners' targets on the host, numpy only.
"""

from __future__ import annotations

import numpy as np

from aip import rules, xp
from aip.motion import rotations as rot

# The drive's constants (aip.rules, the runtime's PuppetDriveGains defaults).
ROOT_HZ = rules.PUPPET_ROOT_HZ
DAMPING_RATIO = rules.PUPPET_DAMPING_RATIO
MAX_FORCE_G = rules.PUPPET_MAX_FORCE_G
TURN_RADIUS_M = rules.PUPPET_TURN_RADIUS_M
MAX_LAG_M = rules.PUPPET_MAX_LAG_M
# Auto-face (aip.rules; the runtime's command players and the demo's player input turn the same way).
TURN_GAIN = rules.FACE_GAIN
MAX_TURN_RAD_S = rules.FACE_MAX_RAD_S


def _cap(v, most: float):
    """v scaled down to a norm of at most `most` (numpy or torch)."""
    n = xp.norm(v)[..., None]
    return v * xp.minimum(most / xp.maximum(n, 1e-12), 1.0)


def root_wrench(
    pos,
    quat,
    lin_vel,
    ang_vel_local,
    target_pos,
    target_quat,
    mass: float,
    gravity: float,
    target_lin_vel=None,
    target_ang_vel_local=None,
):
    """(k, 3) world force and (k, 3) world torque pulling root bodies toward targets
    (docs/rules.md; the runtime's puppet_root_wrench):

        force  = cap(kp (x* - x) + kd (v* - v), MAX_FORCE_G M g)
        torque = cap(r^2 (kp R(q) log(q^-1 q*) + kd (w*_world - w_world)), MAX_FORCE_G M g r)

    pos, target_pos (k, 3); quat, target_quat (k, 4) wxyz; lin_vel, target_lin_vel world (k, 3);
    ang_vel_local, target_ang_vel_local (k, 3) in their own body frames (MuJoCo's free joint);
    target velocities None: at rest; mass of the whole fighter; gravity > 0. numpy arrays or torch
    tensors (one device and dtype), answered in their kind."""
    X = xp.ns(pos)
    omega = 2 * np.pi * ROOT_HZ
    kp, kd = mass * omega**2, 2 * DAMPING_RATIO * mass * omega
    r2 = TURN_RADIUS_M**2
    most = MAX_FORCE_G * mass * gravity
    v_target = X.zeros_like(lin_vel) if target_lin_vel is None else target_lin_vel
    force = kp * (target_pos - pos) + kd * (v_target - lin_vel)
    turn = xp.quat_rotate(quat, xp.quat_diff_local(quat, target_quat))  # body to target, world
    w = xp.quat_rotate(quat, ang_vel_local)
    w_target = (
        X.zeros_like(w) if target_ang_vel_local is None else xp.quat_rotate(target_quat, target_ang_vel_local)
    )
    torque = r2 * (kp * turn + kd * (w_target - w))
    return _cap(force, most), _cap(torque, most * TURN_RADIUS_M)


def face(target_quat: np.ndarray, pos: np.ndarray, opponent_pos: np.ndarray, dt: float):
    """target_quat turned about z toward the opponent by at most the auto-face rate for dt."""
    wanted = np.arctan2(opponent_pos[:, 1] - pos[:, 1], opponent_pos[:, 0] - pos[:, 0])
    error = rot.wrap_angle(wanted - rot.heading_yaw(target_quat))
    turn = np.clip(TURN_GAIN * error, -MAX_TURN_RAD_S, MAX_TURN_RAD_S) * dt
    q = rot.quat_mul(rot.yaw_quat(turn), target_quat)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def hold_within(target_xy: np.ndarray, body_xy: np.ndarray) -> np.ndarray:
    """target_xy moved toward body_xy so that it is at most MAX_LAG_M away."""
    gap = target_xy - body_xy
    n = np.linalg.norm(gap, axis=-1, keepdims=True)
    return body_xy + gap * np.minimum(1.0, MAX_LAG_M / np.maximum(n, 1e-12))
