"""A source skeleton's motion, as the importers hand it to the retargeter.

Every importer (BVH, DeepMimic) turns its file into a `SkeletonMotion`: joint names and parents,
and the world position of every joint per frame, in metres, z up (converted from the file's up
axis). The retargeter only needs positions: bone directions define the boxer's rotations.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


class MotionImportError(ValueError):
    """Base of the importers' errors: a file that does not hold what its format says."""


@dataclass
class SkeletonMotion:
    """World joint positions of a source skeleton."""

    source: str  # file path (for messages and metadata)
    fps: float
    joint_names: list[str]
    parents: list[int]  # -1 for a root
    positions: np.ndarray  # (T, J, 3) metres, z up
    meta: dict = field(default_factory=dict)  # units, up axis, warnings...

    @property
    def num_frames(self) -> int:
        return int(self.positions.shape[0])

    def index(self, name: str) -> int:
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise KeyError(f"{self.source}: no joint {name!r} (has {', '.join(self.joint_names)})") from None

    def slice(self, start_s: float | None, end_s: float | None) -> SkeletonMotion:
        """Frames with start_s <= t <= end_s (None: from the start / to the end)."""
        t = np.arange(self.num_frames) / self.fps
        keep = np.ones(self.num_frames, bool)
        if start_s is not None:
            keep &= t >= start_s - 1e-9
        if end_s is not None:
            keep &= t <= end_s + 1e-9
        if keep.sum() < 2:
            raise MotionImportError(
                f"{self.source}: time range [{start_s}, {end_s}] s holds {int(keep.sum())} frame(s) "
                f"of a {t[-1]:.2f} s motion"
            )
        meta = dict(self.meta, time_range_s=[float(t[keep][0]), float(t[keep][-1])])
        return SkeletonMotion(self.source, self.fps, self.joint_names, self.parents, self.positions[keep], meta)

    def position(self, name: str) -> np.ndarray:
        return self.positions[:, self.index(name)]


def y_up_to_z_up(p: np.ndarray) -> np.ndarray:
    """(x, y, z) with y up -> (x, -z, y) with z up (a +90 degree turn about x; handedness kept)."""
    return np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1)


def forward_kinematics(
    parents: list[int], local_rot: np.ndarray, local_trans: np.ndarray
) -> np.ndarray:
    """World positions (T, J, 3) from per-frame local rotations (T, J, 3, 3) and translations
    (T, J, 3) of each joint in its parent's frame; parents must come before children."""
    T, J = local_trans.shape[:2]
    world_rot = np.empty((T, J, 3, 3))
    world_pos = np.empty((T, J, 3))
    for j, p in enumerate(parents):
        if p < 0:
            world_rot[:, j] = local_rot[:, j]
            world_pos[:, j] = local_trans[:, j]
        else:
            world_rot[:, j] = world_rot[:, p] @ local_rot[:, j]
            world_pos[:, j] = world_pos[:, p] + np.einsum("tab,tb->ta", world_rot[:, p], local_trans[:, j])
    return world_pos
