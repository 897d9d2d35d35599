"""numpy or torch, one rule definition for both: the CPU backend runs the rules (falls, hits,
strikes) on numpy arrays, the warp backend on torch tensors on its device (aip.warp_env).

Only what the rules need, each helper taking the array it works on and answering in its kind;
host constants (model sizes, masks) are moved next to a tensor with `like`.
"""

from __future__ import annotations

import numpy as np
import torch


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
        return torch.clamp(x, like(lo, x), like(hi, x))
    return np.clip(x, lo, hi)


def maximum(x, c):
    """Element-wise max of x and scalar c."""
    return torch.clamp(x, min=c) if isinstance(x, torch.Tensor) else np.maximum(x, c)
