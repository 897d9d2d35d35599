"""BVH and DeepMimic importers on small files written here, with known rotations; malformed
files refused with file and line; random corruption never raises anything but the importer's
own error."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from aip import names
from aip.motion import bvh, deepmimic, retarget
from aip.motion.skeleton import MotionImportError

# A small CMU-style skeleton (names like CMU/Mixamo, so the name-matching map is exercised),
# T-pose in centimetres, y up, facing +z. Each joint: (name, parent, offset, channels).
ROT = "Zrotation Xrotation Yrotation"
SKELETON = [
    ("Hips", None, (0, 90, 0), "Xposition Yposition Zposition " + ROT),
    ("Spine", "Hips", (0, 10, 0), ROT),
    ("Neck", "Spine", (0, 45, 0), ROT),
    ("Head", "Neck", (0, 10, 0), ROT),
    ("LeftArm", "Spine", (18, 40, 0), ROT),
    ("LeftForeArm", "LeftArm", (28, 0, 0), ROT),
    ("LeftHand", "LeftForeArm", (25, 0, 0), ROT),
    ("RightArm", "Spine", (-18, 40, 0), ROT),
    ("RightForeArm", "RightArm", (-28, 0, 0), ROT),
    ("RightHand", "RightForeArm", (-25, 0, 0), ROT),
    ("LeftUpLeg", "Hips", (9, 0, 0), ROT),
    ("LeftLeg", "LeftUpLeg", (0, -42, 0), ROT),
    ("LeftFoot", "LeftLeg", (0, -41, 0), ROT),
    ("LeftToeBase", "LeftFoot", (0, -6, 14), ROT),
    ("RightUpLeg", "Hips", (-9, 0, 0), ROT),
    ("RightLeg", "RightUpLeg", (0, -42, 0), ROT),
    ("RightFoot", "RightLeg", (0, -41, 0), ROT),
    ("RightToeBase", "RightFoot", (0, -6, 14), ROT),
]


def bvh_text(frames: np.ndarray, frame_time: float = 1 / 30, end_sites: bool = True, skeleton=SKELETON) -> str:
    children: dict[str, list] = {}
    for j in skeleton:
        children.setdefault(j[1], []).append(j)
    lines = ["HIERARCHY"]

    def emit(joint, depth):
        name, parent, offset, channels = joint
        pad = "  " * depth
        lines.append(f"{pad}{'ROOT' if parent is None else 'JOINT'} {name}")
        lines.append(pad + "{")
        lines.append(f"{pad}  OFFSET {offset[0]} {offset[1]} {offset[2]}")
        lines.append(f"{pad}  CHANNELS {len(channels.split())} {channels}")
        for child in children.get(name, []):
            emit(child, depth + 1)
        if end_sites and name not in children:
            lines.extend([f"{pad}  End Site", pad + "  {", f"{pad}    OFFSET 0 5 0", pad + "  }"])
        lines.append(pad + "}")

    emit(children[None][0], 0)
    lines += ["MOTION", f"Frames: {len(frames)}", f"Frame Time: {frame_time}"]
    lines += [" ".join(f"{v:.6f}" for v in row) for row in frames]
    return "\n".join(lines) + "\n"


def n_channels(skeleton=SKELETON) -> int:
    return sum(len(channels.split()) for *_, channels in skeleton)


N_CHANNELS = n_channels()


def column(joint: str, channel: str, skeleton=SKELETON) -> int:
    col = 0
    for name, _, _, channels in skeleton:
        for ch in channels.split():
            if name == joint and ch == channel:
                return col
            col += 1
    raise KeyError((joint, channel))


def rest_frames(n: int = 4, skeleton=SKELETON) -> np.ndarray:
    f = np.zeros((n, n_channels(skeleton)))
    f[:, column("Hips", "Yposition", skeleton)] = 90.0
    return f


def test_bvh_parse_and_forward_kinematics(tmp_path):
    frames = rest_frames(3)
    frames[:, column("Hips", "Yrotation")] = 90.0  # turn left (about y up)
    frames[:, column("Hips", "Xposition")] = [0.0, 10.0, 20.0]
    path = tmp_path / "t.bvh"
    path.write_text(bvh_text(frames))
    motion = bvh.load(path)
    assert motion.meta["units"] == "cm" and motion.meta["up_axis"] == "y"
    assert motion.fps == pytest.approx(30.0) and motion.num_frames == 3
    assert "Head_End" in motion.joint_names
    # Converted to z up: (x, y, z) -> (x, -z, y); the hips at 0.9 m.
    np.testing.assert_allclose(motion.position("Hips")[:, 2], 0.9)
    np.testing.assert_allclose(motion.position("Hips")[:, 0], [0.0, 0.1, 0.2])
    # The left hip offset (+9 cm along x) turned 90 deg about up: y-up (0, 0, -9) -> z-up (0, 0.09, 0).
    np.testing.assert_allclose(motion.position("LeftUpLeg")[0] - motion.position("Hips")[0], [0, 0.09, 0], atol=1e-9)


def test_bvh_rotation_order_is_per_joint(tmp_path):
    """Channels "Zrotation Xrotation Yrotation" mean R = Rz Rx Ry: Rz(90) Rx(90) moves the
    forearm (+x in the arm's frame) to +y, while Rx(90) Rz(90) would move it to +z."""
    frames = rest_frames(1)
    frames[0, column("LeftArm", "Zrotation")] = 90.0
    frames[0, column("LeftArm", "Xrotation")] = 90.0
    path = tmp_path / "o.bvh"
    path.write_text(bvh_text(frames))
    parsed = bvh.parse(path)
    rots, _ = bvh.local_transforms(parsed)
    arm = [j.name for j in parsed.joints].index("LeftArm")
    np.testing.assert_allclose(rots[0, arm] @ [1, 0, 0], [0, 1, 0], atol=1e-12)


def test_bvh_position_channels_on_every_joint(tmp_path):
    """Bandai-Namco style: 6 channels on a child joint replace its OFFSET."""
    text = """HIERARCHY
ROOT Base
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Child
  {
    OFFSET 0 50 0
    CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 0 0
    }
  }
}
MOTION
Frames: 1
Frame Time: 0.0333333
0 0 0 0 0 0 10 20 30 0 0 0
"""
    path = tmp_path / "p.bvh"
    path.write_text(text)
    motion = bvh.load(path, units="cm", up="y")
    np.testing.assert_allclose(motion.position("Child")[0], [0.1, -0.3, 0.2], atol=1e-12)


def test_bvh_metres_and_z_up(tmp_path):
    frames = rest_frames(2)
    frames[:, column("Hips", "Yposition")] = 0.0
    frames[:, column("Hips", "Zposition")] = 0.9
    text = bvh_text(frames).replace("OFFSET 0 90 0", "OFFSET 0 0 0")
    # Scale offsets to metres and make the skeleton z-up by swapping the offsets' y and z.
    out = []
    for line in text.splitlines():
        if line.strip().startswith("OFFSET"):
            x, y, z = (float(v) / 100 for v in line.split()[1:])
            line = line[: line.index("OFFSET")] + f"OFFSET {x} {-z} {y}"
        out.append(line)
    path = tmp_path / "m.bvh"
    path.write_text("\n".join(out) + "\n")
    motion = bvh.load(path)
    assert motion.meta["units"] == "m" and motion.meta["up_axis"] == "z"
    assert motion.position("Head")[0, 2] > motion.position("Hips")[0, 2] + 0.5


def test_retarget_known_angles(tmp_path):
    """Source elbows flexed 90 deg, knees 45 deg, root turned 30 deg: the boxer's hinges say so."""
    frames = rest_frames(6)
    # T-pose arms along +-x: bring them down first (rotation about z), then bend the elbows
    # forward (toward +z, the facing direction) by rotating the forearm about the arm's y.
    frames[:, column("LeftArm", "Zrotation")] = -90.0
    frames[:, column("RightArm", "Zrotation")] = 90.0
    frames[:, column("LeftForeArm", "Yrotation")] = -90.0
    frames[:, column("RightForeArm", "Yrotation")] = 90.0
    frames[:, column("LeftLeg", "Xrotation")] = 45.0  # shin swings back (-z)
    frames[:, column("RightLeg", "Xrotation")] = 45.0
    frames[:, column("Hips", "Yrotation")] = 30.0
    path = tmp_path / "k.bvh"
    path.write_text(bvh_text(frames))
    motion = bvh.load(path)
    skeleton, mapping = retarget.find_map(motion)
    assert skeleton == "guessed" and mapping["r_shoulder"] == "RightArm" and mapping["l_knee"] == "LeftLeg"
    clip = retarget.retarget(motion, "known")
    hinge = {j: np.rad2deg(clip.hinges[:, k]) for k, j in enumerate(names.JOINTS)}
    for side in ("right", "left"):
        np.testing.assert_allclose(hinge[f"{side}_elbow"], 90.0, atol=0.5)
        np.testing.assert_allclose(hinge[f"{side}_shoulder_y"], 0.0, atol=0.5)
        # Knees: 45 deg in the source; the foot-pinning IK may bend a little more to keep
        # the soles on the floor, never less.
        assert np.all(hinge[f"{side}_knee"] > 44.0) and np.all(hinge[f"{side}_knee"] < 50.0)
    # Root yaw: facing +z in y-up turned 30 deg about up -> facing -y turned 30 deg about z.
    from aip.motion import rotations as rot

    yaw = np.rad2deg(rot.heading_yaw(clip.root_quat))
    np.testing.assert_allclose(yaw, -90.0 + 30.0, atol=1.0)
    # Feet flat on the floor, not in it.
    from aip.motion import quality

    q = quality.clip_quality(clip)
    assert q.penetration_max_m < 1e-3 and q.foot_slide_mean_m_s < 0.05


def lower_back_skeleton(lower_back_cm: float) -> list:
    """SKELETON with a LowerBack joint between the hips and the spine, `lower_back_cm` above the
    hips, and hip joints 6 cm below and 2 cm in front of the hips joint (as in CMU-like
    skeletons), so that a spine point at the hips tilts the pelvis by atan(2/6) = 18 degrees."""
    out = [SKELETON[0], ("LowerBack", "Hips", (0, lower_back_cm, 0), ROT),
           ("Spine", "LowerBack", (0, 10, 0), ROT)]  # fmt: skip
    for name, parent, offset, channels in SKELETON[2:]:
        if parent == "Hips":  # the hip joints
            offset = (offset[0], -6, 2)
        out.append((name, parent, offset, channels))
    return out


def _pelvis_tilt_deg(clip) -> np.ndarray:
    q = clip.root_quat
    return np.rad2deg(np.arccos(np.clip(1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2), -1.0, 1.0)))


