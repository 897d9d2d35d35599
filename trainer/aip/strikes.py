"""Punches and hits, measured on the glove and target geoms of the arena.

One rule for the trainer's strike and hit task terms and the evaluation's hit figures, and the
same rule as the demo's bout logic: a hit is a glove touching the opponent's head or torso while
closing on it faster than a speed threshold. Plain numpy on gathered geom poses (the copies'
axis first, then the fighter axis), so that it can be tested without a simulator.

    strike(f)  = max over f's gloves of clip(v / v_max, 0, 1) * fade(d)
                 v: the glove's velocity relative to f's own root, along the line to the
                 opponent's head; d: the glove's distance to that head;
                 fade(d) = exp(-max(0, d - reach)^2 / (2 * 0.3^2))
    hit(f)     = some glove of f is within `margin` of the surface of the opponent's head or
                 torso and closes on it faster than `hit_speed` (glove velocity minus the
                 target's, along the line between them)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FADE_SIGMA_M = 0.3


@dataclass
class GeomPoses:
    """Where the striking and struck geoms are at one instant, for n copies and F fighters."""

    root: np.ndarray  # (n, F, 3) root body position
    glove: np.ndarray  # (n, F, G, 3) glove centres
    target: np.ndarray  # (n, F, T, 3) target geom centres (head first)
    target_axis: np.ndarray  # (n, F, T, 3) each target's local z axis (a capsule's axis)


@dataclass(frozen=True)
class StrikeGeometry:
    """Shapes of the gloves and targets (spheres and capsules), the same for every fighter."""

    glove_radius: np.ndarray  # (G,)
    target_radius: np.ndarray  # (T,)
    target_half_length: np.ndarray  # (T,) 0 for spheres


def opponent(x: np.ndarray) -> np.ndarray:
    """The other fighter's rows along the fighter axis (axis 1) of a two-fighter array."""
    return x[:, ::-1]


def strike_speed(before: GeomPoses, after: GeomPoses, dt: float, v_max: float, reach: float):
    """(n, F) the strike term in [0, 1] (module doc)."""
    head0 = opponent(before.target)[:, :, :1]  # (n, F, 1, 3)
    to_head = head0 - before.glove  # (n, F, G, 3)
    dist = np.linalg.norm(to_head, axis=-1)
    own = (after.glove - after.root[:, :, None]) - (before.glove - before.root[:, :, None])
    speed = (own / dt * to_head).sum(-1) / np.maximum(dist, 1e-6)
    fade = np.exp(-np.maximum(dist - reach, 0.0) ** 2 / (2 * FADE_SIGMA_M**2))
    return (np.clip(speed / v_max, 0.0, 1.0) * fade).max(-1)


def closest_on_targets(p: np.ndarray, poses: GeomPoses, geo: StrikeGeometry) -> np.ndarray:
    """(n, F, G, T, 3) the point of each opponent target's axis segment closest to each glove
    centre p (n, F, G, 3)."""
    centre = opponent(poses.target)[:, :, None]  # (n, F, 1, T, 3)
    axis = opponent(poses.target_axis)[:, :, None]
    along = ((p[:, :, :, None] - centre) * axis).sum(-1, keepdims=True)
    half = geo.target_half_length[:, None]
    return centre + np.clip(along, -half, half) * axis


def hits(before: GeomPoses, after: GeomPoses, geo: StrikeGeometry, dt: float, speed: float,
         margin: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    """(n, F) whether fighter f lands a hit in this step, and (n, F) the fastest closing speed
    of f's touching gloves (0 where none touches)."""
    c1 = closest_on_targets(after.glove, after, geo)  # (n, F, G, T, 3)
    gap_vec = c1 - after.glove[:, :, :, None]
    gap_len = np.linalg.norm(gap_vec, axis=-1)
    touching = gap_len - geo.glove_radius[:, None] - geo.target_radius < margin
    v_glove = (after.glove - before.glove)[:, :, :, None] / dt
    v_target = (opponent(after.target) - opponent(before.target))[:, :, None] / dt
    closing = ((v_glove - v_target) * gap_vec).sum(-1) / np.maximum(gap_len, 1e-6)
    closing = np.where(touching, closing, 0.0).max(axis=(-1, -2))
    return closing > speed, np.maximum(closing, 0.0)
