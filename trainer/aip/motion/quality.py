"""Quality figures of boxer clips, measured on the boxer model itself (MuJoCo kinematics).

Per clip: foot sliding while in contact (horizontal speed of a foot whose sole is within
`CONTACT_M` of the floor), floor penetration (lowest point of any geom below z = 0), joint-limit
violations (frames x hinges outside range; retargeting clamps, so this counts what a hand-made or
edited clip got wrong, and the retargeter's clamped excess is reported beside it), and
self-collisions (frames where two of the boxer's own geoms interpenetrate deeper than
`SELF_DEPTH_M`). Per pair: root distance and facing angle distributions.

Warnings (`ClipQuality.warnings`, in the report and on the console while building) flag a clip
that imported but is likely wrong: a retarget scale outside `SCALE_RANGE` (the source's units or
skeleton were misread), a contact fraction under `CONTACT_MIN_FRACTION` (grounding failed),
both feet off the floor for longer than `AIRBORNE_MAX_S` (boxers do not jump), a median pelvis
tilt over `PELVIS_TILT_MAX_DEG` (the up axis or the pelvis mapping is off).
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass, field

import mujoco
import numpy as np

from aip import character, names
from aip.motion import rotations as rot
from aip.motion.clip import MotionClip, PairClip

CONTACT_M = 0.02  # a sole this close to the floor counts as in contact
SELF_DEPTH_M = 0.01  # interpenetration deeper than this counts as a self-collision
SCALE_RANGE = (0.8, 1.25)  # boxer leg / source leg; this set's sources lie in 0.97-1.04
CONTACT_MIN_FRACTION = 0.5  # the report's threshold (docs/motion_data.md)
AIRBORNE_MAX_S = 1.0  # both feet off the floor for longer than this
PELVIS_TILT_MAX_DEG = 10.0  # median angle of the pelvis' up axis from the vertical; this set: 3-7


@functools.cache
def boxer_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(character.boxer_xml())


def _kinematics(clip: MotionClip, collide: bool = False):
    """Per-frame geom positions (T, G, 3) and orientations (T, G, 3, 3); with `collide`, also
    the deepest self-penetration per frame (T,)."""
    model = boxer_model()
    data = mujoco.MjData(model)
    T = clip.num_frames
    xpos = np.empty((T, model.ngeom, 3))
    xmat = np.empty((T, model.ngeom, 3, 3))
    depth = np.zeros(T)
    floor = model.geom(names.FLOOR_GEOM).id
    for t in range(T):
        data.qpos[:] = clip.qpos[t]
        if collide:
            mujoco.mj_fwdPosition(model, data)
            for c in data.contact[: data.ncon]:
                if c.geom1 != floor and c.geom2 != floor:
                    depth[t] = max(depth[t], -c.dist)
        else:
            mujoco.mj_kinematics(model, data)
        xpos[t] = data.geom_xpos
        xmat[t] = data.geom_xmat.reshape(-1, 3, 3)
    return xpos, xmat, depth


def _lowest(xpos: np.ndarray, xmat: np.ndarray) -> np.ndarray:
    """Lowest point (z) of every geom but the floor, per frame: (T, G)."""
    model = boxer_model()
    low = np.full(xpos.shape[:2], np.inf)
    for g in range(model.ngeom):
        kind, size = model.geom_type[g], model.geom_size[g]
        z = xpos[:, g, 2]
        if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            low[:, g] = z - size[0]
        elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            low[:, g] = z - np.abs(xmat[:, g, 2, 2]) * size[1] - size[0]
        elif kind == mujoco.mjtGeom.mjGEOM_BOX:
            low[:, g] = z - np.abs(xmat[:, g, 2, :]) @ size
    return low


def lowest_geom_points(clip: MotionClip) -> np.ndarray:
    """Lowest point of the whole boxer per frame (T,)."""
    xpos, xmat, _ = _kinematics(clip)
    return _lowest(xpos, xmat).min(axis=1)


@dataclass
class ClipQuality:
    name: str
    seconds: float
    foot_slide_mean_m_s: float  # mean horizontal speed of the foot box while in contact
    foot_slide_p95_m_s: float
    contact_fraction: float  # frames x feet in contact
    penetration_max_m: float  # deepest floor penetration of any geom
    limit_violations: int  # frames x hinges outside the joint range
    clamped_deg_max: float  # largest excess clamped away by the retargeter
    self_collision_frames: int
    self_collision_depth_max_m: float
    airborne_max_s: float = 0.0  # longest stretch with both feet off the floor
    pelvis_tilt_median_deg: float = 0.0  # median angle of the pelvis' up axis from the vertical
    warnings: list[str] = field(default_factory=list)

    def row(self) -> str:
        return (
            f"{self.name:<34} {self.seconds:6.2f} s  slide {self.foot_slide_mean_m_s:5.3f}/"
            f"{self.foot_slide_p95_m_s:5.3f} m/s (contact {self.contact_fraction:4.2f})  "
            f"pen {self.penetration_max_m * 1000:5.1f} mm  limits {self.limit_violations:3d} "
            f"(clamped {self.clamped_deg_max:5.1f} deg)  self {self.self_collision_frames:4d} fr "
            f"{self.self_collision_depth_max_m * 1000:5.1f} mm"
        )


def clip_quality(clip: MotionClip) -> ClipQuality:
    model = boxer_model()
    xpos, xmat, depth = _kinematics(clip, collide=True)
    low = _lowest(xpos, xmat)
    speeds, in_contact = [], []
    for foot in names.FOOT_GEOMS:
        g = model.geom(foot).id
        contact = low[:, g] < CONTACT_M
        v = np.linalg.norm(np.gradient(xpos[:, g, :2], 1.0 / clip.fps, axis=0), axis=-1)
        speeds.append(v[contact])
        in_contact.append(contact)
    slide = np.concatenate(speeds)
    lo = np.array([character.joint_range_rad(j)[0] for j in names.JOINTS])
    hi = np.array([character.joint_range_rad(j)[1] for j in names.JOINTS])
    violations = int(np.sum((clip.hinges < lo - 1e-6) | (clip.hinges > hi + 1e-6)))
    clamped = clip.meta.get("retarget", {}).get("clamped_joints", {})
    airborne = ~np.any(in_contact, axis=0)
    longest = max((len(run) for run in np.split(airborne, np.flatnonzero(np.diff(airborne)) + 1) if run[0]),
                  default=0)  # fmt: skip
    q = clip.root_quat
    tilt = np.rad2deg(np.arccos(np.clip(1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2), -1.0, 1.0)))
    quality = ClipQuality(
        name=clip.name,
        seconds=round(clip.duration_s, 3),
        foot_slide_mean_m_s=float(slide.mean()) if slide.size else 0.0,
        foot_slide_p95_m_s=float(np.percentile(slide, 95)) if slide.size else 0.0,
        contact_fraction=float(np.mean(in_contact)),
        penetration_max_m=float(max(0.0, -low.min())),
        limit_violations=violations,
        clamped_deg_max=float(max((v["max_deg"] for v in clamped.values()), default=0.0)),
        self_collision_frames=int(np.sum(depth > SELF_DEPTH_M)),
        self_collision_depth_max_m=float(depth.max()),
        airborne_max_s=round(longest / clip.fps, 3),
        pelvis_tilt_median_deg=round(float(np.median(tilt)), 2),
    )
    quality.warnings = clip_warnings(quality, clip.meta.get("retarget", {}).get("scale"))
    return quality


def clip_warnings(q: ClipQuality, scale: float | None) -> list[str]:
    """What looks wrong in a clip that imported (module doc: the four checks and why)."""
    out = []
    lo, hi = SCALE_RANGE
    if scale is not None and not lo <= scale <= hi:
        out.append(f"retarget scale {scale:.3f} outside {lo}-{hi} (source units or skeleton misread?)")
    if q.contact_fraction < CONTACT_MIN_FRACTION:
        out.append(f"contact fraction {q.contact_fraction:.2f} under {CONTACT_MIN_FRACTION} (grounding failed?)")
    if q.airborne_max_s > AIRBORNE_MAX_S:
        out.append(f"both feet off the floor for {q.airborne_max_s:.2f} s (more than {AIRBORNE_MAX_S:g} s)")
    if q.pelvis_tilt_median_deg > PELVIS_TILT_MAX_DEG:
        out.append(f"median pelvis tilt {q.pelvis_tilt_median_deg:.1f} deg over {PELVIS_TILT_MAX_DEG:g} deg "
                   f"(up axis or pelvis mapping off?)")
    return out


@dataclass
class PairQuality:
    name: str
    seconds: float
    distance_m: dict  # min, p5, median, p95, max of the root distance (floor plane)
    facing_deg: dict  # p50, p95, max of each fighter's heading error toward the other
    actors: tuple[ClipQuality, ClipQuality]

    def row(self) -> str:
        d, f = self.distance_m, self.facing_deg
        return (
            f"{self.name:<34} {self.seconds:6.2f} s  distance {d['min']:.2f}/{d['median']:.2f}/"
            f"{d['max']:.2f} m (min/median/max)  facing error p50 {f['p50']:4.1f} p95 "
            f"{f['p95']:4.1f} max {f['max']:4.1f} deg"
        )


def facing_errors(pair: PairClip) -> tuple[np.ndarray, np.ndarray]:
    """Root distance (T,) and the heading error of both fighters toward the other (T, 2), deg."""
    red, blue = pair.actors
    delta = blue.root_pos[:, :2] - red.root_pos[:, :2]
    dist = np.linalg.norm(delta, axis=-1)
    errors = []
    for clip, d in ((red, delta), (blue, -delta)):
        bearing = np.arctan2(d[:, 1], d[:, 0])
        err = np.angle(np.exp(1j * (rot.heading_yaw(clip.root_quat) - bearing)))
        errors.append(np.rad2deg(np.abs(err)))
    return dist, np.stack(errors, axis=-1)


def pair_quality(pair: PairClip) -> PairQuality:
    dist, err = facing_errors(pair)
    return PairQuality(
        name=pair.name,
        seconds=round(pair.duration_s, 3),
        distance_m={k: round(float(v), 3) for k, v in zip(
            ("min", "p5", "median", "p95", "max"), np.percentile(dist, [0, 5, 50, 95, 100]), strict=True)},
        facing_deg={k: round(float(v), 1) for k, v in zip(
            ("p50", "p95", "max"), np.percentile(err, [50, 95, 100]), strict=True)},
        actors=tuple(clip_quality(a) for a in pair.actors),
    )  # fmt: skip


def as_dict(q: ClipQuality | PairQuality) -> dict:
    return asdict(q)