def test_guessed_spine_skips_a_lower_back_at_the_hips(tmp_path, monkeypatch):
    """A zero-offset LowerBack at the hips: the guessed map takes the Spine 10 cm above, the
    pelvis stands up (the LowerBack would tilt it 18 degrees) and the choice is reported."""
    skeleton = lower_back_skeleton(0.0)
    path = tmp_path / "lowerback.bvh"
    path.write_text(bvh_text(rest_frames(6, skeleton), skeleton=skeleton))
    motion = bvh.load(path)
    guessed = retarget.guess_map(motion)
    assert guessed["spine"] == "Spine"
    clip = retarget.retarget(motion, "lowerback")
    info = clip.meta["retarget"]
    assert info["skeleton_map"] == "guessed" and info["joint_map"]["spine"] == "Spine"
    assert "Spine (10.0 cm)" in info["spine_choice"] and "skipped LowerBack (0.0 cm)" in info["spine_choice"]
    assert any("LowerBack" in w for w in clip.meta["import"]["warnings"])
    tilt = _pelvis_tilt_deg(clip)
    assert tilt.max() < 10.0, tilt
    abdomen_y = clip.hinges[:, names.JOINTS.index("abdomen_y")]
    assert np.all(np.abs(np.rad2deg(abdomen_y)) < 10.0)
    # The old choice, the first joint above the hips, on the same file: the pelvis tilts.
    monkeypatch.setitem(retarget.SKELETON_MAPS, "lower_back_spine", dict(guessed, spine="LowerBack"))
    tilted = retarget.retarget(motion, "lowerback", skeleton="lower_back_spine")
    assert _pelvis_tilt_deg(tilted).min() > 15.0


