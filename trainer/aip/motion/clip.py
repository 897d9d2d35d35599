"""Motion clips of the boxer: one actor (`MotionClip`) or two on one timeline (`PairClip`).

A clip is the boxer's qpos per frame at a fixed rate:

    qpos[t] = [root x, y, z (m, world, z up), root quat w, x, y, z, 28 hinges (rad, names.JOINTS)]

Velocities are derived, never stored, so that they always agree with the positions: `qvel()`
gives MuJoCo's free-joint layout (root linear velocity in the world frame, root angular velocity
in the pelvis' local frame, hinge rates), by central differences of `mj_differentiatePos`-style
quaternion logs.

File format (`.npz`, written with numpy, readable without pickle):
    format      "aip.motion_clip/1" or "aip.pair_clip/1"
    name, fps   clip name, frames per second (float)
    qpos        (T, 35) float64; a pair stores `qpos_red` and `qpos_blue`
    labels      (T,) unicode strings, one label per frame (absent when unlabelled);
                a pair stores `labels_red` / `labels_blue`
    meta        JSON text: source file, source fps, licence, attribution, composed (bool),
                time range, retarget info...; a pair also stores `meta_red` / `meta_blue`
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aip import names
from aip.motion import rotations as rot

CLIP_FORMAT = "aip.motion_clip/1"
# Left <-> right hinge names.
_MIRROR = {
    j: j.replace("right_", "left_") if j.startswith("right_") else j.replace("left_", "right_")
    for j in names.JOINTS
    if j.startswith(("right_", "left_"))
}
PAIR_FORMAT = "aip.pair_clip/1"


class ClipError(ValueError):
    """A clip or clip file that does not hold what the format says."""


def _check_qpos(name: str, qpos: np.ndarray) -> np.ndarray:
    qpos = np.asarray(qpos, dtype=np.float64)
    if qpos.ndim != 2 or qpos.shape[1] != names.NQ_BOXER:
        raise ClipError(
            f"clip {name!r}: qpos must be (frames, {names.NQ_BOXER}) "
            f"(root 7 + {names.N_HINGES} hinges), got {qpos.shape}"
        )
    if qpos.shape[0] < 1:
        raise ClipError(f"clip {name!r}: no frames")
    if not np.all(np.isfinite(qpos)):
        raise ClipError(f"clip {name!r}: qpos holds NaN or infinity")
    return qpos


@dataclass
class MotionClip:
    """One actor's motion: qpos per frame at `fps`."""

    name: str
    fps: float
    qpos: np.ndarray  # (T, 35)
    meta: dict = field(default_factory=dict)
    labels: np.ndarray | None = None  # (T,) str

    def __post_init__(self) -> None:
        self.qpos = _check_qpos(self.name, self.qpos)
        if not self.fps > 0:
            raise ClipError(f"clip {self.name!r}: fps must be > 0, got {self.fps}")
        self.fps = float(self.fps)
        # Unit root quaternions, sign-continuous over time (so differences and interpolation
        # take the short way).
        q = rot.normalize(self.qpos[:, 3:7])
        flips = np.sum(q[1:] * q[:-1], axis=-1) < 0
        sign = np.concatenate([[1.0], np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)])
        self.qpos[:, 3:7] = q * sign[:, None]
        if self.labels is not None:
            self.labels = np.asarray(self.labels, dtype=str)
            if self.labels.shape != (self.num_frames,):
                raise ClipError(
                    f"clip {self.name!r}: {self.labels.shape[0]} labels for {self.num_frames} frames"
                )

    # -- shape -----------------------------------------------------------------------------

    @property
    def num_frames(self) -> int:
        return int(self.qpos.shape[0])

    @property
    def duration_s(self) -> float:
        """Time from the first to the last frame."""
        return (self.num_frames - 1) / self.fps

    @property
    def root_pos(self) -> np.ndarray:
        return self.qpos[:, 0:3]

    @property
    def root_quat(self) -> np.ndarray:
        return self.qpos[:, 3:7]

    @property
    def hinges(self) -> np.ndarray:
        return self.qpos[:, 7:]

    # -- velocities ------------------------------------------------------------------------

    def qvel(self) -> np.ndarray:
        """(T, 34) velocities in MuJoCo's free-joint layout (central differences)."""
        dt = 1.0 / self.fps
        T = self.num_frames
        if T == 1:
            return np.zeros((1, names.NV_BOXER))
        # Forward differences between consecutive frames, each exactly what
        # mj_differentiatePos returns (root angular part in the earlier frame's local axes).
        step = np.empty((T - 1, names.NV_BOXER))
        step[:, 0:3] = np.diff(self.qpos[:, 0:3], axis=0)
        step[:, 3:6] = rot.quat_diff_local(self.qpos[:-1, 3:7], self.qpos[1:, 3:7])
        step[:, 6:] = np.diff(self.qpos[:, 7:], axis=0)
        step /= dt
        # Central: the mean of the step before and after each frame; one-sided at the ends.
        vel = np.empty((T, names.NV_BOXER))
        vel[0], vel[-1] = step[0], step[-1]
        vel[1:-1] = 0.5 * (step[:-1] + step[1:])
        return vel

    # -- editing ---------------------------------------------------------------------------

    def frame_times(self) -> np.ndarray:
        return np.arange(self.num_frames) / self.fps

    def sample(self, times_s: np.ndarray) -> np.ndarray:
        """qpos at arbitrary times (clamped to the clip): linear, root quaternion slerped."""
        t = np.clip(np.asarray(times_s, dtype=float) * self.fps, 0.0, self.num_frames - 1)
        i0 = np.minimum(np.floor(t).astype(int), self.num_frames - 1)
        i1 = np.minimum(i0 + 1, self.num_frames - 1)
        w = t - i0
        a, b = self.qpos[i0], self.qpos[i1]
        out = a + (b - a) * w[:, None]
        out[:, 3:7] = rot.quat_slerp(a[:, 3:7], b[:, 3:7], w)
        return out

    def resample(self, fps: float) -> MotionClip:
        """The same motion at another frame rate (labels take the nearest frame's)."""
        n = int(np.floor(self.duration_s * fps + 1e-9)) + 1
        times = np.arange(n) / fps
        labels = None
        if self.labels is not None:
            labels = self.labels[np.clip(np.round(times * self.fps).astype(int), 0, self.num_frames - 1)]
        meta = dict(self.meta, resampled_from_fps=self.fps)
        return MotionClip(self.name, fps, self.sample(times), meta, labels)

    def slice(self, start_s: float, end_s: float, name: str | None = None) -> MotionClip:
        """Frames with start_s <= t <= end_s (times from the clip's first frame)."""
        t = self.frame_times()
        keep = (t >= start_s - 1e-9) & (t <= end_s + 1e-9)
        if not keep.any():
            raise ClipError(f"clip {self.name!r}: no frames in [{start_s}, {end_s}] s")
        labels = None if self.labels is None else self.labels[keep]
        meta = dict(self.meta)
        offset = float(meta.get("time_range_s", [0.0, 0.0])[0])
        meta["time_range_s"] = [offset + float(t[keep][0]), offset + float(t[keep][-1])]
        return MotionClip(name or self.name, self.fps, self.qpos[keep].copy(), meta, labels)

    def mirrored(self, name: str | None = None) -> MotionClip:
        """The motion reflected left-right (world y -> -y): an orthodox boxer becomes a southpaw.

        Conjugating by the reflection keeps rotations about y and negates those about x and z,
        and left and right hinges swap (their ranges are mirror images of each other).
        """
        q = self.qpos.copy()
        q[:, 1] *= -1.0
        q[:, 3:7] *= np.array([1.0, -1.0, 1.0, -1.0])
        for k, joint in enumerate(names.JOINTS):
            other = _MIRROR.get(joint, joint)
            sign = -1.0 if joint[-2:] in ("_x", "_z") else 1.0
            q[:, 7 + names.JOINTS.index(other)] = sign * self.qpos[:, 7 + k]
        labels = None
        if self.labels is not None:
            swap = {"punch_left": "punch_right", "punch_right": "punch_left",
                    "step_left": "step_right", "step_right": "step_left"}  # fmt: skip
            labels = np.array([swap.get(lab, lab) for lab in self.labels])
        meta = dict(self.meta, mirrored=not self.meta.get("mirrored", False))
        return MotionClip(name or f"{self.name}_mirror", self.fps, q, meta, labels)

    # -- files -----------------------------------------------------------------------------

    def save(self, path: str | Path) -> None:
        arrays = {
            "format": np.array(CLIP_FORMAT),
            "name": np.array(self.name),
            "fps": np.array(self.fps),
            "qpos": self.qpos,
            "meta": np.array(json.dumps(self.meta, sort_keys=True)),
        }
        if self.labels is not None:
            arrays["labels"] = self.labels
        np.savez_compressed(Path(path), **arrays)

    @classmethod
    def load(cls, path: str | Path) -> MotionClip:
        with _open(path, CLIP_FORMAT) as z:
            return cls(
                name=str(z["name"]),
                fps=float(z["fps"]),
                qpos=z["qpos"],
                meta=json.loads(str(z["meta"])),
                labels=z["labels"] if "labels" in z.files else None,
            )


