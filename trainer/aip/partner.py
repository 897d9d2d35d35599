"""Partners: training episodes in which one fighter does not act but is moved like the demo's
puppet.

Trained only against each other, two policies can learn an exchange that works only against
each other: in ours each leaned toward the other, expecting it to come in. The player's puppet
does not, and such a policy falls there (the runtime's `spar_bench` counts it: about 20
knockdowns a minute against a puppet that only stands in guard, none in watch mode). So in a
fraction `env.partner_frac` of the episodes one fighter, drawn at random, is a partner: it plays
the single-actor clips (the material the puppet's clips are cut from) on from a drawn frame,
placed where it stands, turned to face the opponent as the demo's auto-face turns the player,
with the next clip starting where the last one ended. It follows its clip as the runtime's
physical puppet drive does (`PuppetDrive::kPhysical` in godot_plugin/src/core/arena.cpp, the same
gains): its actuators track the clip's joint angles, gravity is cancelled on its bodies and a
bounded spring-damper pulls its pelvis toward the clip's root. Here that happens once per policy
step (forces held over the physics steps between), at runtime once per physics step. Without
single-actor clips (`ResetPool.single_next` None) a partner holds its starting pose.

A partner's steps are not data for its own policy or discriminators: `EnvState.acting` says
which fighters acted, and the agent leaves the others out of its PPO batch, its replay buffers and
its observation normalisers.
"""

from __future__ import annotations

import numpy as np

from aip.motion import rotations as rot

# The runtime's PuppetDriveGains (godot_plugin/src/core/arena.h).
ROOT_HZ = 3.0  # natural frequency of the root spring: stiffness M (2 pi f)^2
DAMPING_RATIO = 1.0
MAX_FORCE_G = 1.0  # the spring's force is at most this many times the fighter's weight
TURN_RADIUS_M = 0.2  # rotation gains and torque cap: the linear ones times r^2 and r
MAX_LAG_M = 0.25  # a target pulled farther than this from the body waits for it
# The demo's auto-face (demo_project/scenes/player_input.gd): turn rate 3 x heading error, capped.
TURN_GAIN = 3.0
MAX_TURN_RAD_S = 2.5


def _cap(v: np.ndarray, most: float) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v * np.minimum(1.0, most / np.maximum(n, 1e-12))


def root_wrench(
    pos: np.ndarray,
    quat: np.ndarray,
    lin_vel: np.ndarray,
    ang_vel_local: np.ndarray,
    target_pos: np.ndarray,
    target_quat: np.ndarray,
    mass: float,
    gravity: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(k, 3) world force and (k, 3) world torque pulling root bodies at rest toward targets.

    pos, target_pos (k, 3); quat, target_quat (k, 4) wxyz; lin_vel world (k, 3); ang_vel_local
    (k, 3) in the body frame (MuJoCo's free joint); mass of the whole fighter; gravity > 0."""
    omega = 2 * np.pi * ROOT_HZ
    kp, kd = mass * omega**2, 2 * DAMPING_RATIO * mass * omega
    r2 = TURN_RADIUS_M**2
    most = MAX_FORCE_G * mass * gravity
    force = kp * (target_pos - pos) - kd * lin_vel
    turn = rot.quat_diff_local(quat, target_quat)  # the turn from body to target, body frame
    torque_local = r2 * (kp * turn - kd * ang_vel_local)
    torque = rot.quat_rotate(quat, torque_local)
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
