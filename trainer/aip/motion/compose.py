"""Two-actor interaction clips composed from single-actor clips (no real sparring capture exists).

Each pair takes a window of one clip for red and a window of another (or a mirrored copy) for
blue and places both with one rigid transform each (a turn about z and a shift on the floor),
so every actor's own motion, foot contacts and foot sliding stay exactly those of its source:

- red is moved so its mean root position is the origin and its mean heading +x;
- blue is turned so its mean heading is -x and moved so its mean root position is
  `distance_m` ahead of red's, then pushed back or forward so that the per-frame root distance
  stays inside [distance_min_m, distance_max_m];
- among all blue windows (every `step_s` seconds of every candidate clip), the one kept meets
  the distance band and the facing limit on every frame and scores best on timing: frames where
  one fighter punches while the other guards or steps back count for, frames where both punch
  at once count against.

Every composed clip says so in its metadata (`composed: true`, both sources, transforms).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aip.motion import rotations as rot
from aip.motion.clip import MotionClip, PairClip
from aip.motion.quality import facing_errors


@dataclass(frozen=True)
class ComposeConfig:
    window_s: float = 6.0
    """Longest composed pair; red clips longer than this are cut into windows."""
    min_window_s: float = 1.5
    """Shortest composed pair."""
    distance_m: float = 1.6
    """Target mean root distance."""
    distance_min_m: float = 1.2
    distance_max_m: float = 2.4
    facing_max_deg: float = 60.0
    """Largest heading error of either fighter toward the other, on any frame."""
    step_s: float = 0.25
    """Spacing of the blue window start times tried."""
    exchanges: bool = True
    """Also compose exchange pairs (aip.motion.exchange): every attack of the single-actor set
    against a defender window that meets it, at the distance the punch needs."""


def _mean_heading(clip: MotionClip) -> float:
    yaw = rot.heading_yaw(clip.root_quat)
    return float(np.arctan2(np.sin(yaw).mean(), np.cos(yaw).mean()))


def place(clip: MotionClip, yaw: float, shift_xy: np.ndarray, pivot_xy: np.ndarray) -> MotionClip:
    """The clip turned by `yaw` about z through `pivot_xy`, then shifted by `shift_xy`."""
    q = clip.qpos.copy()
    c, s = np.cos(yaw), np.sin(yaw)
    rel = q[:, :2] - pivot_xy
    q[:, 0] = c * rel[:, 0] - s * rel[:, 1] + pivot_xy[0] + shift_xy[0]
    q[:, 1] = s * rel[:, 0] + c * rel[:, 1] + pivot_xy[1] + shift_xy[1]
    q[:, 3:7] = rot.quat_mul(np.broadcast_to(rot.yaw_quat(np.array(yaw)), q[:, 3:7].shape), q[:, 3:7])
    return MotionClip(clip.name, clip.fps, q, dict(clip.meta), clip.labels)


def _canonical(clip: MotionClip) -> tuple[MotionClip, float]:
    """Mean root at the origin, mean heading +x."""
    yaw = -_mean_heading(clip)
    mean = clip.root_pos[:, :2].mean(axis=0)
    return place(clip, yaw, -mean, mean), yaw


def _labels(clip: MotionClip) -> np.ndarray:
    return clip.labels if clip.labels is not None else np.full(clip.num_frames, "guard")


def timing_score(red: MotionClip, blue: MotionClip) -> float:
    """Per frame: +1 when one punches while the other guards or retreats, -1 when both punch."""
    r, b = _labels(red).astype(str), _labels(blue).astype(str)
    r_punch, b_punch = np.char.startswith(r, "punch"), np.char.startswith(b, "punch")
    r_def = (r == "guard") | (r == "step_back")
    b_def = (b == "guard") | (b == "step_back")
    return float(np.mean((r_punch & b_def) | (b_punch & r_def)) - np.mean(r_punch & b_punch))


def _try_pair(red: MotionClip, blue_window: MotionClip, config: ComposeConfig):
    """Blue placed facing red; None unless distance band and facing limit hold on every frame."""
    yaw_b = np.pi - _mean_heading(blue_window)
    mean_b = blue_window.root_pos[:, :2].mean(axis=0)
    blue = place(blue_window, yaw_b, np.array([config.distance_m, 0.0]) - mean_b, mean_b)
    pair = PairClip("candidate", red.fps, (red, blue))
    dist, err = facing_errors(pair)
    # Slide blue along x to centre the distance range inside the band, if it fits.
    span_lo, span_hi = config.distance_min_m - dist.min(), config.distance_max_m - dist.max()
    if span_lo > span_hi:
        return None
    shift = float(np.clip(0.0, span_lo, span_hi))  # the smallest shift into the band
    if shift:
        blue = place(blue, 0.0, np.array([shift, 0.0]), np.zeros(2))
        pair = PairClip("candidate", red.fps, (red, blue))
        dist, err = facing_errors(pair)
    if dist.min() < config.distance_min_m or dist.max() > config.distance_max_m:
        return None
    if err.max() > config.facing_max_deg:
        return None
    return blue, yaw_b, shift


def compose_pairs(clips: list[MotionClip], config: ComposeConfig = ComposeConfig()) -> list[PairClip]:
    """Pairs with every window of every clip as red, each against its best partner."""
    if not clips:
        return []
    fps = clips[0].fps
    if any(c.fps != fps for c in clips):
        raise ValueError("compose_pairs: all clips must share one frame rate (resample them)")
    partners = clips + [c.mirrored() for c in clips]
    pairs = []
    for red_src in clips:
        n_windows = max(1, int(np.ceil(red_src.duration_s / config.window_s)))
        length = red_src.duration_s / n_windows
        if length < config.min_window_s:
            continue
        for w in range(n_windows):
            red_win = red_src.slice(w * length, (w + 1) * length)
            red, red_yaw = _canonical(red_win)
            best = None
            for partner in partners:
                if partner.meta.get("source_file") == red_src.meta.get("source_file") and \
                        partner.name.removesuffix("_mirror") == red_src.name:
                    continue  # never spar against yourself
                if partner.duration_s < red.duration_s:
                    continue
                for start in np.arange(0.0, partner.duration_s - red.duration_s + 1e-9, config.step_s):
                    blue_win = partner.slice(start, start + red.duration_s)
                    if blue_win.num_frames != red.num_frames:
                        continue
                    placed = _try_pair(red, blue_win, config)
                    if placed is None:
                        continue
                    score = timing_score(red, placed[0])
                    if best is None or score > best[0]:
                        best = (score, placed, partner, start)
            if best is None:
                continue
            score, (blue, blue_yaw, shift), partner, start = best
            name = f"pair_{red_src.name}_{w}"
            meta = {
                "composed": True,
                "captured": False,
                "method": "aip.motion.compose: rigid placement of two single-actor windows",
                "red": {"clip": red_src.name, "time_range_s": red_win.meta.get("time_range_s"),
                        "yaw_rad": round(float(red_yaw), 4)},
                "blue": {"clip": partner.name, "time_range_s": blue.meta.get("time_range_s"),
                         "mirrored": bool(partner.meta.get("mirrored", False)),
                         "yaw_rad": round(float(blue_yaw), 4), "shift_m": round(float(shift), 3),
                         "window_start_s": round(float(start), 3)},
                "timing_score": round(score, 3),
                "licence": sorted({red_src.meta.get("licence", "?"), partner.meta.get("licence", "?")}),
                "attribution": sorted({a for a in (red_src.meta.get("attribution"), partner.meta.get("attribution")) if a}),
            }  # fmt: skip
            for actor in (red, blue):
                actor.meta["composed"] = True
            pairs.append(PairClip(name, fps, (red, blue), meta))
    return pairs
