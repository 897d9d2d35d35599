"""Retargeting a source skeleton's motion onto the boxer.

Method (positions only, so it works for any skeleton whose rest pose is unknown or odd):

1. A joint map names, for each of 18 canonical points (hips, spine, neck, head, shoulders,
   elbows, wrists, hip joints, knees, ankles, toes), the source joint that plays it: explicit
   maps for the three skeletons of ../shared/mocap, else a name-matching guess (CMU, Mixamo...).
2. Body orientations from bone directions, against the boxer's rest pose (limbs straight down,
   facing +x): pelvis from the hip line and the hips-to-spine direction, torso from the shoulder
   line and spine-to-neck, head from neck-to-head; each upper limb from its bone direction with
   the twist fixed by the plane of the elbow or knee (kept continuous through straight limbs);
   feet from the ankle-to-toe direction, soles kept level sideways and pitch measured from the
   clip's own flat-foot pitch.
3. Ball joints are decomposed into the boxer's hinges by intrinsic Euler angles in the hinge
   order of the body (abdomen/neck z-y-x, shoulders/hips/ankles y-x-z: see `aip.names`);
   elbows and knees take the angle between their two bones. Angles are unwrapped over time and
   clamped to the joint ranges (the excess is recorded).
4. Root: source hip centre scaled by boxer leg length / source leg length (so strides fit the
   boxer), lowered so the feet sit on the floor.
5. Feet: contact phases (sole low and slow) pin the ankle at its median position in the phase,
   with 0.1 s blends; a two-bone leg IK reaches the pinned ankle (the pelvis drops where a leg
   would have to over-stretch); no sole goes below the floor.
6. The clip is resampled to `fps` (30 Hz, the policy rate) and a last pass lifts the root by
   any remaining floor penetration of any geom.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from aip import character, names
from aip.motion import rotations as rot
from aip.motion.clip import MotionClip
from aip.motion.skeleton import MotionImportError, SkeletonMotion

SIDES = ("r", "l")
LIMB_POINTS = ("shoulder", "elbow", "wrist", "hip", "knee", "ankle", "toe")
CANONICAL: tuple[str, ...] = ("hips", "spine", "neck", "head") + tuple(
    f"{s}_{p}" for s in SIDES for p in LIMB_POINTS
)

# Explicit joint maps of the skeletons in ../shared/mocap.
SKELETON_MAPS: dict[str, dict[str, str]] = {
    # assimp's Boxing_Toes.bvh (21 joints; LeftCollar is the clavicle).
    "assimp_boxing": {
        "hips": "Hips", "spine": "Ab", "neck": "Neck", "head": "Head_End",
        **{f"{s}_{p}": f"{side}{j}" for s, side in (("r", "Right"), ("l", "Left"))
           for p, j in (("shoulder", "Shoulder"), ("elbow", "Elbow"), ("wrist", "Wrist"),
                        ("hip", "Hip"), ("knee", "Knee"), ("ankle", "Ankle"), ("toe", "Toes"))},
    },
    # Bandai-Namco Research Motiondataset (22 joints; joint_Root is a static ground node).
    "bandai_namco": {
        "hips": "Hips", "spine": "Spine", "neck": "Neck", "head": "Head",
        **{f"{s}_{p}": f"{j}_{side}" for s, side in (("r", "R"), ("l", "L"))
           for p, j in (("shoulder", "UpperArm"), ("elbow", "LowerArm"), ("wrist", "Hand"),
                        ("hip", "UpperLeg"), ("knee", "LowerLeg"), ("ankle", "Foot"),
                        ("toe", "Toes"))},
    },
    # DeepMimic humanoid3d (head and toes are points added by aip.motion.deepmimic).
    "deepmimic_humanoid3d": {
        "hips": "root", "spine": "chest", "neck": "neck", "head": "head",
        **{f"{s}_{p}": f"{side}_{j}" for s, side in (("r", "right"), ("l", "left"))
           for p, j in (("shoulder", "shoulder"), ("elbow", "elbow"), ("wrist", "wrist"),
                        ("hip", "hip"), ("knee", "knee"), ("ankle", "ankle"), ("toe", "toe"))},
    },
}  # fmt: skip

# Name-matching fallback: stems (name without side marker, lower case, letters and digits only)
# by priority. "arm" before "shoulder" because CMU/Mixamo call the clavicle "Shoulder".
STEMS: dict[str, tuple[str, ...]] = {
    "shoulder": ("upperarm", "arm", "humerus", "shoulder"),
    "elbow": ("forearm", "lowerarm", "elbow", "radius"),
    "wrist": ("hand", "wrist"),
    "hip": ("upleg", "upperleg", "thigh", "femur", "hip"),
    "knee": ("leg", "lowerleg", "knee", "shin", "tibia", "calf"),
    "ankle": ("foot", "ankle"),
    "toe": ("toebase", "toe", "toes", "footend"),
}
CENTRE_STEMS = {
    "hips": ("hips", "pelvis", "hip", "root"),
    "neck": ("neck", "neck1"),
    "head": ("head",),
}


# A guessed spine point sits at least this far from the hips joint. The pelvis' up axis is
# hips-to-spine: a lower-back joint at the hips (zero or tiny offset) leaves only the hip joints'
# offset from it to set that axis, which tilted the pelvis 20-26 degrees with the abdomen bent
# back 40 to make up for it. Real spine joints sit well above it (this set: Boxing_Toes' Ab
# 8.3 cm, Bandai-Namco's Spine 15.7 cm).
SPINE_MIN_DISTANCE_M = 0.05


class RetargetError(MotionImportError):
    """A source motion that cannot be mapped onto the boxer."""


def _side_and_stem(name: str) -> tuple[str | None, str]:
    base = name.split(":")[-1]  # "mixamorig:LeftArm" -> "LeftArm"
    low = base.lower()
    for side, words in (("l", ("left",)), ("r", ("right",))):
        for w in words:
            if low.startswith(w):
                return side, re.sub(r"[^a-z0-9]", "", low[len(w):])
            if low.endswith(w):
                return side, re.sub(r"[^a-z0-9]", "", low[: -len(w)])
    m = re.match(r"^([lr])[_. ]", low) or re.match(r"^([LR])(?=[A-Z])", base)
    if m:
        return m.group(1).lower(), re.sub(r"[^a-z0-9]", "", low[1:])
    m = re.search(r"[_. ]([lr])$", low)
    if m:
        return m.group(1), re.sub(r"[^a-z0-9]", "", low[:-2])
    return None, re.sub(r"[^a-z0-9]", "", low)


def guess_map(motion: SkeletonMotion) -> dict[str, str]:
    """Canonical point -> source joint by names (CMU, Mixamo, and similar skeletons)."""
    parsed = [(_side_and_stem(n), n) for n in motion.joint_names]
    mapping: dict[str, str] = {}
    for point, stems in CENTRE_STEMS.items():
        for stem in stems:
            hit = next((n for (side, st), n in parsed if side is None and st == stem), None)
            if hit:
                mapping[point] = hit
                break
    for side in SIDES:
        for point, stems in STEMS.items():
            for stem in stems:
                hit = next((n for (sd, st), n in parsed if sd == side and st == stem), None)
                if hit:
                    mapping[f"{side}_{point}"] = hit
                    break
    # Head: prefer its end site (top of the head) when there is one.
    if "head" in mapping and f"{mapping['head']}_End" in motion.joint_names:
        mapping["head"] = f"{mapping['head']}_End"
    # Toes: the foot's end site or its only child when no toe joint is named.
    for side in SIDES:
        if f"{side}_toe" not in mapping and f"{side}_ankle" in mapping:
            ankle = motion.index(mapping[f"{side}_ankle"])
            children = [motion.joint_names[j] for j, p in enumerate(motion.parents) if p == ankle]
            if children:
                mapping[f"{side}_toe"] = children[0]
    if "hips" in mapping and "neck" in mapping:
        spine = guess_spine(motion, mapping["hips"], mapping["neck"])
        if spine is not None:
            mapping["spine"] = spine[0]
    missing = [p for p in CANONICAL if p not in mapping]
    if missing:
        raise RetargetError(
            f"{motion.source}: cannot match joints for {', '.join(missing)} by name "
            f"(joints: {', '.join(motion.joint_names)}); pass an explicit map"
        )
    return mapping


def guess_spine(motion: SkeletonMotion, hips: str, neck: str) -> tuple[str, str, bool] | None:
    """The spine point of a guessed map: (joint, why, worth a warning). The first joint on the way
    from the hips to the neck more than `SPINE_MIN_DISTANCE_M` from the hips joint (median over
    the frames), else the farthest one; a warning when a nearer joint was passed over or none is
    far enough. None when the neck does not descend from the hips."""
    h, j = motion.index(hips), motion.index(neck)
    path = []  # from the neck down
    while j >= 0 and j != h:
        path.append(j)
        j = motion.parents[j]
    if j != h or not path:
        return None
    between = path[:0:-1] or path  # the neck itself only when it is the hips' child
    dist = np.median(np.linalg.norm(motion.positions[:, between] - motion.positions[:, [h]], axis=-1), axis=0)
    joint = [motion.joint_names[k] for k in between]
    limit = f"{SPINE_MIN_DISTANCE_M * 100:g} cm"
    near = [f"{n} ({d * 100:.1f} cm)" for n, d in zip(joint, dist, strict=True)]
    far = np.flatnonzero(dist > SPINE_MIN_DISTANCE_M)
    if far.size:
        k = int(far[0])
        why = f"spine {near[k]}: the first joint above the hips more than {limit} from them"
        return joint[k], why + (f"; skipped {', '.join(near[:k])}" if k else ""), k > 0
    k = int(np.argmax(dist))
    return joint[k], (f"spine {near[k]}: no joint between the hips and the neck is more than {limit} "
                      f"from the hips, the farthest taken (the pelvis tilt may be off)"), True  # fmt: skip


def find_map(motion: SkeletonMotion, skeleton: str | None = None) -> tuple[str, dict[str, str]]:
    """The explicit map named `skeleton`, else the first explicit map that fits, else a guess."""
    if skeleton is not None:
        if skeleton not in SKELETON_MAPS:
            raise RetargetError(f"unknown skeleton map {skeleton!r}; valid: {', '.join(SKELETON_MAPS)}")
        mapping = SKELETON_MAPS[skeleton]
        unknown = [j for j in mapping.values() if j not in motion.joint_names]
        if unknown:
            raise RetargetError(f"{motion.source}: skeleton {skeleton!r} expects joints {unknown}")
        return skeleton, mapping
    for name, mapping in SKELETON_MAPS.items():
        if all(j in motion.joint_names for j in mapping.values()):
            return name, mapping
    return "guessed", guess_map(motion)


# ---------------------------------------------------------------------------------------------
# Settings
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RetargetConfig:
    fps: float = 30.0
    """Output frame rate (the policy rate)."""
    contact_height_m: float = 0.035
    """A sole lower than this (after grounding) may be in contact."""
    contact_speed_m_s: float = 0.35
    """...and its ankle slower than this horizontally."""
    min_phase_s: float = 0.1
    """Contact phases and gaps shorter than this are merged away."""
    blend_s: float = 0.1
    """Pinning fades in and out over this time around each contact phase."""
    twist_memory: float = 0.25
    """Weight of the previous frame's bend direction against the current elbow/knee plane
    (sin 15 deg: below about 15 deg of flexion the plane is taken from the previous frame)."""


# ---------------------------------------------------------------------------------------------
# Geometry of the boxer (rest pose, body frames = world axes)
# ---------------------------------------------------------------------------------------------

THIGH, SHIN = character.THIGH_LEN, character.SHIN_LEN
LEG = THIGH + SHIN
HIP_OFFSET = {"r": np.array([0.0, -character.HIP_HALF_WIDTH, -character.HIP_DROP]),
              "l": np.array([0.0, character.HIP_HALF_WIDTH, -character.HIP_DROP])}  # fmt: skip
FOOT_CORNERS = np.array(
    [
        [character.FOOT_FORWARD + sx * character.FOOT_HALF[0], sy * character.FOOT_HALF[1],
         -2 * character.FOOT_HALF[2]]
        for sx in (-1, 1) for sy in (-1, 1)
    ]
)  # fmt: skip
SIDE_NAME = {"r": "right", "l": "left"}
Z = np.array([0.0, 0.0, 1.0])


def _frame_from_axes(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    return np.stack([x, y, z], axis=-1)  # columns


def _frame_lateral_up(lateral: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Body frame with +y along `lateral` (to the left) and +z as close to `up` as possible."""
    y = rot.normalize(lateral)
    z = rot.normalize(up - np.sum(up * y, -1, keepdims=True) * y)
    return _frame_from_axes(np.cross(y, z), y, z)