@dataclass
class PairClip:
    """Two actors on one timeline and one world frame; actors[i] plays names.FIGHTERS[i]."""

    name: str
    fps: float
    actors: tuple[MotionClip, MotionClip]
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if len(self.actors) != len(names.FIGHTERS):
            raise ClipError(f"pair {self.name!r}: {len(self.actors)} actors, expected 2")
        for role, actor in zip(names.FIGHTERS, self.actors, strict=True):
            if actor.fps != self.fps:
                raise ClipError(f"pair {self.name!r}: {role} at {actor.fps} fps, pair at {self.fps}")
        n0, n1 = (a.num_frames for a in self.actors)
        if n0 != n1:
            raise ClipError(f"pair {self.name!r}: red has {n0} frames, blue {n1}")
        self.actors = tuple(self.actors)

    @property
    def num_frames(self) -> int:
        return self.actors[0].num_frames

    @property
    def duration_s(self) -> float:
        return self.actors[0].duration_s

    def actor(self, role: str) -> MotionClip:
        if role not in names.FIGHTERS:
            raise KeyError(f"unknown role {role!r}; valid: {', '.join(names.FIGHTERS)}")
        return self.actors[names.FIGHTERS.index(role)]

    def qpos(self) -> np.ndarray:
        """(T, 70): the arena's qpos layout (red block, then blue)."""
        return np.concatenate([a.qpos for a in self.actors], axis=1)

    def qvel(self) -> np.ndarray:
        """(T, 68): the arena's qvel layout."""
        return np.concatenate([a.qvel() for a in self.actors], axis=1)

    def save(self, path: str | Path) -> None:
        arrays = {
            "format": np.array(PAIR_FORMAT),
            "name": np.array(self.name),
            "fps": np.array(self.fps),
            "meta": np.array(json.dumps(self.meta, sort_keys=True)),
        }
        for role, actor in zip(names.FIGHTERS, self.actors, strict=True):
            arrays[f"qpos_{role}"] = actor.qpos
            arrays[f"meta_{role}"] = np.array(json.dumps(actor.meta, sort_keys=True))
            arrays[f"name_{role}"] = np.array(actor.name)
            if actor.labels is not None:
                arrays[f"labels_{role}"] = actor.labels
        np.savez_compressed(Path(path), **arrays)

    @classmethod
    def load(cls, path: str | Path) -> PairClip:
        with _open(path, PAIR_FORMAT) as z:
            fps = float(z["fps"])
            actors = tuple(
                MotionClip(
                    name=str(z[f"name_{role}"]),
                    fps=fps,
                    qpos=z[f"qpos_{role}"],
                    meta=json.loads(str(z[f"meta_{role}"])),
                    labels=z[f"labels_{role}"] if f"labels_{role}" in z.files else None,
                )
                for role in names.FIGHTERS
            )
            return cls(str(z["name"]), fps, actors, json.loads(str(z["meta"])))


def _open(path: str | Path, expected_format: str):
    """Open a clip file and check its format tag."""
    path = Path(path)
    try:
        z = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as e:
        raise ClipError(f"{path}: not a clip file ({e})") from e
    found = str(z["format"]) if "format" in z.files else "no format tag"
    if found != expected_format:
        z.close()
        raise ClipError(f"{path}: expected format {expected_format!r}, found {found!r}")
    return z
