"""Rotation helpers on numpy arrays (batched over leading axes). Quaternions are w-first.

Conventions match MuJoCo: `quat_mul(a, b)` applies b first in a's frame (R(a) R(b)), a free
joint's angular velocity is expressed in the body's local frame, and `quat_diff_local(a, b)`
is MuJoCo's `mju_subQuat(b, a)`: the rotation vector w with b = a * exp(w).
"""

from __future__ import annotations

import numpy as np

AXIS_INDEX = {"x": 0, "y": 1, "z": 2}


def normalize(v: np.ndarray, eps: float = 1e-12) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, eps)


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_conj(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_canonical(q: np.ndarray) -> np.ndarray:
    """Same rotation with w >= 0."""
    return np.where(q[..., :1] < 0, -q, q)


def quat_from_axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    axis = normalize(np.asarray(axis, dtype=float))
    half = 0.5 * np.asarray(angle, dtype=float)[..., None]
    return np.concatenate([np.cos(half), np.sin(half) * axis], axis=-1)


def quat_to_rotvec(q: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle, angle in [0, pi]) of a unit quaternion."""
    q = quat_canonical(q)
    s = np.linalg.norm(q[..., 1:], axis=-1)
    angle = 2.0 * np.arctan2(s, q[..., 0])
    # angle / sin(angle / 2), with its limit 2 at angle 0.
    scale = np.where(s > 1e-9, angle / np.maximum(s, 1e-12), 2.0)
    return q[..., 1:] * scale[..., None]


def rotvec_to_quat(v: np.ndarray) -> np.ndarray:
    angle = np.linalg.norm(v, axis=-1)
    half = 0.5 * angle
    scale = np.where(angle > 1e-9, np.sin(half) / np.maximum(angle, 1e-12), 0.5)
    return np.concatenate([np.cos(half)[..., None], v * scale[..., None]], axis=-1)


def quat_diff_local(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation vector w, in a's local frame, with b = a * exp(w)."""
    return quat_to_rotvec(quat_mul(quat_conj(a), b))


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    q = normalize(q)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


def mat_to_quat(m: np.ndarray) -> np.ndarray:
    """Unit quaternion (w >= 0) of rotation matrices, robust for every angle."""
    m = np.asarray(m, dtype=float)
    # Pick, per matrix, the largest of 4 candidate denominators (Shepperd's method).
    t = np.stack(
        [
            1 + m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2],
            1 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2],
            1 - m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2],
            1 - m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2],
        ],
        axis=-1,
    )
    k = np.argmax(t, axis=-1)
    r = np.sqrt(np.maximum(np.take_along_axis(t, k[..., None], -1)[..., 0], 1e-12))
    m21_m12, m02_m20, m10_m01 = m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]
    m21p12, m02p20, m10p01 = m[..., 2, 1] + m[..., 1, 2], m[..., 0, 2] + m[..., 2, 0], m[..., 1, 0] + m[..., 0, 1]
    cands = np.stack(
        [
            np.stack([r, m21_m12 / r, m02_m20 / r, m10_m01 / r], -1),
            np.stack([m21_m12 / r, r, m10p01 / r, m02p20 / r], -1),
            np.stack([m02_m20 / r, m10p01 / r, r, m21p12 / r], -1),
            np.stack([m10_m01 / r, m02p20 / r, m21p12 / r, r], -1),
        ],
        axis=-2,
    )
    q = 0.5 * np.take_along_axis(cands, k[..., None, None], -2)[..., 0, :]
    return quat_canonical(normalize(q))