def test_guessed_spine_keeps_a_lower_back_away_from_the_hips(tmp_path):
    skeleton = lower_back_skeleton(10.0)
    path = tmp_path / "lowerback.bvh"
    path.write_text(bvh_text(rest_frames(6, skeleton), skeleton=skeleton))
    clip = retarget.retarget(bvh.load(path), "lowerback")
    info = clip.meta["retarget"]
    assert info["joint_map"]["spine"] == "LowerBack" and "skipped" not in info["spine_choice"]
    assert clip.meta["import"]["warnings"] == []
    assert _pelvis_tilt_deg(clip).max() < 10.0


def test_guessed_spine_with_no_joint_far_from_the_hips_warns(tmp_path):
    skeleton = lower_back_skeleton(0.0)
    skeleton[2] = ("Spine", "LowerBack", (0, 2, 0), ROT)
    path = tmp_path / "short.bvh"
    path.write_text(bvh_text(rest_frames(3, skeleton), skeleton=skeleton))
    clip = retarget.retarget(bvh.load(path), "short")
    assert clip.meta["retarget"]["joint_map"]["spine"] == "Spine"
    assert any("no joint between the hips and the neck" in w for w in clip.meta["import"]["warnings"])


# ---------------------------------------------------------------------------------------------
# Malformed files
# ---------------------------------------------------------------------------------------------