def _limb(top: np.ndarray, mid: np.ndarray, end: np.ndarray, bend0: np.ndarray, memory: float):
    """Upper-segment world frames (z along the bone, up the limb) and flexion angles.

    Returns (frames, flexion, bend): bend is the unit direction, perpendicular to the upper bone,
    in which the lower bone deviates (continuous over time).
    """
    u = rot.normalize(mid - top)
    f = rot.normalize(end - mid)
    T = len(u)
    bend = np.empty((T, 3))
    prev = bend0
    for t in range(T):
        perp = f[t] - (f[t] @ u[t]) * u[t]
        prev_p = prev - (prev @ u[t]) * u[t]
        n = np.linalg.norm(prev_p)
        prev_p = prev_p / n if n > 1e-9 else perp
        b = perp + memory * prev_p
        nb = np.linalg.norm(b)
        prev = b / nb if nb > 1e-9 else prev_p
        bend[t] = prev
    flexion = np.arctan2(np.sum(f * bend, -1), np.sum(f * u, -1))
    return u, bend, flexion


def _clamp(angles: np.ndarray, joints: tuple[str, ...], excess: dict) -> np.ndarray:
    """Clamp each hinge to its range, note the largest excess (deg)."""
    out = angles.copy()
    for k, joint in enumerate(joints):
        lo, hi = character.joint_range_rad(joint)
        over = np.maximum(out[:, k] - hi, lo - out[:, k])
        if over.max() > np.deg2rad(1.0):
            excess[joint] = {"max_deg": round(float(np.rad2deg(over.max())), 1),
                             "frames": int(np.sum(over > np.deg2rad(1.0)))}  # fmt: skip
        out[:, k] = np.clip(out[:, k], lo, hi)
    return out


