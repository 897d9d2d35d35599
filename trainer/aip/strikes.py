"""Punches and hits, measured on the glove and target geoms of the arena.

The hit rule is one of the rules trainer and runtime both implement (docs/rules.md): this module
is the trainer's side, `Arena::detect_hits` with `glove_touch` (godot_plugin/src/core/rules.h)
the runtime's, held equal by the HitRuleParity test; the constants are aip.rules'. numpy (CPU backend) or torch
(warp backend, aip.xp) on gathered geom poses (the copies' axis first, then the fighter axis), evaluated at the end of
every policy step on the poses then and at the end of the step before:

    touch(g, b)  glove g of fighter f and a target body b of the opponent (the head and torso
                 bodies: every geom of aip:head_body and aip:torso_bodies) touch when the
                 surfaces of g and of one of b's geoms are closer than HIT_TOUCH_MARGIN_M; the
                 touch's closing speed is the fastest, over b's touching geoms, of the glove's
                 velocity relative to the geom's centre along the line from the glove's centre to
                 the nearest point of the geom's axis segment (velocities: finite differences
                 over the policy step)
    hit(g, b)    touch(g, b) has begun since the last evaluation and closes at HIT_SPEED_M_S or
                 faster: a touch scores once, when it begins (a glove resting on the head scores
                 nothing more; one that starts slowly and then pushes scores nothing)

and, for the optional task terms,

    strike(f)  = max over f's gloves of clip(v / v_max, 0, 1) * fade(d)
                 v: the glove's velocity relative to f's own root, along the line to the
                 opponent's head; d: the glove's distance to that head;
                 fade(d) = exp(-max(0, d - reach)^2 / (2 * 0.3^2))
    pressing(f) = some touch of f's gloves closes at the hit speed or faster in this step
                 (the every-step hit term; not the rule's hits)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aip import rules, xp

FADE_SIGMA_M = 0.3


@dataclass
class GeomPoses:
    """Where the striking and struck geoms are at one instant, for n copies and F fighters."""

    root: np.ndarray  # (n, F, 3) root body position
    glove: np.ndarray  # (n, F, G, 3) glove centres
    target: np.ndarray  # (n, F, T, 3) target geom centres (the head's first)
    target_axis: np.ndarray  # (n, F, T, 3) each target's local z axis (a capsule's axis)


@dataclass(frozen=True)
class StrikeGeometry:
    """Shapes of the gloves and targets, the same for every fighter: spheres and capsules (other
    shapes count as the sphere of their bounding radius)."""

    glove_radius: np.ndarray  # (G,)
    target_radius: np.ndarray  # (T,)
    target_half_length: np.ndarray  # (T,) 0 for spheres
    target_body: np.ndarray | None = None  # (T,) which target body each geom belongs to (None: its own)

    def bodies(self) -> np.ndarray:
        """(T,) the target body index of each target geom, 0 .. num_bodies - 1."""
        if self.target_body is None:
            return np.arange(len(self.target_radius))
        return np.asarray(self.target_body)


def opponent(x: np.ndarray) -> np.ndarray:
    """The other fighter's rows along the fighter axis (axis 1) of a two-fighter array."""
    return xp.flip1(x)


def strike_speed(before: GeomPoses, after: GeomPoses, dt: float, v_max: float, reach: float):
    """(n, F) the strike term in [0, 1] (module doc)."""
    head0 = opponent(before.target)[:, :, :1]  # (n, F, 1, 3)
    to_head = head0 - before.glove  # (n, F, G, 3)
    dist = xp.norm(to_head)
    own = (after.glove - after.root[:, :, None]) - (before.glove - before.root[:, :, None])
    speed = (own / dt * to_head).sum(-1) / xp.maximum(dist, 1e-6)
    fade = xp.ns(dist).exp(-xp.maximum(dist - reach, 0.0) ** 2 / (2 * FADE_SIGMA_M**2))
    return xp.ns(dist).amax(xp.clip(speed / v_max, 0.0, 1.0) * fade, -1)


def closest_on_targets(p: np.ndarray, poses: GeomPoses, geo: StrikeGeometry) -> np.ndarray:
    """(n, F, G, T, 3) the point of each opponent target's axis segment closest to each glove
    centre p (n, F, G, 3)."""
    centre = opponent(poses.target)[:, :, None]  # (n, F, 1, T, 3)
    axis = opponent(poses.target_axis)[:, :, None]
    along = ((p[:, :, :, None] - centre) * axis).sum(-1, keepdims=True)
    half = xp.like(geo.target_half_length[:, None], along)
    return centre + xp.clip(along, -half, half) * axis


def touches(before: GeomPoses, after: GeomPoses, geo: StrikeGeometry, dt: float,
            margin: float = rules.HIT_TOUCH_MARGIN_M) -> tuple[np.ndarray, np.ndarray]:
    """(n, F, G, Tb) whether glove g of fighter f touches target body b of the opponent now, and
    (n, F, G, Tb) the touch's closing speed (0 where it does not touch); module doc."""
    c1 = closest_on_targets(after.glove, after, geo)  # (n, F, G, T, 3)
    gap_vec = c1 - after.glove[:, :, :, None]
    gap_len = xp.norm(gap_vec)
    touching = gap_len - xp.like(geo.glove_radius[:, None], gap_len) - xp.like(geo.target_radius, gap_len) < margin
    v_glove = (after.glove - before.glove)[:, :, :, None] / dt
    v_target = (opponent(after.target) - opponent(before.target))[:, :, None] / dt
    closing = ((v_glove - v_target) * gap_vec).sum(-1) / xp.maximum(gap_len, 1e-6)
    body, X = geo.bodies(), xp.ns(closing)
    per_body_touch, per_body_closing = [], []
    for b in range(int(body.max()) + 1):
        geoms = np.flatnonzero(body == b).tolist()  # host indices: no device sync in the torch case
        t, c = touching[..., geoms], closing[..., geoms]
        per_body_touch.append(t.any(-1))
        per_body_closing.append(X.amax(X.where(t, c, -np.inf), -1))
    touch = X.stack(per_body_touch, -1)
    return touch, X.where(touch, X.stack(per_body_closing, -1), 0.0)


def new_hits(touching: np.ndarray, closing: np.ndarray, touching_before: np.ndarray,
             speed: float = rules.HIT_SPEED_M_S) -> np.ndarray:
    """(n, F, G, Tb) the rule's hits: touches begun since the last evaluation that close at
    `speed` or faster."""
    return touching & ~touching_before & (closing >= speed)


def pressing(touching: np.ndarray, closing: np.ndarray, speed: float = rules.HIT_SPEED_M_S) -> np.ndarray:
    """(n, F) some touch of fighter f closes at `speed` or faster in this step."""
    return (touching & (closing >= speed)).any(-1).any(-1)
