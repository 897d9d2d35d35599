"""DeepMimic humanoid3d motion files (JSON) and the skeleton file that gives their offsets.

A motion file is `{"Loop": ..., "Frames": [[dt, root pos (3), root quat (4), chest (4), neck (4),
right hip (4), right knee (1), right ankle (4), right shoulder (4), right elbow (1), left hip (4),
left knee (1), left ankle (4), left shoulder (4), left elbow (1)], ...]}`: 44 numbers per frame,
metres, y up, quaternions w first, local to the parent joint; knees and elbows are revolute
about their local z. The character faces +x with its right on +z.

The skeleton (`humanoid3d_character.txt`, `{"Skeleton": {"Joints": [{"Name", "Parent", "AttachX",
"AttachY", "AttachZ", ...}]}}`) gives each joint's offset from its parent. Two points are added
for retargeting: a head point above the neck and a toe point ahead of and below each ankle, in
the proportions of the humanoid3d's own collision shapes.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aip.motion import rotations as rot
from aip.motion.skeleton import MotionImportError, SkeletonMotion, forward_kinematics, y_up_to_z_up

# Joints in the order of the frame layout, with their number of values (4 = quaternion,
# 1 = revolute angle about local z).
FRAME_LAYOUT: tuple[tuple[str, int], ...] = (
    ("chest", 4), ("neck", 4),
    ("right_hip", 4), ("right_knee", 1), ("right_ankle", 4),
    ("right_shoulder", 4), ("right_elbow", 1),
    ("left_hip", 4), ("left_knee", 1), ("left_ankle", 4),
    ("left_shoulder", 4), ("left_elbow", 1),
)  # fmt: skip
FRAME_SIZE = 1 + 3 + 4 + sum(n for _, n in FRAME_LAYOUT)  # 44
ROOT = "root"
REQUIRED_JOINTS = (ROOT, *(name for name, _ in FRAME_LAYOUT), "right_wrist", "left_wrist")

# Extra points (name, parent joint, offset in the parent's frame, metres, y up).
EXTRA_POINTS = (
    ("head", "neck", (0.0, 0.175, 0.0)),
    ("right_toe", "right_ankle", (0.13, -0.05, 0.0)),
    ("left_toe", "left_ankle", (0.13, -0.05, 0.0)),
)


class DeepMimicError(MotionImportError):
    """A DeepMimic file that does not follow the format; the message names file and frame."""


@dataclass
class DeepMimicSkeleton:
    names: list[str]
    parents: list[int]
    offsets: np.ndarray  # (J, 3) metres, y up


def _read_json(path: Path) -> object:
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise DeepMimicError(f"{path}: cannot read ({e})") from e
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise DeepMimicError(f"{path}:{e.lineno}: expected JSON ({e.msg})") from None


def load_skeleton(path: str | Path) -> DeepMimicSkeleton:
    path = Path(path)
    doc = _read_json(path)
    try:
        joints = doc["Skeleton"]["Joints"]
        names = [str(j["Name"]) for j in joints]
        parents = [int(j["Parent"]) for j in joints]
        offsets = np.array([[float(j["AttachX"]), float(j["AttachY"]), float(j["AttachZ"])] for j in joints])
    except (KeyError, TypeError, ValueError) as e:
        raise DeepMimicError(
            f"{path}: expected {{'Skeleton': {{'Joints': [{{Name, Parent, AttachX/Y/Z}}...]}}}} ({e!r})"
        ) from None
    missing = [n for n in REQUIRED_JOINTS if n not in names]
    if missing:
        raise DeepMimicError(f"{path}: skeleton lacks joints {missing} (has {names})")
    for j, p in enumerate(parents):
        if p >= j or (p < 0 and j != 0):
            raise DeepMimicError(f"{path}: joint {names[j]!r} has parent {p}: parents must come first")
    if not np.all(np.isfinite(offsets)):
        raise DeepMimicError(f"{path}: non-finite joint offsets")
    return DeepMimicSkeleton(names, parents, offsets)


def load(path: str | Path, skeleton: DeepMimicSkeleton | str | Path) -> SkeletonMotion:
    """Read a humanoid3d motion into world joint positions (metres, z up)."""
    path = Path(path)
    if not isinstance(skeleton, DeepMimicSkeleton):
        skeleton = load_skeleton(skeleton)
    doc = _read_json(path)
    frames = doc.get("Frames") if isinstance(doc, dict) else None
    if not isinstance(frames, list):
        raise DeepMimicError(f"{path}: expected an object with a 'Frames' list")
    if not frames:
        raise DeepMimicError(f"{path}: 'Frames' is empty")
    rows = []
    for i, frame in enumerate(frames):
        if not isinstance(frame, list) or len(frame) != FRAME_SIZE:
            found = len(frame) if isinstance(frame, list) else type(frame).__name__
            raise DeepMimicError(f"{path}: frame {i}: expected {FRAME_SIZE} numbers, found {found}")
        try:
            row = np.array(frame, dtype=float)
        except (TypeError, ValueError):
            raise DeepMimicError(f"{path}: frame {i}: expected numbers only") from None
        if not np.all(np.isfinite(row)):
            raise DeepMimicError(f"{path}: frame {i}: NaN or infinity")
        rows.append(row)
    data = np.stack(rows)
    dt = data[0, 0]
    if not dt > 0:
        raise DeepMimicError(f"{path}: frame 0: expected a positive frame duration, found {dt}")

    # Local transforms per joint: offsets fixed, rotations from the frame.
    T, J = len(data), len(skeleton.names)
    rots = np.broadcast_to(np.eye(3), (T, J, 3, 3)).copy()
    trans = np.broadcast_to(skeleton.offsets, (T, J, 3)).copy()
    root = skeleton.names.index(ROOT)
    trans[:, root] = data[:, 1:4]
    warnings: list[str] = []
    rots[:, root] = _quat_mats(path, data[:, 4:8], "root", warnings)
    col = 8
    for name, width in FRAME_LAYOUT:
        j = skeleton.names.index(name)
        values = data[:, col : col + width]
        if width == 4:
            rots[:, j] = _quat_mats(path, values, name, warnings)
        else:
            rots[:, j] = rot.axis_rotation("z", values[:, 0])
        col += width
    pos = forward_kinematics(skeleton.parents, rots, trans)

    # Extra points, from their parents' world frames.
    world_rot = np.empty((T, J, 3, 3))
    for j, p in enumerate(skeleton.parents):
        world_rot[:, j] = rots[:, j] if p < 0 else world_rot[:, p] @ rots[:, j]
    names, parents, extra = list(skeleton.names), list(skeleton.parents), []
    for name, parent, offset in EXTRA_POINTS:
        p = skeleton.names.index(parent)
        extra.append(pos[:, p] + world_rot[:, p] @ np.array(offset))
        names.append(name)
        parents.append(p)
    pos = np.concatenate([pos, np.stack(extra, axis=1)], axis=1)
    meta = {"units": "m", "up_axis": "y", "source_fps": 1.0 / dt, "loop": doc.get("Loop"), "warnings": warnings}
    return SkeletonMotion(str(path), 1.0 / dt, names, parents, y_up_to_z_up(pos), meta)


def _quat_mats(path: Path, q: np.ndarray, joint: str, warnings: list[str]) -> np.ndarray:
    """Rotation matrices of the (re-normalised) quaternions; near-zero ones are refused."""
    norms = np.linalg.norm(q, axis=-1)
    bad = np.flatnonzero(norms < 0.5)
    if bad.size:
        raise DeepMimicError(
            f"{path}: frame {bad[0]}: {joint} quaternion has norm {norms[bad[0]]:.3f}, expected 1"
        )
    off = np.abs(norms - 1.0) > 0.01
    if off.any():
        warnings.append(f"{joint}: {int(off.sum())} quaternions off unit norm (up to "
                        f"{np.abs(norms - 1).max():.3f}), normalised")
    return rot.quat_to_mat(q)
