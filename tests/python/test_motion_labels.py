"""Punch labels on clips built here: a punch is thrown (the glove goes out fast) and comes back;
a reach as far, slow or held out, is not a punch."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from aip import character, names
from aip.motion import exchange, labels
from aip.motion.clip import MotionClip

FPS = 30.0
GUARD_ELBOW_DEG = 120.0  # arm raised forward, glove back near the shoulder (half the reach)


def arm_clip(elbow_deg: np.ndarray, side: str = "right") -> MotionClip:
    """The boxer standing still, one arm raised straight forward (shoulder_y -90 degrees), its
    elbow following `elbow_deg` (one value a frame at 30 Hz): 0 is the arm straight out."""
    T = len(elbow_deg)
    qpos = np.zeros((T, 35))
    qpos[:, 2] = character.stand_height()
    qpos[:, 3] = 1.0  # facing +x
    hinge = {j: 7 + k for k, j in enumerate(names.JOINTS)}
    qpos[:, hinge[f"{side}_shoulder_y"]] = np.deg2rad(-90.0)
    qpos[:, hinge[f"{side}_elbow"]] = np.deg2rad(elbow_deg)
    return MotionClip(f"{side}_arm", FPS, qpos, {})


def ramp(start: float, end: float, seconds: float) -> np.ndarray:
    n = max(1, round(seconds * FPS))
    return np.linspace(start, end, n + 1)[1:]


def hold(value: float, seconds: float) -> np.ndarray:
    return np.full(round(seconds * FPS), value)


def glove_reach(clip: MotionClip, side: str = "right") -> tuple[np.ndarray, np.ndarray]:
    """Glove-to-shoulder distance over the arm's reach, and how far the glove is in front (m)."""
    model = labels.boxer_model()
    data = mujoco.MjData(model)
    glove, shoulder = model.geom(f"{side}_glove").id, model.body(f"{side}_upper_arm").id
    ext, fwd = [], []
    for q in clip.qpos:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        arm = data.geom_xpos[glove] - data.xpos[shoulder]
        ext.append(np.linalg.norm(arm) / labels.ARM_REACH_M)
        fwd.append(arm[0])
    return np.array(ext), np.array(fwd)


def far_in_front(clip: MotionClip, side: str = "right") -> np.ndarray:
    """The frames the reach test alone (the rule before speed counted) calls a punch."""
    ext, fwd = glove_reach(clip, side)
    return (ext > labels.PUNCH_EXTENSION) & (fwd > labels.PUNCH_FORWARD_M)


@pytest.mark.parametrize("side", ["right", "left"])
def test_a_fast_jab_and_return_is_a_punch(side):
    g = GUARD_ELBOW_DEG
    elbow = np.concatenate([hold(g, 0.5), ramp(g, 0.0, 0.1), hold(0.0, 0.1), ramp(0.0, g, 0.2), hold(g, 0.6)])
    clip = arm_clip(elbow, side)
    out = labels.label_clip(clip)
    reach = far_in_front(clip, side)
    assert reach.sum() >= 3  # the glove really gets there
    punch = out == f"punch_{side}"
    assert np.all(punch[reach]), out
    assert set(out[~punch]) == {"guard"}, out
    assert len(exchange.attack_onsets(out)) == 1
    # Padded by PUNCH_PAD_S around the frames at reach, no more.
    pad = round(labels.PUNCH_PAD_S * FPS)
    first, last = np.flatnonzero(reach)[[0, -1]]
    assert np.flatnonzero(punch)[0] == first - pad and np.flatnonzero(punch)[-1] == last + pad


def test_a_slow_reach_held_out_is_not_a_punch():
    """Out in 1.5 s (about 0.2 m/s), held for a second, then lowered: as far and as much in
    front as the jab, but not thrown."""
    g = GUARD_ELBOW_DEG
    elbow = np.concatenate([hold(g, 0.5), ramp(g, 0.0, 1.5), hold(0.0, 1.0), ramp(0.0, g, 1.5), hold(g, 0.3)])
    clip = arm_clip(elbow)
    assert far_in_front(clip).sum() >= 1.0 * FPS
    out = labels.label_clip(clip)
    assert set(out) == {"guard"}, out


def test_a_fast_extension_held_out_is_not_a_punch():
    """Thrown out fast but left there: no return within PUNCH_RETURN_S, a held arm."""
    g = GUARD_ELBOW_DEG
    elbow = np.concatenate([hold(g, 0.5), ramp(g, 0.0, 0.1), hold(0.0, 1.5), ramp(0.0, g, 0.2), hold(g, 0.5)])
    clip = arm_clip(elbow)
    assert far_in_front(clip).sum() >= 1.5 * FPS
    assert set(labels.label_clip(clip)) == {"guard"}


def test_a_jab_cut_by_the_clip_end_is_not_a_punch():
    """The glove is still out when the clip ends: no return seen."""
    g = GUARD_ELBOW_DEG
    clip = arm_clip(np.concatenate([hold(g, 0.5), ramp(g, 0.0, 0.1), hold(0.0, 0.2)]))
    assert far_in_front(clip).any()
    assert set(labels.label_clip(clip)) == {"guard"}


def test_the_speed_threshold_separates_jab_from_reach():
    """The jab's extension speed is well over PUNCH_SPEED_M_S, the slow reach's well under it."""
    g = GUARD_ELBOW_DEG
    for seconds, fast in ((0.1, True), (1.5, False)):
        clip = arm_clip(np.concatenate([hold(g, 0.3), ramp(g, 0.0, seconds), hold(0.0, 0.3)]))
        ext, _ = glove_reach(clip)
        peak = np.gradient(ext * labels.ARM_REACH_M, 1.0 / FPS).max()
        assert (peak > 1.5 * labels.PUNCH_SPEED_M_S) if fast else (peak < 0.5 * labels.PUNCH_SPEED_M_S), peak
