"""Clip format, quaternion-aware velocities, resampling, files; rotation helpers."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from aip import character, names
from aip.motion import rotations as rot
from aip.motion.clip import ClipError, MotionClip, PairClip


def _still_qpos(frames: int) -> np.ndarray:
    q = np.zeros((frames, 35))
    q[:, 2] = 0.9
    q[:, 3] = 1.0
    return q


@pytest.mark.parametrize("order", ["xyz", "xzy", "yxz", "yzx", "zxy", "zyx"])
def test_euler_round_trip(order):
    rng = np.random.default_rng(0)
    angles = rng.uniform(-1.4, 1.4, size=(200, 3))
    m = rot.euler_to_mat(order, angles)
    np.testing.assert_allclose(rot.mat_to_euler(order, m), angles, atol=1e-9)
    # At the singularity the decomposition still reproduces the rotation.
    sing = angles.copy()
    sing[:, 1] = math.pi / 2
    m = rot.euler_to_mat(order, sing)
    np.testing.assert_allclose(rot.euler_to_mat(order, rot.mat_to_euler(order, m)), m, atol=1e-6)


def test_continuous_euler_keeps_no_whole_turn():
    # a twist that winds a full turn (0 -> 370 degrees about the last axis) must come back to
    # 10 degrees inside a +-35 degree range, not stay a turn off to be clamped at 35
    twist = np.deg2rad(np.arange(0.0, 371.0, 10.0))
    angles = np.stack([np.zeros_like(twist), np.zeros_like(twist), twist], -1)
    m = rot.euler_to_mat("xyz", angles)
    lo, hi = np.deg2rad([-35.0, -35.0, -35.0]), np.deg2rad([35.0, 35.0, 35.0])
    out = rot.mat_to_euler_continuous("xyz", m, lo, hi)
    np.testing.assert_allclose(rot.euler_to_mat("xyz", out), m, atol=1e-9)  # same rotations
    assert np.rad2deg(out[-1, 2]) == pytest.approx(10.0, abs=1e-6)
    # frame to frame it moves by the twist's 10 degrees, but for whole turns where it leaves the range
    assert np.abs(rot.wrap_angle(np.diff(out[:, 2]))).max() < np.deg2rad(10.0 + 1e-6)


def test_quaternion_helpers_agree_with_mujoco():
    rng = np.random.default_rng(1)
    q = rot.normalize(rng.normal(size=(50, 4)))
    for qi in q:
        m = np.zeros(9)
        mujoco.mju_quat2Mat(m, qi)
        np.testing.assert_allclose(rot.quat_to_mat(qi), m.reshape(3, 3), atol=1e-12)
    np.testing.assert_allclose(
        np.abs(np.sum(rot.mat_to_quat(rot.quat_to_mat(q)) * q, -1)), 1.0, atol=1e-9
    )
    a, b = q[:25], q[25:]
    for ai, bi, w in zip(a, b, rot.quat_diff_local(a, b), strict=True):
        expect = np.zeros(3)
        mujoco.mju_subQuat(expect, bi, ai)
        np.testing.assert_allclose(w, expect, atol=1e-9)


def test_qvel_hand_worked():
    """Root moving at (1, -2, 0.5) m/s; pelvis tipped 90 deg about world x and spinning at
    2 rad/s about its own z (= world -y): local angular velocity (0, 0, 2), not (0, -2, 0);
    a hinge ramping at 3 rad/s."""
    fps, T = 30.0, 10
    t = np.arange(T) / fps
    q = _still_qpos(T)
    q[:, 0:3] = np.stack([1.0 * t, -2.0 * t, 0.9 + 0.5 * t], -1)
    tilt = rot.quat_from_axis_angle(np.array([1.0, 0, 0]), math.pi / 2)
    spin = rot.quat_from_axis_angle(np.array([0, 0, 1.0]), 2.0 * t)
    q[:, 3:7] = rot.quat_mul(np.broadcast_to(tilt, spin.shape), spin)
    q[:, 7 + names.JOINTS.index("right_knee")] = 3.0 * t
    v = MotionClip("hand", fps, q).qvel()
    np.testing.assert_allclose(v[:, 0:3], np.tile([1.0, -2.0, 0.5], (T, 1)), atol=1e-12)
    np.testing.assert_allclose(v[:, 3:6], np.tile([0.0, 0.0, 2.0], (T, 1)), atol=1e-9)
    knee = 6 + names.JOINTS.index("right_knee")
    np.testing.assert_allclose(v[:, knee], 3.0, atol=1e-12)
    assert np.abs(np.delete(v[:, 6:], knee - 6, axis=1)).max() == 0


def test_qvel_matches_mujoco_integration():
    """Integrating qvel of each forward step with mj_integratePos lands on the next frame."""
    model = mujoco.MjModel.from_xml_string(character.boxer_xml())
    rng = np.random.default_rng(2)
    T = 6
    q = _still_qpos(T)
    q[:, 3:7] = rot.normalize(np.cumsum(rng.normal(scale=0.05, size=(T, 4)), 0) + [1, 0, 0, 0])
    q[:, 7:] = np.cumsum(rng.normal(scale=0.02, size=(T, 28)), 0)
    clip = MotionClip("rand", 120.0, q)
    v = clip.qvel()
    # Central velocity of frame 1 = mean of the steps 0->1 and 1->2 computed by MuJoCo.
    steps = []
    for i in (0, 1):
        dq = np.zeros(model.nv)
        mujoco.mj_differentiatePos(model, dq, 1 / 120, q[i], q[i + 1])
        steps.append(dq)
    np.testing.assert_allclose(v[1], 0.5 * (steps[0] + steps[1]), atol=1e-9)
    end = q[0].copy()
    mujoco.mj_integratePos(model, end, v[0], 1 / 120)  # v[0] is the forward step itself
    np.testing.assert_allclose(end, q[1], atol=1e-9)


def test_resample_and_slice():
    fps = 120.0
    t = np.arange(121) / fps
    q = _still_qpos(121)
    q[:, 0] = t
    labels = np.where(t < 0.5, "guard", "punch_right")
    clip = MotionClip("c", fps, q, {"source": "x"}, labels)
    low = clip.resample(30.0)
    assert low.num_frames == 31 and low.duration_s == pytest.approx(1.0)
    np.testing.assert_allclose(low.qpos[:, 0], np.arange(31) / 30.0, atol=1e-12)
    assert low.labels[0] == "guard" and low.labels[-1] == "punch_right"
    part = clip.slice(0.25, 0.75)
    assert part.qpos[0, 0] == pytest.approx(0.25) and part.meta["time_range_s"] == [0.25, 0.75]


def test_save_load_round_trip(tmp_path):
    q = _still_qpos(5)
    q[:, 7] = np.linspace(0, 1, 5)
    clip = MotionClip("one", 30.0, q, {"licence": "CC BY-NC 4.0", "composed": False},
                      np.array(["guard"] * 5))
    clip.save(tmp_path / "one.npz")
    back = MotionClip.load(tmp_path / "one.npz")
    np.testing.assert_array_equal(back.qpos, clip.qpos)
    assert back.meta == clip.meta and list(back.labels) == ["guard"] * 5 and back.fps == 30.0
    pair = PairClip("p", 30.0, (clip, MotionClip("two", 30.0, q)), {"composed": True})
    pair.save(tmp_path / "p.npz")
    pb = PairClip.load(tmp_path / "p.npz")
    assert pb.meta == {"composed": True} and pb.actor("blue").labels is None
    assert pb.qpos().shape == (5, 70) and pb.qvel().shape == (5, 68)
    with pytest.raises(ClipError, match="expected format 'aip.motion_clip/1'"):
        MotionClip.load(tmp_path / "p.npz")


def test_bad_clips_refused():
    with pytest.raises(ClipError, match=r"\(frames, 35\)"):
        MotionClip("bad", 30.0, np.zeros((4, 34)))
    q = _still_qpos(3)
    q[1, 9] = np.nan
    with pytest.raises(ClipError, match="NaN"):
        MotionClip("nan", 30.0, q)
    with pytest.raises(ClipError, match="red has 3 frames, blue 4"):
        PairClip("p", 30.0, (MotionClip("a", 30.0, _still_qpos(3)), MotionClip("b", 30.0, _still_qpos(4))))
    with pytest.raises(KeyError, match="valid: red, blue"):
        PairClip("p", 30.0, (MotionClip("a", 30.0, _still_qpos(3)),) * 2).actor("green")