def axis_rotation(axis: str, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices about a principal axis "x", "y" or "z"."""
    angle = np.asarray(angle, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(angle), np.zeros_like(angle)
    if axis == "x":
        rows = [[one, zero, zero], [zero, c, -s], [zero, s, c]]
    elif axis == "y":
        rows = [[c, zero, s], [zero, one, zero], [-s, zero, c]]
    elif axis == "z":
        rows = [[c, -s, zero], [s, c, zero], [zero, zero, one]]
    else:
        raise ValueError(f"axis must be x, y or z, got {axis!r}")
    return np.stack([np.stack(r, -1) for r in rows], -2)


def euler_to_mat(order: str, angles: np.ndarray) -> np.ndarray:
    """Intrinsic rotation R = R_order[0](a0) R_order[1](a1) R_order[2](a2) (BVH channel order)."""
    out = None
    for k, axis in enumerate(order):
        r = axis_rotation(axis, angles[..., k])
        out = r if out is None else out @ r
    return out


def mat_to_euler(order: str, m: np.ndarray) -> np.ndarray:
    """Angles (a0, a1, a2) with R = R_order[0](a0) R_order[1](a1) R_order[2](a2).

    `order` names three distinct axes (e.g. "zyx", "yxz"); the middle angle is in [-pi/2, pi/2].
    At the gimbal singularity (middle angle +-pi/2) the third angle is set to 0.
    """
    i, j, k = (AXIS_INDEX[a] for a in order)
    if len({i, j, k}) != 3:
        raise ValueError(f"order must name three distinct axes, got {order!r}")
    # Sign of the permutation: +1 for cyclic (xyz, yzx, zxy), -1 otherwise.
    sign = 1.0 if (j - i) % 3 == 1 else -1.0
    # For R = Ri(a) Rj(b) Rk(c): R[i, k] = sign * sin(b); R[j, k], R[k, k], R[i, j], R[i, i].
    sb = np.clip(sign * m[..., i, k], -1.0, 1.0)
    b = np.arcsin(sb)
    cb = np.cos(b)
    regular = cb > 1e-6
    a = np.where(regular, np.arctan2(-sign * m[..., j, k], m[..., k, k]), 0.0)
    c = np.where(regular, np.arctan2(-sign * m[..., i, j], m[..., i, i]), 0.0)
    # Singular: R = Ri(a +- c) Rj(+-pi/2); put it all in a.
    a_sing = np.arctan2(sign * m[..., k, j], m[..., j, j])
    a = np.where(regular, a, a_sing)
    return np.stack([a, b, c], axis=-1)


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles into (-pi, pi]."""
    return np.pi - np.mod(np.pi - a, 2 * np.pi)


def mat_to_euler_continuous(
    order: str, m: np.ndarray, lo: np.ndarray, hi: np.ndarray, range_weight: float = 4.0
) -> np.ndarray:
    """Euler angles over time (T, 3), choosing per frame between the two solutions
    (a, b, c) and (a + pi, pi - b, c + pi), and per angle between whole-turn shifts of it, the
    one that is least outside [lo, hi] (weighted) and then closest to the previous frame.
    Avoids the jumps a plain decomposition makes near its singularity, and the whole turns a
    pure unwrap keeps after passing through it (an ankle 360 degrees off, then clamped).
    """
    prim = mat_to_euler(order, m)
    alt = wrap_angle(prim + np.array([np.pi, 0.0, np.pi]))
    alt[:, 1] = wrap_angle(np.pi - prim[:, 1])
    out = np.empty_like(prim)
    turns = 2 * np.pi * np.array([-1.0, 0.0, 1.0])[:, None]

    def outside(c):
        return np.maximum(c - hi, 0.0) + np.maximum(lo - c, 0.0)

    prev = None
    for t in range(len(prim)):
        best, best_cost = None, np.inf
        for cand in (prim[t], alt[t]):
            if prev is None:
                cost = range_weight * outside(cand).sum() + 1e-3 * np.sum(np.abs(cand))
            else:
                # each angle: the shift nearest the previous frame, or a turn either side of it
                near = cand - 2 * np.pi * np.round((cand - prev) / (2 * np.pi))
                shifts = near[None] + turns  # (3 shifts, 3 angles)
                per = range_weight * outside(shifts) + np.abs(shifts - prev)
                pick = per.argmin(axis=0)
                cand = shifts[pick, np.arange(3)]
                cost = per[pick, np.arange(3)].sum()
            if cost < best_cost:
                best, best_cost = cand, cost
        out[t] = prev = best
    return out


def quat_slerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spherical interpolation from a (t=0) to b (t=1), along the short arc."""
    t = np.asarray(t, dtype=float)[..., None]
    dot = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(dot < 0, -b, b)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin = np.sin(theta)
    near = sin < 1e-6
    wa = np.where(near, 1 - t, np.sin((1 - t) * theta) / np.where(near, 1.0, sin))
    wb = np.where(near, t, np.sin(t * theta) / np.where(near, 1.0, sin))
    return normalize(wa * a + wb * b)


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """v (..., 3) rotated by the unit quaternions q (..., 4, wxyz): body frame to world."""
    vq = np.concatenate([np.zeros(v.shape[:-1] + (1,)), v], -1)
    return quat_mul(quat_mul(q, vq), quat_conj(q))[..., 1:]


def yaw_quat(yaw: np.ndarray) -> np.ndarray:
    """Rotation about world z."""
    return quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), yaw)


def heading_yaw(q: np.ndarray) -> np.ndarray:
    """Yaw of the body's forward (+x) axis projected on the floor."""
    fwd = quat_to_mat(q)[..., :, 0]
    return np.arctan2(fwd[..., 1], fwd[..., 0])