def _phases(mask: np.ndarray, min_len: int) -> np.ndarray:
    """Close gaps shorter than min_len, then drop runs shorter than min_len."""
    mask = mask.copy()
    for value in (False, True):
        runs = true_runs(mask == value)
        for s, e in runs:
            if e - s < min_len and s > 0 and e < len(mask):
                mask[s:e] = not value
    return mask


def true_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) of each run of True."""
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


# ---------------------------------------------------------------------------------------------
# Retargeting
# ---------------------------------------------------------------------------------------------


def retarget(
    motion: SkeletonMotion,
    name: str,
    meta: dict | None = None,
    skeleton: str | None = None,
    config: RetargetConfig = RetargetConfig(),
    scale: float | None = None,
) -> MotionClip:
    """The source motion as a boxer clip at `config.fps`; `scale` overrides the leg-length
    ratio (two actors of one capture share one scale so that their distance scales alike)."""
    map_name, mapping = find_map(motion, skeleton)
    spine = guess_spine(motion, mapping["hips"], mapping["neck"]) if map_name == "guessed" else None
    P = {point: motion.position(joint) for point, joint in mapping.items()}
    T = motion.num_frames
    if T < 2:
        raise RetargetError(f"{motion.source}: {T} frame(s); a clip needs at least 2")
    dt = 1.0 / motion.fps
    memory = config.twist_memory

    # Scale: boxer leg length over the source's (median over frames, both legs).
    src_leg = np.median(
        np.mean([np.linalg.norm(P[f"{s}_knee"] - P[f"{s}_hip"], axis=-1)
                 + np.linalg.norm(P[f"{s}_ankle"] - P[f"{s}_knee"], axis=-1) for s in SIDES], axis=0)
    )  # fmt: skip
    if not src_leg > 1e-3:
        raise RetargetError(f"{motion.source}: legs of length {src_leg:.4f} m")
    scale = LEG / src_leg if scale is None else float(scale)

    # Trunk and head frames.
    R_pelvis = _frame_lateral_up(P["l_hip"] - P["r_hip"], P["spine"] - 0.5 * (P["l_hip"] + P["r_hip"]))
    R_torso = _frame_lateral_up(P["l_shoulder"] - P["r_shoulder"], P["neck"] - P["spine"])
    head_up = rot.normalize(P["head"] - P["neck"])
    fwd = R_torso[..., 0] - np.sum(R_torso[..., 0] * head_up, -1, keepdims=True) * head_up
    head_x = rot.normalize(fwd)
    R_head = _frame_from_axes(head_x, np.cross(head_up, head_x), head_up)

    # Arms: bone along -z, elbow bends toward +x.
    R_arm, elbow = {}, {}
    for s in SIDES:
        u, bend, flex = _limb(P[f"{s}_shoulder"], P[f"{s}_elbow"], P[f"{s}_wrist"], R_torso[0, :, 0], memory)
        R_arm[s] = _frame_from_axes(bend, np.cross(-u, bend), -u)
        elbow[s] = flex
    # Legs: bone along -z, knee bends the shin toward -x.
    R_thigh, knee = {}, {}
    for s in SIDES:
        u, bend, flex = _limb(P[f"{s}_hip"], P[f"{s}_knee"], P[f"{s}_ankle"], -R_pelvis[0, :, 0], memory)
        R_thigh[s] = _frame_from_axes(-bend, np.cross(-u, -bend), -u)
        knee[s] = flex

    # Root: scaled hip centre, then the pelvis origin above it.
    hip_centre = 0.5 * (P["l_hip"] + P["r_hip"]) * scale
    pelvis_pos = hip_centre + R_pelvis[..., :, 2] * character.HIP_DROP

    # Feet: pitch from ankle->toe relative to this clip's flat-foot pitch, level sideways.
    R_foot, foot_ref_pitch = {}, {}
    for s in SIDES:
        d = P[f"{s}_toe"] - P[f"{s}_ankle"]
        horiz = np.linalg.norm(d[:, :2], axis=-1)
        pitch = np.arctan2(d[:, 2], horiz)
        low = P[f"{s}_ankle"][:, 2] <= np.percentile(P[f"{s}_ankle"][:, 2], 30)
        ref = float(np.median(pitch[low]))
        foot_ref_pitch[s] = ref
        # Heading of the foot: the toe direction on the floor; where the foot points nearly
        # straight down that is noise, so the knee's forward direction steadies it.
        knee_fwd = R_thigh[s][..., :2, 0]
        toe_xy = d[:, :2] / np.linalg.norm(d, axis=-1, keepdims=True)
        yaw_dir = rot.normalize(np.concatenate([toe_xy + 0.2 * knee_fwd, np.zeros((T, 1))], -1))
        p = (pitch - ref)[:, None]
        x = np.cos(p) * yaw_dir + np.sin(p) * Z
        y = rot.normalize(np.cross(Z, x))
        R_foot[s] = _frame_from_axes(x, y, np.cross(x, y))

    # Boxer leg chain at these rotations.
    def shin_frames(s):
        return R_thigh[s] @ rot.axis_rotation("y", knee[s])

    def ankle_pos(s, pelvis):
        hip = pelvis + np.einsum("tij,j->ti", R_pelvis, HIP_OFFSET[s])
        k = hip + R_thigh[s][..., :, 2] * -THIGH
        return hip, k + shin_frames(s)[..., :, 2] * -SHIN

    def sole_low(s, ankle):
        corners = ankle[:, None, :] + np.einsum("tij,cj->tci", R_foot[s], FOOT_CORNERS)
        return corners[..., 2].min(axis=1)

    # Grounding: lowest sole point at the floor for most frames.
    lows = np.stack([sole_low(s, ankle_pos(s, pelvis_pos)[1]) for s in SIDES], -1)
    pelvis_pos[:, 2] -= np.percentile(lows.min(axis=1), 20)

    # Contact phases and ankle targets.
    min_len = max(1, round(config.min_phase_s * motion.fps))
    blend = max(1, round(config.blend_s * motion.fps))
    targets, contact = {}, {}
    for s in SIDES:
        _, ankle = ankle_pos(s, pelvis_pos)
        low = sole_low(s, ankle)
        speed = np.linalg.norm(np.gradient(ankle[:, :2], dt, axis=0), axis=-1)
        c = _phases((low < config.contact_height_m) & (speed < config.contact_speed_m_s), min_len)
        contact[s] = c
        pinned = ankle.copy()
        weight = np.zeros(T)
        for a, b in true_runs(c):
            spot = np.median(ankle[a:b, :2], axis=0)
            for t in range(max(0, a - blend), min(T, b + blend)):
                w = 1.0 if a <= t < b else 1.0 - (a - t if t < a else t - b + 1) / (blend + 1)
                if w > weight[t]:
                    weight[t], pinned[t, :2] = w, spot
        target = ankle.copy()
        target[:, :2] += weight[:, None] * (pinned[:, :2] - ankle[:, :2])
        # Height: sole on the floor in contact, never below it.
        floor_z = ankle[:, 2] - low
        target[:, 2] = np.where(c, floor_z, np.maximum(ankle[:, 2], floor_z))
        targets[s] = target

    # Lower the pelvis where a leg would have to over-stretch to reach its target.
    reach = LEG - 1e-3
    drop = np.zeros(T)
    for s in SIDES:
        hip, _ = ankle_pos(s, pelvis_pos)
        delta = targets[s] - hip
        horiz2 = np.sum(delta[:, :2] ** 2, -1)
        need = -delta[:, 2] - np.sqrt(np.maximum(reach**2 - horiz2, 0.0))
        drop = np.maximum(drop, need)
    drop = np.maximum(drop, 0.0)
    win = blend
    padded = np.pad(drop, win, mode="edge")
    drop = np.max(np.lib.stride_tricks.sliding_window_view(padded, 2 * win + 1), axis=-1)
    drop = np.convolve(np.pad(drop, win, mode="edge"), np.ones(2 * win + 1) / (2 * win + 1), "valid")
    pelvis_pos[:, 2] -= drop

    # Two-bone IK: knee angle from the hip-target distance, thigh swung onto the target.
    for s in SIDES:
        hip, _ = ankle_pos(s, pelvis_pos)
        delta = targets[s] - hip
        dist = np.clip(np.linalg.norm(delta, axis=-1), 0.05, reach)
        cos_k = (dist**2 - THIGH**2 - SHIN**2) / (2 * THIGH * SHIN)
        knee[s] = np.arccos(np.clip(cos_k, -1.0, 1.0))
        local = np.stack([-SHIN * np.sin(knee[s]), np.zeros(T), -THIGH - SHIN * np.cos(knee[s])], -1)
        cur = rot.normalize(np.einsum("tij,tj->ti", R_thigh[s], local))
        goal = rot.normalize(delta)
        axis = np.cross(cur, goal)
        angle = np.arctan2(np.linalg.norm(axis, axis=-1), np.sum(cur * goal, -1))
        axis = np.where(np.linalg.norm(axis, axis=-1, keepdims=True) > 1e-12, axis, Z)
        swing = rot.quat_to_mat(rot.quat_from_axis_angle(axis, angle))
        R_thigh[s] = swing @ R_thigh[s]

    # Hinge angles in JOINTS order.
    def rel(parent, child):
        return np.swapaxes(parent, -1, -2) @ child

    def euler(joint: str, m: np.ndarray) -> np.ndarray:
        hinges = [j for j in names.JOINTS if j.startswith(joint + "_")]
        lo, hi = np.array([character.joint_range_rad(j) for j in hinges]).T
        return rot.mat_to_euler_continuous("".join(j[-1] for j in hinges), m, lo, hi)

    blocks = {"abdomen": euler("abdomen", rel(R_pelvis, R_torso)), "neck": euler("neck", rel(R_torso, R_head))}
    for s in SIDES:
        side = SIDE_NAME[s]
        blocks[f"{side}_shoulder"] = euler(f"{side}_shoulder", rel(R_torso, R_arm[s]))
        blocks[f"{side}_elbow"] = elbow[s][:, None]
        blocks[f"{side}_hip"] = euler(f"{side}_hip", rel(R_pelvis, R_thigh[s]))
        blocks[f"{side}_knee"] = knee[s][:, None]
        blocks[f"{side}_ankle"] = euler(f"{side}_ankle", rel(shin_frames(s), R_foot[s]))
    order = ["abdomen", "neck", "right_shoulder", "right_elbow", "left_shoulder", "left_elbow",
             "right_hip", "right_knee", "right_ankle", "left_hip", "left_knee", "left_ankle"]  # fmt: skip
    hinges = np.concatenate([blocks[k] for k in order], axis=1)
    excess: dict = {}
    hinges = _clamp(hinges, names.JOINTS, excess)

    qpos = np.concatenate([pelvis_pos, rot.mat_to_quat(R_pelvis), hinges], axis=1)
    info = {
        "skeleton_map": map_name,
        "joint_map": dict(mapping),
        "scale": round(float(scale), 4),
        "source_leg_m": round(float(src_leg), 4),
        "foot_flat_pitch_deg": {SIDE_NAME[s]: round(float(np.rad2deg(v)), 1) for s, v in foot_ref_pitch.items()},
        "contact_fraction": {SIDE_NAME[s]: round(float(c.mean()), 3) for s, c in contact.items()},
        "pelvis_drop_max_m": round(float(drop.max()), 3),
        "clamped_joints": excess,
    }
    if spine is not None:
        info["spine_choice"] = spine[1]
    clip_meta = dict(meta or {})
    clip_meta.setdefault("source_file", motion.source)
    clip_meta.setdefault("composed", False)
    clip_meta["source_fps"] = float(motion.fps)
    clip_meta["import"] = {k: v for k, v in motion.meta.items() if k not in ("source_fps", "time_range_s")}
    if spine is not None and spine[2]:
        clip_meta["import"]["warnings"] = [*clip_meta["import"].get("warnings", []), f"guessed joint map: {spine[1]}"]
    clip_meta["time_range_s"] = motion.meta.get("time_range_s", [0.0, (T - 1) / motion.fps])
    clip_meta["retarget"] = info
    clip = MotionClip(name, motion.fps, qpos, clip_meta).resample(config.fps)
    clip.meta.pop("resampled_from_fps", None)
    return lift_out_of_floor(clip)


def leg_scale(motion: SkeletonMotion, skeleton: str | None = None) -> float:
    """Boxer leg length over the source's."""
    _, mapping = find_map(motion, skeleton)
    P = {p: motion.position(j) for p, j in mapping.items()}
    legs = [np.linalg.norm(P[f"{s}_knee"] - P[f"{s}_hip"], axis=-1)
            + np.linalg.norm(P[f"{s}_ankle"] - P[f"{s}_knee"], axis=-1) for s in SIDES]  # fmt: skip
    return float(LEG / np.median(np.mean(legs, axis=0)))


