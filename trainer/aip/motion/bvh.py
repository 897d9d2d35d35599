"""BVH reader: any hierarchy, per-joint channel order, position channels on any joint.

Written here rather than taken from PyPI: the maintained packages (`bvh`, `bvhio`, `pymo`) either
parse only (no forward kinematics), pull in heavy dependencies, or do not report the file and line
of a malformed file; the format is small enough that an own parser with precise errors is the
safer boundary.

Semantics:
- Rotation channels compose intrinsically in the order listed: "Zrotation Xrotation Yrotation"
  means R = Rz Rx Ry (the usual BVH reading); angles in degrees.
- Position channels replace the matching component of the joint's OFFSET (the Bandai-Namco files
  carry 6 channels on every joint; for a root, whose OFFSET is usually zero, this is the usual
  world translation).
- "End Site" blocks become joints named "<parent>_End" without channels.
- Units: "cm", "m", "inch" or "auto" (a skeleton taller than 10 units is taken as centimetres).
- Up axis: "y", "z" or "auto" (the axis along which the joints spread most over the clip).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aip.motion import rotations as rot
from aip.motion.skeleton import MotionImportError, SkeletonMotion, forward_kinematics, y_up_to_z_up

CHANNELS = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")
UNIT_SCALE = {"m": 1.0, "cm": 0.01, "inch": 0.0254}


class BvhError(MotionImportError):
    """A BVH file that does not follow the format; the message names file and line."""


@dataclass
class BvhJoint:
    name: str
    parent: int  # -1 for the root
    offset: np.ndarray  # (3,) file units
    channels: list[str] = field(default_factory=list)
    channel_start: int = 0  # first column of this joint in a frame line
    line: int = 0


@dataclass
class BvhFile:
    path: str
    joints: list[BvhJoint]
    frame_time_s: float
    frames: np.ndarray  # (T, C) raw channel values
    warnings: list[str] = field(default_factory=list)

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time_s

    @property
    def num_channels(self) -> int:
        return sum(len(j.channels) for j in self.joints)


# ---------------------------------------------------------------------------------------------
# Parsing
# ---------------------------------------------------------------------------------------------


class _Tokens:
    """Whitespace tokens of the HIERARCHY part, each with its line number."""

    def __init__(self, path: str, lines: list[str]):
        self.path = path
        self.items: list[tuple[str, int]] = []
        for n, line in enumerate(lines, start=1):
            for tok in line.split():
                self.items.append((tok, n))
        self.pos = 0

    def error(self, expected: str, found: str | None = None, line: int | None = None) -> BvhError:
        if line is None:
            line = self.items[min(self.pos, len(self.items) - 1)][1] if self.items else 1
        found = found if found is not None else self.peek() or "end of file"
        return BvhError(f"{self.path}:{line}: expected {expected}, found {found!r}")

    def peek(self) -> str | None:
        return self.items[self.pos][0] if self.pos < len(self.items) else None

    def line(self) -> int:
        return self.items[min(self.pos, len(self.items) - 1)][1] if self.items else 1

    def take(self, expected: str | None = None) -> str:
        tok = self.peek()
        if tok is None:
            raise self.error(expected or "more input", "end of file")
        if expected is not None and tok != expected:
            raise self.error(repr(expected))
        self.pos += 1
        return tok

    def word(self, what: str) -> str:
        """Any token that is not a brace (a joint name)."""
        tok = self.peek()
        if tok is None or tok in ("{", "}"):
            raise self.error(what)
        self.pos += 1
        return tok

    def number(self, what: str) -> float:
        tok = self.peek()
        try:
            value = float(tok) if tok is not None else None
        except ValueError:
            value = None
        if value is None or not np.isfinite(value):
            raise self.error(what)
        self.pos += 1
        return value


def _parse_joint(toks: _Tokens, joints: list[BvhJoint], parent: int, name: str, line: int) -> None:
    toks.take("{")
    index = len(joints)
    if any(j.name == name for j in joints):
        raise BvhError(f"{toks.path}:{line}: joint name {name!r} used twice")
    joint = BvhJoint(name, parent, np.zeros(3), line=line)
    joints.append(joint)
    toks.take("OFFSET")
    joint.offset = np.array([toks.number(f"OFFSET {axis} number") for axis in "xyz"])
    if toks.peek() == "CHANNELS":
        toks.take()
        count_line = toks.line()
        count = toks.number("channel count")
        if count != int(count) or not 0 <= count <= 6:
            raise toks.error("a channel count of 0 to 6", str(count), count_line)
        for _ in range(int(count)):
            ch = toks.peek()
            if ch not in CHANNELS:
                raise toks.error(f"one of {', '.join(CHANNELS)} ({int(count)} channels declared)")
            joint.channels.append(toks.take())
        if len(set(joint.channels)) != len(joint.channels):
            raise BvhError(f"{toks.path}:{count_line}: joint {name!r} repeats a channel")
    while True:
        tok = toks.peek()
        if tok == "}":
            toks.take()
            return
        if tok == "JOINT":
            toks.take()
            child_line = toks.line()
            _parse_joint(toks, joints, index, toks.word("joint name"), child_line)
        elif tok == "End":
            end_line = toks.line()
            toks.take()
            toks.take("Site")
            toks.take("{")
            toks.take("OFFSET")
            offset = np.array([toks.number(f"End Site OFFSET {axis} number") for axis in "xyz"])
            toks.take("}")
            joints.append(BvhJoint(f"{name}_End", index, offset, line=end_line))
        else:
            raise toks.error("JOINT, End Site or '}'")


def parse(path: str | Path, text: str | None = None) -> BvhFile:
    """Parse a BVH file (or `text` as if it were that file)."""
    path = str(path)
    if text is None:
        try:
            text = Path(path).read_text(errors="strict")
        except (OSError, UnicodeDecodeError) as e:
            raise BvhError(f"{path}: cannot read ({e})") from e
    lines = text.splitlines()

    # Split at MOTION.
    motion_at = next((i for i, ln in enumerate(lines) if ln.strip() == "MOTION"), None)
    if motion_at is None:
        raise BvhError(f"{path}:{len(lines) + 1}: expected a MOTION section, found end of file")
    toks = _Tokens(path, lines[:motion_at])
    toks.take("HIERARCHY")
    toks.take("ROOT")
    root_line = toks.line()
    joints: list[BvhJoint] = []
    _parse_joint(toks, joints, -1, toks.word("root name"), root_line)
    if toks.peek() is not None:
        raise toks.error("MOTION after the root joint's closing '}' (one ROOT per file)")

    start = 0
    for j in joints:
        j.channel_start = start
        start += len(j.channels)
    n_channels = start
    if n_channels == 0:
        raise BvhError(f"{path}:{root_line}: the hierarchy declares no channels")

    # MOTION header: "Frames: N" and "Frame Time: dt".
    def header(offset: int, key: str) -> str:
        n = motion_at + 1 + offset
        line = lines[n].strip() if n < len(lines) else ""
        if not line.startswith(key):
            raise BvhError(f"{path}:{n + 1}: expected {key!r}, found {line or 'end of file'!r}")
        return line[len(key):].strip()

    frames_text, dt_text = header(0, "Frames:"), header(1, "Frame Time:")
    try:
        declared = int(frames_text)
        frame_time = float(dt_text)
    except ValueError:
        raise BvhError(
            f"{path}:{motion_at + 2}: expected an integer frame count and a frame time, "
            f"found {frames_text!r} and {dt_text!r}"
        ) from None
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise BvhError(f"{path}:{motion_at + 3}: expected a positive frame time, found {dt_text!r}")
    if declared < 1:
        raise BvhError(f"{path}:{motion_at + 2}: expected at least one frame, found {declared}")

    # Frame lines: exactly n_channels finite numbers each.
    rows = []
    first = motion_at + 3
    for n in range(first, len(lines)):
        if not lines[n].strip():
            continue
        fields = lines[n].split()
        if len(fields) != n_channels:
            raise BvhError(
                f"{path}:{n + 1}: expected {n_channels} channel values (the hierarchy's channels), "
                f"found {len(fields)}"
            )
        try:
            row = np.array(fields, dtype=float)
        except ValueError:
            raise BvhError(f"{path}:{n + 1}: expected {n_channels} numbers, found non-numeric text") from None
        if not np.all(np.isfinite(row)):
            raise BvhError(f"{path}:{n + 1}: expected finite numbers, found NaN or infinity")
        rows.append(row)
    warnings = []
    if len(rows) < declared:
        raise BvhError(
            f"{path}:{len(lines) + 1}: truncated: the header declares {declared} frames, "
            f"found {len(rows)}"
        )
    if len(rows) > declared:
        warnings.append(f"header declares {declared} frames, file holds {len(rows)}: all are used")
    return BvhFile(path, joints, frame_time, np.stack(rows), warnings)


# ---------------------------------------------------------------------------------------------
# Forward kinematics
# ---------------------------------------------------------------------------------------------


def local_transforms(bvh: BvhFile) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame local rotations (T, J, 3, 3) and translations (T, J, 3), file units."""
    T, J = bvh.frames.shape[0], len(bvh.joints)
    rots = np.broadcast_to(np.eye(3), (T, J, 3, 3)).copy()
    trans = np.empty((T, J, 3))
    for j, joint in enumerate(bvh.joints):
        trans[:, j] = joint.offset
        order, angles = "", []
        for k, ch in enumerate(joint.channels):
            col = bvh.frames[:, joint.channel_start + k]
            axis = "xyz".index(ch[0].lower())
            if ch.endswith("position"):
                trans[:, j, axis] = col
            else:
                order += ch[0].lower()
                angles.append(np.deg2rad(col))
        if order:
            r = None
            for axis, a in zip(order, angles, strict=True):
                m = rot.axis_rotation(axis, a)
                r = m if r is None else r @ m
            rots[:, j] = r
    return rots, trans


