"""Reference clips for the tracker: every single-actor clip and its mirror at the policy rate.

Frames of all clips are stacked (frame-major); per frame the library holds qpos (35), qvel (34),
world body positions (B, 3) and the centre of mass (3), as recorded (the clip's own placement).
A reference is played in the arena under a placement: turned by `yaw` about the clip's pivot xy,
the pivot moved to `anchor` xy (the same transform as `aip.env.place`).

    lib = ReferenceLibrary.build(model, layout, clips, policy_hz)
    lib.ahead(frame, (1, 2, 8))      # (n, 3) frame indices k steps on, held at the clip's end
    lib.placed_qpos(frames, place)   # reference poses in the world
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from aip import rules
from aip.env import ArenaLayout, place, rotate_z

# a placement row: yaw, anchor x, anchor y, pivot x, pivot y
PLACE_SIZE = 5


# a reference clip is refused where a hinge leaves its range by more than this, or its root
# moves farther than MAX_ROOT_JUMP_M between two frames (docs/rules.md "Reference clips")
RANGE_TOLERANCE_RAD = rules.REFERENCE_RANGE_TOLERANCE_RAD
MAX_ROOT_JUMP_M = rules.REFERENCE_MAX_ROOT_JUMP_M


class ReferenceError(ValueError):
    """A reference clip the tracker must not be asked to follow."""


def check_clip(name: str, qpos: np.ndarray, hinge_range: np.ndarray, source: str = "", first_line: int = 0) -> None:
    """Refuse non-finite frames, hinges out of range and root jumps, naming the frame (and, given
    the clip's source file and the line of its first frame, the file and line)."""
    def where(t: int) -> str:
        at = f"{source}:{first_line + t}: " if source and first_line else f"{source}: " if source else ""
        return f"{at}clip {name!r} frame {t}"

    bad = ~np.isfinite(qpos).all(-1)
    if bad.any():
        raise ReferenceError(f"{where(int(np.argmax(bad)))}: non-finite values")
    hinges = qpos[:, 7:]
    over = np.maximum(hinge_range[:, 0] - hinges, hinges - hinge_range[:, 1])
    if (over > RANGE_TOLERANCE_RAD).any():
        t, j = np.unravel_index(int(np.argmax(over > RANGE_TOLERANCE_RAD)), over.shape)
        from aip import names

        raise ReferenceError(
            f"{where(int(t))}: hinge {names.JOINTS[j]} = {hinges[t, j]:.3f} rad is outside its "
            f"range [{hinge_range[j, 0]:.3f}, {hinge_range[j, 1]:.3f}] (tolerance {RANGE_TOLERANCE_RAD:.3f})"
        )
    jump = np.linalg.norm(np.diff(qpos[:, 0:3], axis=0), axis=-1)
    if len(jump) and (jump > MAX_ROOT_JUMP_M).any():
        t = int(np.argmax(jump > MAX_ROOT_JUMP_M))
        raise ReferenceError(
            f"{where(t + 1)}: the root jumps {jump[t]:.3f} m from the frame before "
            f"(at most {MAX_ROOT_JUMP_M:.3f} m)"
        )


def hinge_ranges(model: mujoco.MjModel, qvel_idx: np.ndarray) -> np.ndarray:
    """(J, 2) model range of each hinge of a fighter (its qvel indices, the root's 6 first);
    an unlimited hinge is (-inf, inf)."""
    joints = [model.dof_jntid[d] for d in np.asarray(qvel_idx)[6:]]
    limited = np.asarray(model.jnt_limited[joints], dtype=bool)
    return np.where(limited[:, None], model.jnt_range[joints], [[-np.inf, np.inf]])


def check_library(path, clips, hinge_range: np.ndarray) -> None:
    """check_clip on every clip of a clip-player library (aip.clip_player.load_library) that a
    fighter with these hinges plays, naming the file and line: the runtime's
    check_reference_clips refuses the same clips."""
    nq = 7 + len(hinge_range)
    for c in clips:
        if c.frames.shape[1] == nq:
            check_clip(c.name, c.frames, hinge_range, str(path), c.first_line)


@dataclass
class ReferenceLibrary:
    qpos: np.ndarray  # (M, 35)
    qvel: np.ndarray  # (M, 34)
    xpos: np.ndarray  # (M, B, 3) world body positions of the recorded frame
    com: np.ndarray  # (M, 3) centre of mass of the recorded frame
    weight: np.ndarray  # (M,) sampling weight of each frame
    clip_of: np.ndarray  # (M,) clip index of each frame
    clip_start: np.ndarray  # (C,) first frame of each clip
    clip_len: np.ndarray  # (C,) frames of each clip
    names: list[str]

    @property
    def num_frames(self) -> int:
        return len(self.qpos)

    def remaining(self, frame: np.ndarray) -> np.ndarray:
        """Frames left after `frame` in its clip (0 at the last frame)."""
        c = self.clip_of[frame]
        return self.clip_start[c] + self.clip_len[c] - 1 - frame

    def ahead(self, frame: np.ndarray, offsets) -> np.ndarray:
        """(n, R) indices `offsets` frames after each frame, held at its clip's last frame."""
        frame = np.asarray(frame)
        left = self.remaining(frame)
        off = np.asarray(offsets)[None, :]
        return frame[:, None] + np.minimum(off, left[:, None])

    def placed_qpos(self, frames: np.ndarray, at: np.ndarray) -> np.ndarray:
        """(..., 35) world reference poses of frames (...) under placements at (..., 5)."""
        shape = frames.shape
        f, a = frames.reshape(-1), at.reshape(-1, PLACE_SIZE)
        q, _ = place(self.qpos[f], np.zeros((len(f), self.qvel.shape[1])), a[:, 0], a[:, 1:3], a[:, 3:5])
        return q.reshape(shape + (self.qpos.shape[1],))

    def placed_xy(self, frames: np.ndarray, at: np.ndarray) -> np.ndarray:
        """(..., 2) the root xy of placed_qpos alone (the same operations on those columns)."""
        shape = frames.shape
        f, a = frames.reshape(-1), at.reshape(-1, PLACE_SIZE)
        rel = self.qpos[f, 0:3].copy()
        rel[:, 0:2] -= a[:, 3:5]
        pos = rotate_z(rel, a[:, 0])
        pos[:, 0:2] += a[:, 1:3]
        return pos[:, 0:2].reshape(shape + (2,))

    def placed_qvel(self, frames: np.ndarray, at: np.ndarray) -> np.ndarray:
        """(n, 34) reference velocities (world linear, local angular, hinges) under placements."""
        _, v = place(self.qpos[frames], self.qvel[frames], at[:, 0], at[:, 1:3], at[:, 3:5])
        return v

    def placed_points(self, points: np.ndarray, at: np.ndarray) -> np.ndarray:
        """World points (n, ..., 3) of the recorded frames moved by placements at (n, 5)."""
        extra = points.ndim - 2
        yaw = at[:, 0].reshape((-1,) + (1,) * extra)
        rel = points.copy()
        rel[..., 0:2] -= at[:, 3:5].reshape((-1,) + (1,) * extra + (2,))
        out = rotate_z(rel, yaw)
        out[..., 0:2] += at[:, 1:3].reshape((-1,) + (1,) * extra + (2,))
        return out

    @staticmethod
    def build(
        model: mujoco.MjModel, layout: ArenaLayout, clips, policy_hz: float, mirror: bool = True
    ) -> ReferenceLibrary:
        """clips: [(MotionClip, weight)]; with `mirror`, each clip's mirror is added unless the
        set already holds it. Body positions and centre of mass by MuJoCo kinematics of fighter
        0 of the arena."""
        todo = []
        have = {c.name for c, _ in clips}
        for clip, w in clips:
            todo.append((clip, w))
            if mirror and not clip.meta.get("mirrored") and f"{clip.name}_mirror" not in have:
                todo.append((clip.mirrored(), w))
        ids = layout.fighters[0]
        root = int(ids.body_ids[0])
        hinge_range = hinge_ranges(model, ids.qvel_idx)  # (J, 2) of fighter 0's hinges, in names.JOINTS order
        data = mujoco.MjData(model)
        base = model.key_qpos[0].copy() if model.nkey else model.qpos0.copy()
        parts = {k: [] for k in ("qpos", "qvel", "xpos", "com", "weight", "clip_of")}
        starts, lens, clip_names = [], [], []
        start = 0
        for clip, w in todo:
            c = clip.resample(policy_hz) if abs(clip.fps - policy_hz) > 1e-9 else clip
            qpos, qvel = c.qpos, c.qvel()
            check_clip(c.name, qpos, hinge_range)
            T = len(qpos)
            if T < 2:
                continue
            xpos = np.zeros((T, len(ids.body_ids), 3))
            com = np.zeros((T, 3))
            for t in range(T):
                data.qpos[:] = base
                data.qpos[ids.qpos_idx] = qpos[t]
                mujoco.mj_kinematics(model, data)
                mujoco.mj_comPos(model, data)
                xpos[t] = data.xpos[ids.body_ids]
                com[t] = data.subtree_com[root]
            k = len(clip_names)
            for key, v in (("qpos", qpos), ("qvel", qvel), ("xpos", xpos), ("com", com)):
                parts[key].append(v)
            parts["weight"].append(np.full(T, w / T))
            parts["clip_of"].append(np.full(T, k))
            starts.append(start)
            lens.append(T)
            clip_names.append(c.name)
            start += T
        if not clip_names:
            raise ValueError("the tracker has no reference clips (no single-actor clip of 2+ frames)")
        return ReferenceLibrary(
            **{k: np.concatenate(v) for k, v in parts.items()},
            clip_start=np.array(starts),
            clip_len=np.array(lens),
            names=clip_names,
        )