def retarget_pair(
    red: SkeletonMotion,
    blue: SkeletonMotion,
    name: str,
    meta: dict | None = None,
    skeletons: tuple[str | None, str | None] = (None, None),
    config: RetargetConfig = RetargetConfig(),
):
    """A real two-person capture (one timeline, one world frame) as a PairClip."""
    from aip.motion.clip import PairClip

    if red.num_frames != blue.num_frames or abs(red.fps - blue.fps) > 1e-6:
        raise RetargetError(
            f"pair {name!r}: red has {red.num_frames} frames at {red.fps:g} fps, "
            f"blue {blue.num_frames} at {blue.fps:g}: a pair needs one timeline"
        )
    scale = 0.5 * (leg_scale(red, skeletons[0]) + leg_scale(blue, skeletons[1]))
    actors = tuple(
        retarget(m, f"{name}_{role}", dict(meta or {}, role=role), sk, config, scale=scale)
        for m, role, sk in zip((red, blue), ("red", "blue"), skeletons, strict=True)
    )
    n = min(a.num_frames for a in actors)
    actors = tuple(MotionClip(a.name, a.fps, a.qpos[:n], a.meta) for a in actors)
    return PairClip(name, config.fps, actors, dict(meta or {}, composed=False, captured=True))


def lift_out_of_floor(clip: MotionClip) -> MotionClip:
    """Raise the root by any floor penetration of any geom, frame by frame."""
    from aip.motion import quality  # late import: quality needs MuJoCo models

    lowest = quality.lowest_geom_points(clip)
    lift = np.maximum(-lowest, 0.0)
    if lift.max() > 0:
        clip.qpos[:, 2] += lift
    clip.meta.setdefault("retarget", {})["floor_lift_max_m"] = round(float(lift.max()), 4)
    return clip