def _guess_scale(bvh: BvhFile) -> tuple[str, float]:
    """Units from the skeleton's size: the longest root-to-leaf chain of offsets."""
    length = np.zeros(len(bvh.joints))
    for j, joint in enumerate(bvh.joints):
        if joint.parent >= 0:
            length[j] = length[joint.parent] + np.linalg.norm(joint.offset)
    chain = float(length.max()) if len(length) else 0.0
    return ("cm", 0.01) if chain > 10.0 else ("m", 1.0)


def to_skeleton_motion(bvh: BvhFile, units: str = "auto", up: str = "auto") -> SkeletonMotion:
    """World positions in metres, z up."""
    if units == "auto":
        units, scale = _guess_scale(bvh)
    elif units in UNIT_SCALE:
        scale = UNIT_SCALE[units]
    else:
        raise BvhError(f"{bvh.path}: units must be auto, {', '.join(UNIT_SCALE)}; got {units!r}")
    rots, trans = local_transforms(bvh)
    pos = forward_kinematics([j.parent for j in bvh.joints], rots, trans) * scale
    if up == "auto":
        spread = pos.max(axis=1) - pos.min(axis=1)  # (T, 3)
        up = "y" if np.median(spread[:, 1]) >= np.median(spread[:, 2]) else "z"
    if up == "y":
        pos = y_up_to_z_up(pos)
    elif up != "z":
        raise BvhError(f"{bvh.path}: up axis must be auto, y or z; got {up!r}")
    meta = {"units": units, "up_axis": up, "source_fps": bvh.fps, "warnings": list(bvh.warnings)}
    return SkeletonMotion(
        bvh.path, bvh.fps, [j.name for j in bvh.joints], [j.parent for j in bvh.joints], pos, meta
    )


def load(path: str | Path, units: str = "auto", up: str = "auto") -> SkeletonMotion:
    """Read a BVH file into world joint positions (metres, z up)."""
    return to_skeleton_motion(parse(path), units, up)