def _good_bvh() -> str:
    return bvh_text(rest_frames(3))


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda t: t[: t.rindex("\n", 0, len(t) - 2)], r"truncated: the header declares 3 frames, found 2"),
        (lambda t: t.replace("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 4 Zrotation Xrotation Yrotation", 1),
         r":\d+: expected one of Xposition"),
        (lambda t: t.replace("Zrotation", "Wrotation", 1), r":\d+: expected one of Xposition"),
        (lambda t: t.rstrip("\n") + " 1.0\n", r":\d+: expected \d+ channel values"),
        (lambda t: t[: t.rindex("\n", 0, len(t) - 1)] + "\n" + " ".join(["nan"] * N_CHANNELS) + "\n",
         r":\d+: expected finite numbers, found NaN"),
        (lambda t: t.replace("Frames: 3", "Frames: 0"), r":\d+: expected at least one frame"),
        (lambda t: t.split("MOTION")[0], r"expected a MOTION section"),
        (lambda t: t.replace("OFFSET 0 10 0", "OFFSET 0 ten 0", 1), r":\d+: expected OFFSET y number"),
        (lambda t: t.replace("JOINT Neck", "JOINT Spine", 1), r":\d+: joint name 'Spine' used twice"),
        (lambda t: t.replace("HIERARCHY", "HIERARCH"), r":1: expected 'HIERARCHY'"),
    ],
)
def test_bvh_malformed_refused_with_file_and_line(tmp_path, mutate, message):
    path = tmp_path / "bad.bvh"
    path.write_text(mutate(_good_bvh()))
    with pytest.raises(bvh.BvhError, match=message) as info:
        bvh.load(path)
    assert str(path) in str(info.value)


def test_bvh_extra_frames_warn_not_fail(tmp_path):
    """assimp's Boxing_Toes.bvh declares one frame fewer than it holds: used, with a warning."""
    path = tmp_path / "extra.bvh"
    path.write_text(_good_bvh().replace("Frames: 3", "Frames: 2"))
    motion = bvh.load(path)
    assert motion.num_frames == 3 and "declares 2 frames" in motion.meta["warnings"][0]


def test_unknown_skeleton_refused(tmp_path):
    text = _good_bvh()
    for old, new in (("LeftForeArm", "Lx1"), ("RightForeArm", "Rx1")):
        text = text.replace(old, new)
    path = tmp_path / "odd.bvh"
    path.write_text(text)
    motion = bvh.load(path)
    with pytest.raises(retarget.RetargetError, match="cannot match joints for r_elbow"):
        retarget.retarget(motion, "odd")
    with pytest.raises(retarget.RetargetError, match="unknown skeleton map 'nope'"):
        retarget.retarget(motion, "odd", skeleton="nope")


def test_random_corruption_only_raises_importer_errors(tmp_path):
    """200 random byte-level corruptions: each file either loads or raises MotionImportError."""
    rng = np.random.default_rng(1234)
    good = _good_bvh()
    alphabet = list("0123456789.-eE{} \nJOINTROTnaif")
    loaded = refused = 0
    for i in range(200):
        chars = list(good)
        for _ in range(rng.integers(1, 6)):
            k = int(rng.integers(0, len(chars)))
            op = rng.integers(0, 3)
            if op == 0:
                chars[k] = str(rng.choice(alphabet))
            elif op == 1:
                del chars[k]
            else:
                chars.insert(k, str(rng.choice(alphabet)))
        if rng.random() < 0.2:
            chars = chars[: int(rng.integers(0, len(chars)))]
        path = tmp_path / f"c{i}.bvh"
        path.write_text("".join(chars))
        try:
            motion = bvh.load(path)
            assert np.all(np.isfinite(motion.positions))
            loaded += 1
        except MotionImportError:
            refused += 1
    assert refused > 50 and loaded + refused == 200


