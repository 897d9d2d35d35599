"""Balance assist: the game-side help the runtime can give a fighter on its policy
(`BalanceAssist` and `balance_torque` in godot_plugin/src/core/rules.h), implemented here too so
that a policy can be trained with the help it will have at runtime: one definition
(docs/rules.md), the constants of aip.rules, the BalanceAssistParity test.

While the fighter leans further than FREE_LEAN_DEG (its centre of mass off the midpoint of its
feet), an external torque on its root body cancels a fraction `strength` of gravity's toppling
moment beyond that lean and damps the root's tipping rate (only while it tips further). Within the
free lean, where a policy steps and punches, it does nothing; below strength 1 a fighter pushed or
thrown far enough still falls. Both sides apply it before every physics step, from the state then
(aip.env ArenaEnv._apply_help, core Arena::tick; aip.warp_env WarpArenaEnv._apply_help on the
warp backend's tensors, through aip.xp).
"""

from __future__ import annotations

import numpy as np

from aip import rules, xp

FREE_LEAN_DEG = rules.ASSIST_FREE_LEAN_DEG
DAMPING_RATIO = rules.ASSIST_DAMPING_RATIO


def balance_torque(com, support, quat, ang_vel_local, mass: float, gravity: float, strength: float):
    """(k, 3) world torque on the root bodies of k fighters.

    com, support (k, 3): centre of mass and the midpoint of the feet; quat (k, 4) wxyz and
    ang_vel_local (k, 3, body frame) of the root (MuJoCo's free joint); mass of the whole fighter;
    gravity > 0; strength in [0, 1]. numpy arrays (float64 out) or torch tensors (their dtype and
    device): every row is computed and the ones within the free lean masked to zero, so that the
    torch path has no data-dependent shapes (no device sync)."""
    X = xp.ns(com)
    out = xp.zeros(com.shape, com)
    if strength <= 0:
        return out
    d = com[:, 0:2] - support[:, 0:2]
    height = xp.maximum(com[:, 2] - support[:, 2], rules.ASSIST_MIN_HEIGHT_M)
    off = xp.norm(d)
    free = height * float(np.tan(np.radians(FREE_LEAN_DEG)))
    leaning = off > free
    if X is np and not leaning.any():
        return out
    # gravity's moment about the support of the weight's part beyond the free lean, about the
    # horizontal axis across the lean (off > free > 0 where it counts: the floor only guards 0 / 0)
    moment = strength * (off - free) * mass * gravity
    axis = X.stack([-d[:, 1], d[:, 0]], -1) / xp.maximum(off, 1e-12)[:, None]
    w = xp.quat_rotate(quat, ang_vel_local)
    tipping = (w[:, 0:2] * axis).sum(-1)
    # damping as for a pendulum of mass M and length h held by the stiffness s M g h
    c = 2 * DAMPING_RATIO * mass * height * X.sqrt(strength * gravity * height)
    torque = -moment - c * xp.maximum(tipping, 0.0)
    out[:, 0:2] = X.where(leaning[:, None], torque[:, None] * axis, 0.0)
    return out
