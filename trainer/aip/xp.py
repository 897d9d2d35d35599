"""numpy or torch, one rule definition for both: the CPU backend runs the rules (falls, hits,
strikes, the partners' drive, the balance assist and the tracker's reward and terminations) on
numpy arrays, the warp backend on torch tensors on its device (aip.warp_env, aip.tracker.warp).

Only what the rules need, each helper taking the array it works on and answering in its kind;
host constants (model sizes, masks) are moved next to a tensor with `like`. The quaternion
helpers hand numpy arrays to aip.motion.rotations itself (numpy results unchanged bit for bit)
and do the same arithmetic in the same order on tensors.
"""

from __future__ import annotations

import numpy as np
import torch

from aip.motion import rotations as rot


def ns(x):
    """The array namespace of x: torch for tensors, numpy otherwise."""
    return torch if isinstance(x, torch.Tensor) else np


def like(a, ref):
    """Constant a (numpy or scalar) as an array of ref's kind (and device, dtype for floats)."""
    if not isinstance(ref, torch.Tensor):
        return a
    t = torch.as_tensor(a, device=ref.device)
    return t.to(ref.dtype) if t.is_floating_point() else t


def norm(x):
    """Euclidean norm over the last axis."""
    if isinstance(x, torch.Tensor):
        return torch.linalg.vector_norm(x, dim=-1)
    return np.linalg.norm(x, axis=-1)


def flip1(x):
    """x with axis 1 reversed (the fighter axis of two fighters)."""
    return x.flip(1) if isinstance(x, torch.Tensor) else x[:, ::-1]


def clip(x, lo, hi):
    """x clipped to [lo, hi] (scalars or arrays broadcasting with x)."""
    if isinstance(x, torch.Tensor):
        if isinstance(lo, (int, float)) and isinstance(hi, (int, float)):
            return torch.clamp(x, lo, hi)  # scalar bounds: no constant to copy to the device
        return torch.clamp(x, like(lo, x), like(hi, x))
    return np.clip(x, lo, hi)


def amax(x, axis: int = -1):
    """Largest value along axis."""
    return x.amax(axis) if isinstance(x, torch.Tensor) else x.max(axis)


def maximum(x, c):
    """Element-wise max of x and scalar c."""
    return torch.clamp(x, min=c) if isinstance(x, torch.Tensor) else np.maximum(x, c)


def minimum(x, c):
    """Element-wise min of x and scalar c."""
    return torch.clamp(x, max=c) if isinstance(x, torch.Tensor) else np.minimum(x, c)


def zeros(shape, ref):
    """Zeros of shape: float64 numpy for numpy ref, ref's dtype and device for a tensor."""
    if isinstance(ref, torch.Tensor):
        return torch.zeros(shape, dtype=ref.dtype, device=ref.device)
    return np.zeros(shape)


# --- quaternions (w first, MuJoCo's conventions: aip.motion.rotations) -------------------------


def quat_mul(a, b):
    """Hamilton product a b (R(a) R(b))."""
    if not isinstance(a, torch.Tensor):
        return rot.quat_mul(a, b)
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    return torch.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        -1,
    )


def quat_conj(q):
    if not isinstance(q, torch.Tensor):
        return rot.quat_conj(q)
    return torch.cat([q[..., :1], -q[..., 1:]], -1)  # q * (1, -1, -1, -1), no host constant to send


def quat_rotate(q, v):
    """v (..., 3) rotated by the unit quaternions q (..., 4): body frame to world."""
    if not isinstance(q, torch.Tensor):
        return rot.quat_rotate(q, v)
    vq = torch.cat([v.new_zeros(v.shape[:-1] + (1,)), v], -1)
    return quat_mul(quat_mul(q, vq), quat_conj(q))[..., 1:]


def quat_to_rotvec(q):
    """Rotation vector (axis * angle, angle in [0, pi]) of a unit quaternion."""
    if not isinstance(q, torch.Tensor):
        return rot.quat_to_rotvec(q)
    q = torch.where(q[..., :1] < 0, -q, q)
    s = norm(q[..., 1:])
    angle = 2.0 * torch.atan2(s, q[..., 0])
    # angle / sin(angle / 2), with its limit 2 at angle 0
    scale = torch.where(s > 1e-9, angle / torch.clamp(s, min=1e-12), 2.0)
    return q[..., 1:] * scale[..., None]


def quat_diff_local(a, b):
    """Rotation vector w, in a's local frame, with b = a * exp(w)."""
    if not isinstance(a, torch.Tensor):
        return rot.quat_diff_local(a, b)
    return quat_to_rotvec(quat_mul(quat_conj(a), b))