# ---------------------------------------------------------------------------------------------
# DeepMimic
# ---------------------------------------------------------------------------------------------


def _dm_character(tmp_path):
    joints = [("root", -1, (0, 0, 0)), ("chest", 0, (0, 0.24, 0)), ("neck", 1, (0, 0.22, 0)),
              ("right_hip", 0, (0, 0, 0.085)), ("right_knee", 3, (0, -0.42, 0)),
              ("right_ankle", 4, (0, -0.41, 0)), ("right_shoulder", 1, (-0.02, 0.24, 0.18)),
              ("right_elbow", 6, (0, -0.27, 0)), ("right_wrist", 7, (0, -0.26, 0)),
              ("left_hip", 0, (0, 0, -0.085)), ("left_knee", 9, (0, -0.42, 0)),
              ("left_ankle", 10, (0, -0.41, 0)), ("left_shoulder", 1, (-0.02, 0.24, -0.18)),
              ("left_elbow", 12, (0, -0.27, 0)), ("left_wrist", 13, (0, -0.26, 0))]  # fmt: skip
    doc = {"Skeleton": {"Joints": [
        {"Name": n, "Parent": p, "AttachX": o[0], "AttachY": o[1], "AttachZ": o[2]} for n, p, o in joints]}}
    path = tmp_path / "character.txt"
    path.write_text(json.dumps(doc))
    return path


def _dm_frame(dt=1 / 30, elbow=0.0, knee=0.0, yaw=0.0):
    q_id = [1.0, 0.0, 0.0, 0.0]
    root_q = [math.cos(yaw / 2), 0.0, math.sin(yaw / 2), 0.0]  # about y (up)
    return [dt, 0.0, 0.88, 0.0, *root_q, *q_id, *q_id,
            *q_id, knee, *q_id, *q_id, elbow,
            *q_id, knee, *q_id, *q_id, elbow]  # fmt: skip


def test_deepmimic_known_angles(tmp_path):
    character = _dm_character(tmp_path)
    motion_path = tmp_path / "m.txt"
    frames = [_dm_frame(elbow=math.pi / 2, knee=-math.pi / 4, yaw=0.5) for _ in range(8)]
    motion_path.write_text(json.dumps({"Loop": "none", "Frames": frames}))
    motion = deepmimic.load(motion_path, character)
    assert motion.fps == pytest.approx(30.0)
    # Facing +x, right on +z (y up) -> right on -y (z up).
    clip = retarget.retarget(motion, "dm")
    k = {j: i for i, j in enumerate(names.JOINTS)}
    np.testing.assert_allclose(np.rad2deg(clip.hinges[:, k["right_elbow"]]), 90.0, atol=0.5)
    assert np.all(np.abs(np.rad2deg(clip.hinges[:, k["left_knee"]]) - 45.0) < 5.0)
    from aip.motion import rotations as rot

    # DeepMimic yaw about +y -> about +z (same sense after the y-up to z-up turn).
    np.testing.assert_allclose(rot.heading_yaw(clip.root_quat), 0.5, atol=0.02)


@pytest.mark.parametrize(
    "frames, message",
    [
        ([], "'Frames' is empty"),
        ([[0.1, 1.0]], r"frame 0: expected 44 numbers, found 2"),
        ([_dm_frame()[:-1] + [float("nan")]], r"frame 0: NaN or infinity"),
        ([_dm_frame(dt=0.0)], "expected a positive frame duration"),
        ([_dm_frame()[:4] + [0.0, 0.0, 0.0, 0.0] + _dm_frame()[8:]], "root quaternion has norm 0.000"),
    ],
)
def test_deepmimic_malformed(tmp_path, frames, message):
    character = _dm_character(tmp_path)
    path = tmp_path / "bad.txt"
    path.write_text(json.dumps({"Loop": "none", "Frames": frames}))
    with pytest.raises(deepmimic.DeepMimicError, match=message) as info:
        deepmimic.load(path, character)
    assert str(path) in str(info.value)


def test_deepmimic_bad_json_names_line(tmp_path):
    path = tmp_path / "bad.txt"
    path.write_text('{"Frames": [\n[1, 2,\n')
    with pytest.raises(deepmimic.DeepMimicError, match=r"bad.txt:3: expected JSON"):
        deepmimic.load(path, _dm_character(tmp_path))
