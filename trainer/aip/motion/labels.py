"""Automatic per-frame segment labels from root and glove kinematics.

Labels: "punch_right", "punch_left", "step_forward", "step_back", "step_left", "step_right",
"guard". Measured in the boxer's heading frame (pelvis forward projected on the floor):

- punch: the glove is far from its shoulder (more than `PUNCH_EXTENSION` of the arm's reach) and
  well in front of it (`PUNCH_FORWARD_M`), in a run of far-glove frames that is a thrown punch,
  not a reach: the glove moved away from the shoulder faster than `PUNCH_SPEED_M_S` at some
  frame of the run (or within `PUNCH_PAD_S` before it) and came back (the run ends within
  `PUNCH_RETURN_S`, before the clip does). The label is widened by `PUNCH_PAD_S` on both sides
  so that the wind-up and the retraction belong to the punch.
- step: the root's horizontal speed, smoothed over `STEP_SMOOTH_S`, exceeds `STEP_SPEED_M_S`;
  the direction is the larger of its forward and sideways components.
- guard: everything else.

A punch wins over a step. Runs shorter than `MIN_RUN_S` take the label of the frames before.
The player's puppet reuses these labels to pick clips, so they are saved with every clip.
"""

from __future__ import annotations

import mujoco
import numpy as np

from aip import names
from aip.motion import rotations as rot
from aip.motion.clip import MotionClip
from aip.motion.quality import boxer_model
from aip.motion.retarget import true_runs

LABELS = ("guard", "step_forward", "step_back", "step_left", "step_right", "punch_right", "punch_left")
ARM_REACH_M = 0.28 + 0.25 + 0.05  # shoulder to glove centre, arm straight
PUNCH_EXTENSION = 0.82
PUNCH_FORWARD_M = 0.30
PUNCH_PAD_S = 0.1
# Thrown punches of this set extend at 2.4-4.1 m/s, slow reaches and held arms at most 0.4 m/s
# (docs/motion_data.md "Labels"); far-glove runs of punches last 0.17-0.43 s.
PUNCH_SPEED_M_S = 1.5
PUNCH_RETURN_S = 0.6
STEP_SPEED_M_S = 0.3
STEP_SMOOTH_S = 0.2
MIN_RUN_S = 0.1


def _smooth(x: np.ndarray, n: int) -> np.ndarray:
    if n <= 1:
        return x
    kernel = np.ones(n) / n
    pad = np.pad(x, ((n // 2, n - 1 - n // 2), (0, 0)), mode="edge")
    return np.stack([np.convolve(pad[:, k], kernel, "valid") for k in range(x.shape[1])], -1)


def _dilate(mask: np.ndarray, n: int) -> np.ndarray:
    out = mask.copy()
    for k in range(1, n + 1):
        out[k:] |= mask[:-k]
        out[:-k] |= mask[k:]
    return out


def arms(qpos: np.ndarray) -> np.ndarray:
    """(T, 2, 3): shoulder to glove centre (right, left) in the world of poses qpos (T, 35)."""
    model = boxer_model()
    data = mujoco.MjData(model)
    hands = [model.geom(g).id for g in names.GLOVE_GEOMS]
    shoulders = [model.body(b).id for b in ("right_upper_arm", "left_upper_arm")]
    out = np.empty((len(qpos), 2, 3))
    for t, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        out[t] = data.geom_xpos[hands] - data.xpos[shoulders]
    return out


def label_clip(clip: MotionClip) -> np.ndarray:
    """One label per frame (T,)."""
    T, fps = clip.num_frames, clip.fps
    yaw = rot.heading_yaw(clip.root_quat)
    fwd = np.stack([np.cos(yaw), np.sin(yaw)], -1)
    left = np.stack([-np.sin(yaw), np.cos(yaw)], -1)

    # Punches: reach frames of far-glove runs that went out fast and came back.
    arm = arms(clip.qpos)
    reach_m = np.linalg.norm(arm, axis=-1)
    extension = reach_m / ARM_REACH_M
    out_speed = np.gradient(reach_m, 1.0 / fps, axis=0) if T > 1 else np.zeros((T, 2))
    forward = np.einsum("tsk,tk->ts", arm[..., :2], fwd)
    reach = (extension > PUNCH_EXTENSION) & (forward > PUNCH_FORWARD_M)
    pad = round(PUNCH_PAD_S * fps)
    longest = round(PUNCH_RETURN_S * fps)
    punching = np.zeros((T, 2), bool)
    for k in range(2):
        for a, b in true_runs(extension[:, k] > PUNCH_EXTENSION):
            fast = out_speed[max(0, a - pad) : b, k].max() > PUNCH_SPEED_M_S
            back = b < T and b - a <= longest
            if fast and back:
                punching[a:b, k] = reach[a:b, k]
        punching[:, k] = _dilate(punching[:, k], pad)

    # Steps.
    vel = np.gradient(clip.root_pos[:, :2], 1.0 / fps, axis=0) if T > 1 else np.zeros((T, 2))
    vel = _smooth(vel, round(STEP_SMOOTH_S * fps))
    v_fwd, v_left = np.sum(vel * fwd, -1), np.sum(vel * left, -1)
    moving = np.hypot(v_fwd, v_left) > STEP_SPEED_M_S

    labels = np.full(T, "guard", dtype="<U12")
    sideways = np.abs(v_left) > np.abs(v_fwd)
    labels[moving & ~sideways & (v_fwd > 0)] = "step_forward"
    labels[moving & ~sideways & (v_fwd <= 0)] = "step_back"
    labels[moving & sideways & (v_left > 0)] = "step_left"
    labels[moving & sideways & (v_left <= 0)] = "step_right"
    right_first = extension[:, 0] >= extension[:, 1]
    both = punching[:, 0] & punching[:, 1]
    labels[punching[:, 0] & (~both | right_first)] = "punch_right"
    labels[punching[:, 1] & (~both | ~right_first)] = "punch_left"

    # Drop flickers: short runs take the previous run's label.
    min_run = max(1, round(MIN_RUN_S * fps))
    start = 0
    for t in range(1, T + 1):
        if t == T or labels[t] != labels[start]:
            if t - start < min_run and start > 0:
                labels[start:t] = labels[start - 1]
            start = t
    return labels


def segments(labels: np.ndarray) -> list[tuple[str, int, int]]:
    """(label, start, end) runs, end exclusive."""
    out, start = [], 0
    for t in range(1, len(labels) + 1):
        if t == len(labels) or labels[t] != labels[start]:
            out.append((str(labels[start]), start, t))
            start = t
    return out
