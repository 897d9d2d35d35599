"""The boxer and the arena as MJCF, generated from one table of bodies.

`boxer_xml()` is a single boxer on a floor (motion tools, tests); `arena_xml()` is a floor and two
boxers whose element names are prefixed per fighter ("red/pelvis", "blue/right_glove"). Both are
written by `write_assets()` into `ASSET_DIR` and committed; a test checks the files equal this
generator's output, and the Godot addon ships the same bytes.

Conventions (see `aip.names`): z up, metres, radians in the file, the boxer faces +x at rest with
every hinge at zero (upright, limbs straight down). Body frames carry no rotation of their own,
so a body's rest orientation equals its parent's: this is what the retargeter relies on.

Run `python -m aip.character` to rewrite the assets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from aip import names

ASSET_DIR = Path(__file__).resolve().parent / "assets"

TIMESTEP_S = 1.0 / 120.0
DEG = math.pi / 180.0


# ---------------------------------------------------------------------------------------------
# Joint groups: range source, PD gains, force limit, armature
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class JointGroup:
    """Actuation shared by the hinges of one anatomical joint."""

    kp: float  # position gain, N m / rad
    kv: float  # velocity gain, N m s / rad
    force: float  # actuator force limit, N m
    armature: float  # reflected rotor inertia, kg m^2 (stabilises light links at 120 Hz)
    damping: float  # passive joint damping, N m s / rad


# Gains follow the DeepMimic humanoid's PD table (kp 1000/100/500/300..., kd = kp/10), scaled
# down a little for this lighter body; force limits follow its torque limits.
GROUPS: dict[str, JointGroup] = {
    "abdomen": JointGroup(kp=600.0, kv=60.0, force=300.0, armature=0.05, damping=2.0),
    "neck": JointGroup(kp=100.0, kv=10.0, force=50.0, armature=0.02, damping=1.0),
    "shoulder": JointGroup(kp=300.0, kv=30.0, force=150.0, armature=0.02, damping=1.0),
    "elbow": JointGroup(kp=200.0, kv=20.0, force=100.0, armature=0.02, damping=1.0),
    "hip": JointGroup(kp=500.0, kv=50.0, force=300.0, armature=0.04, damping=2.0),
    "knee": JointGroup(kp=500.0, kv=50.0, force=300.0, armature=0.04, damping=2.0),
    "ankle": JointGroup(kp=300.0, kv=30.0, force=150.0, armature=0.03, damping=1.0),
}


def joint_group(joint: str) -> str:
    """Group of a hinge name, e.g. "right_shoulder_x" -> "shoulder"."""
    for group in GROUPS:
        if group in joint:
            return group
    raise KeyError(f"hinge {joint!r} belongs to no joint group ({', '.join(GROUPS)})")


# Joint ranges in degrees, from published ranges of motion of adults (AAOS / Soucie et al. 2011),
# widened about 10 degrees so that captured boxing (which lives inside them) is never clipped.
RANGES_DEG: dict[str, tuple[float, float]] = {
    "abdomen_z": (-45, 45), "abdomen_y": (-30, 75), "abdomen_x": (-35, 35),
    "neck_z": (-75, 75), "neck_y": (-50, 65), "neck_x": (-45, 45),
    "right_shoulder_y": (-175, 60), "right_shoulder_x": (-170, 50), "right_shoulder_z": (-95, 95),
    "right_elbow": (0, 155),
    "left_shoulder_y": (-175, 60), "left_shoulder_x": (-50, 170), "left_shoulder_z": (-95, 95),
    "left_elbow": (0, 155),
    "right_hip_y": (-125, 35), "right_hip_x": (-50, 35), "right_hip_z": (-50, 50),
    "right_knee": (0, 155),
    "right_ankle_y": (-35, 55), "right_ankle_x": (-35, 35), "right_ankle_z": (-35, 35),
    "left_hip_y": (-125, 35), "left_hip_x": (-35, 50), "left_hip_z": (-50, 50),
    "left_knee": (0, 155),
    "left_ankle_y": (-35, 55), "left_ankle_x": (-35, 35), "left_ankle_z": (-35, 35),
}  # fmt: skip

# Hinge axes in the body frame. Elbows bend about -y so that flexion is positive with the
# forearm swinging forward; knees about +y so that flexion swings the shin backward.
AXES: dict[str, tuple[float, float, float]] = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}
ELBOW_AXIS = (0.0, -1.0, 0.0)
KNEE_AXIS = (0.0, 1.0, 0.0)


def hinge_axis(joint: str) -> tuple[float, float, float]:
    """Axis of a hinge in its body frame."""
    if joint.endswith("elbow"):
        return ELBOW_AXIS
    if joint.endswith("knee"):
        return KNEE_AXIS
    return AXES[joint[-1]]


def joint_range_rad(joint: str) -> tuple[float, float]:
    lo, hi = RANGES_DEG[joint]
    return lo * DEG, hi * DEG


# ---------------------------------------------------------------------------------------------
# Body table
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Geom:
    name: str
    type: str  # "capsule" | "sphere" | "box"
    mass: float  # kg
    size: tuple[float, ...]
    fromto: tuple[float, ...] | None = None
    pos: tuple[float, float, float] | None = None
    material: str = "skin"


@dataclass(frozen=True)
class Body:
    name: str
    parent: str | None  # None: the root, child of the world
    pos: tuple[float, float, float]  # in the parent's frame (the root's is set per fighter)
    joints: tuple[str, ...]  # hinge names, composed in this order
    geoms: tuple[Geom, ...] = field(default_factory=tuple)


def _arm(side: str, sign: float) -> list[Body]:
    """Upper arm, forearm and gloved hand; sign = +1 for the left side, -1 for the right."""
    return [
        Body(f"{side}_upper_arm", "torso", (0.0, sign * 0.21, 0.36),
             (f"{side}_shoulder_y", f"{side}_shoulder_x", f"{side}_shoulder_z"),
             (Geom(f"{side}_upper_arm", "capsule", 2.0, (0.045,), fromto=(0, 0, 0, 0, 0, -0.25)),)),
        Body(f"{side}_lower_arm", f"{side}_upper_arm", (0.0, 0.0, -0.28), (f"{side}_elbow",),
             (Geom(f"{side}_lower_arm", "capsule", 1.3, (0.04,), fromto=(0, 0, 0, 0, 0, -0.21)),)),
        Body(f"{side}_hand", f"{side}_lower_arm", (0.0, 0.0, -0.25), (),
             (Geom(f"{side}_glove", "sphere", 0.6, (0.06,), pos=(0, 0, -0.05), material="glove"),)),
    ]  # fmt: skip


def _leg(side: str, sign: float) -> list[Body]:
    """Thigh, shin and box foot (sole at the ankle's height minus FOOT_DROP)."""
    return [
        Body(f"{side}_thigh", "pelvis", (0.0, sign * HIP_HALF_WIDTH, -HIP_DROP),
             (f"{side}_hip_y", f"{side}_hip_x", f"{side}_hip_z"),
             (Geom(f"{side}_thigh", "capsule", 8.0, (0.065,), fromto=(0, 0, 0, 0, 0, -0.38)),)),
        Body(f"{side}_shin", f"{side}_thigh", (0.0, 0.0, -THIGH_LEN), (f"{side}_knee",),
             (Geom(f"{side}_shin", "capsule", 3.3, (0.05,), fromto=(0, 0, 0, 0, 0, -0.36)),)),
        Body(f"{side}_foot", f"{side}_shin", (0.0, 0.0, -SHIN_LEN),
             (f"{side}_ankle_y", f"{side}_ankle_x", f"{side}_ankle_z"),
             (Geom(f"{side}_foot", "box", 1.0, FOOT_HALF, pos=(FOOT_FORWARD, 0, -FOOT_HALF[2]),
                   material="shoe"),)),
    ]  # fmt: skip


# Leg dimensions (metres) that other code (retargeting, stance) needs.
HIP_HALF_WIDTH = 0.09
HIP_DROP = 0.05  # hip joints below the pelvis origin
THIGH_LEN = 0.42
SHIN_LEN = 0.41
FOOT_HALF = (0.11, 0.045, 0.035)  # box half sizes; sole is 2 * FOOT_HALF[2] below the ankle
FOOT_FORWARD = 0.045  # box centre ahead of the ankle
ANKLE_HEIGHT = 2 * FOOT_HALF[2]  # ankle above the floor with the foot flat

BODY_TABLE: tuple[Body, ...] = (
    Body("pelvis", None, (0.0, 0.0, 0.0), (),
         (Geom("pelvis", "capsule", 9.0, (0.09,), fromto=(0, -0.07, 0, 0, 0.07, 0),
               material="trunks"),)),
    Body("torso", "pelvis", (0.0, 0.0, 0.10), ("abdomen_z", "abdomen_y", "abdomen_x"),
         (Geom("torso", "capsule", 18.0, (0.11,), fromto=(0, 0, 0.06, 0, 0, 0.30)),
          Geom("chest", "capsule", 5.5, (0.075,), fromto=(0, -0.12, 0.36, 0, 0.12, 0.36)))),
    Body("head", "torso", (0.0, 0.0, 0.46), ("neck_z", "neck_y", "neck_x"),
         (Geom("head", "sphere", 5.0, (0.10,), pos=(0.01, 0, 0.13)),)),
    *_arm("right", -1.0),
    *_arm("left", +1.0),
    *_leg("right", -1.0),
    *_leg("left", +1.0),
)  # fmt: skip

# Pairs of non-adjacent bodies that must not collide with each other (MuJoCo already filters
# parent-child pairs): the thighs reach the torso's capsule in deep hip flexion.
EXCLUDES: tuple[tuple[str, str], ...] = (("torso", "right_thigh"), ("torso", "left_thigh"))


# ---------------------------------------------------------------------------------------------
# The standing guard pose ("stand" keyframe)
# ---------------------------------------------------------------------------------------------

GUARD_DEG: dict[str, float] = {
    "abdomen_y": 5.0, "neck_y": -5.0,
    "right_shoulder_y": -55.0, "right_shoulder_x": -8.0, "right_shoulder_z": 35.0,
    "right_elbow": 140.0,
    "left_shoulder_y": -55.0, "left_shoulder_x": 8.0, "left_shoulder_z": -35.0,
    "left_elbow": 140.0,
    "right_hip_y": -15.0, "right_knee": 30.0, "right_ankle_y": -15.0,
    "left_hip_y": -15.0, "left_knee": 30.0, "left_ankle_y": -15.0,
}  # fmt: skip


def guard_hinges() -> list[float]:
    """The 28 hinge angles (rad, JOINTS order) of the standing guard."""
    return [GUARD_DEG.get(j, 0.0) * DEG for j in names.JOINTS]


def stand_height() -> float:
    """Pelvis height of the guard pose with both soles flat on the floor (plus 1 mm)."""
    hip, knee = -GUARD_DEG["right_hip_y"] * DEG, GUARD_DEG["right_knee"] * DEG
    # Thigh tilted forward by `hip`, shin back by `knee - hip` from vertical; foot flat.
    leg_z = THIGH_LEN * math.cos(hip) + SHIN_LEN * math.cos(knee - hip)
    return HIP_DROP + leg_z + ANKLE_HEIGHT + 0.001


STAND_DISTANCE_M = 1.8  # between the two roots in the arena's stand keyframe


# ---------------------------------------------------------------------------------------------
# XML writer
# ---------------------------------------------------------------------------------------------


def _f(x: float) -> str:
    """A number as MJCF text: short, exact enough, no "-0"."""
    s = f"{x:.6g}"
    return "0" if s in ("-0", "0") else s


def _v(xs) -> str:
    return " ".join(_f(x) for x in xs)


FIGHTER_RGBA = {"red": (0.8, 0.1, 0.1, 1.0), "blue": (0.1, 0.25, 0.85, 1.0)}


def _assets(fighters: tuple[str, ...]) -> list[str]:
    lines = [
        "<asset>",
        (
            '  <texture name="grid" type="2d" builtin="checker" width="512" height="512" '
            'rgb1="0.32 0.34 0.36" rgb2="0.26 0.28 0.30"/>'
        ),
        '  <material name="floor" texture="grid" texrepeat="8 8" reflectance="0.05"/>',
        '  <material name="skin" rgba="0.85 0.66 0.53 1"/>',
        '  <material name="shoe" rgba="0.15 0.15 0.15 1"/>',
    ]
    for fighter in fighters:
        lines.append(f'  <material name="{fighter}_glove" rgba="{_v(FIGHTER_RGBA[fighter])}"/>')
        rgba = tuple(0.6 * c for c in FIGHTER_RGBA[fighter][:3]) + (1.0,)
        lines.append(f'  <material name="{fighter}_trunks" rgba="{_v(rgba)}"/>')
    lines.append("</asset>")
    return lines


def _defaults() -> list[str]:
    lines = [
        "<default>",
        (
            '  <geom contype="1" conaffinity="1" condim="3" friction="1 0.005 0.0001" '
            'solref="0.02 1" solimp="0.9 0.95 0.001"/>'
        ),
    ]
    for group, g in GROUPS.items():
        lines += [
            f'  <default class="{group}">',
            f'    <joint type="hinge" armature="{_f(g.armature)}" damping="{_f(g.damping)}"/>',
            (
                f'    <position kp="{_f(g.kp)}" kv="{_f(g.kv)}" '
                f'forcerange="{_f(-g.force)} {_f(g.force)}"/>'
            ),
            "  </default>",
        ]
    lines.append("</default>")
    return lines


def _body_lines(body: Body, fighter: str, name, depth: int, root_pos, root_quat) -> list[str]:
    pad = "  " * depth
    if body.parent is None:
        head = f'{pad}<body name="{name(body.name)}" pos="{_v(root_pos)}" quat="{_v(root_quat)}">'
        lines = [head, f'{pad}  <freejoint name="{name(names.ROOT_JOINT)}"/>']
    else:
        lines = [f'{pad}<body name="{name(body.name)}" pos="{_v(body.pos)}">']
    for j in body.joints:
        lo, hi = joint_range_rad(j)
        lines.append(
            f'{pad}  <joint name="{name(j)}" class="{joint_group(j)}" axis="{_v(hinge_axis(j))}" '
            f'range="{_f(lo)} {_f(hi)}"/>'
        )
    for g in body.geoms:
        shape = f'fromto="{_v(g.fromto)}"' if g.fromto is not None else f'pos="{_v(g.pos)}"'
        material = f"{fighter}_{g.material}" if g.material in ("glove", "trunks") else g.material
        lines.append(
            f'{pad}  <geom name="{name(g.name)}" type="{g.type}" size="{_v(g.size)}" {shape} '
            f'mass="{_f(g.mass)}" material="{material}"/>'
        )
    for child in BODY_TABLE:
        if child.parent == body.name:
            lines += _body_lines(child, fighter, name, depth + 1, root_pos, root_quat)
    lines.append(f"{pad}</body>")
    return lines


def _fighter_lines(fighter: str, prefix: bool, root_pos, root_quat) -> list[str]:
    name = (lambda n: names.prefixed(fighter, n)) if prefix else (lambda n: n)
    return _body_lines(BODY_TABLE[0], fighter, name, 1, root_pos, root_quat)


def _contact_lines(fighters: tuple[str, ...], prefix: bool) -> list[str]:
    lines = ["<contact>"]
    for fighter in fighters:
        name = (lambda n, f=fighter: names.prefixed(f, n)) if prefix else (lambda n: n)
        for a, b in EXCLUDES:
            lines.append(f'  <exclude body1="{name(a)}" body2="{name(b)}"/>')
    lines.append("</contact>")
    return lines


def _actuator_lines(fighters: tuple[str, ...], prefix: bool) -> list[str]:
    lines = ["<actuator>"]
    for fighter in fighters:
        name = (lambda n, f=fighter: names.prefixed(f, n)) if prefix else (lambda n: n)
        for joint, act in zip(names.JOINTS, names.ACTUATORS, strict=True):
            lo, hi = joint_range_rad(joint)
            lines.append(
                f'  <position name="{name(act)}" joint="{name(joint)}" class="{joint_group(joint)}" '
                f'ctrlrange="{_f(lo)} {_f(hi)}"/>'
            )
    lines.append("</actuator>")
    return lines


def _custom_lines(fighters: tuple[str, ...]) -> list[str]:
    """Names the runtime reads from the model itself (MuJoCo custom text), so that the Godot
    plug-in finds each fighter's bodies, joints and actuators without a second list in C++."""
    fields = {
        "aip:fighters": fighters,
        "aip:bodies": names.BODIES,
        "aip:joints": names.JOINTS,
        "aip:actuators": names.ACTUATORS,
        "aip:foot_bodies": names.FOOT_BODIES,
        "aip:hand_bodies": names.HAND_BODIES,
        "aip:head_body": (names.HEAD_BODY,),
        "aip:torso_bodies": names.TORSO_BODIES,
        "aip:glove_geoms": names.GLOVE_GEOMS,
        "aip:stand_key": (names.STAND_KEY,),
    }
    lines = ["<custom>"]
    lines += [f'  <text name="{k}" data="{" ".join(v)}"/>' for k, v in fields.items() if v]
    return [*lines, "</custom>"] if len(lines) > 1 else []


def _model(model_name: str, fighters: tuple[str, ...], placements, prefix: bool) -> str:
    """MJCF text of a floor and one boxer per fighter at (pos, quat)."""
    lines = [
        f'<mujoco model="{model_name}">',
        "<!-- Generated by aip.character (python -m aip.character); do not edit by hand. -->",
        '<compiler angle="radian" autolimits="true"/>',
        f'<option timestep="{TIMESTEP_S!r}" integrator="implicitfast"/>',
        '<size memory="8M"/>',
        "<visual>",
        '  <global offwidth="1280" offheight="720"/>',
        '  <quality shadowsize="2048"/>',
        "</visual>",
        *_assets(fighters),
        *_defaults(),
        "<worldbody>",
        f'  <geom name="{names.FLOOR_GEOM}" type="plane" size="20 20 0.05" material="floor"/>',
        '  <light name="sun" pos="0 0 6" dir="0 0 -1" directional="true" castshadow="true"/>',
    ]
    for fighter, (pos, quat) in zip(fighters, placements, strict=True):
        lines += _fighter_lines(fighter, prefix, pos, quat)
    lines += ["</worldbody>", *_contact_lines(fighters, prefix), *_actuator_lines(fighters, prefix)]
    lines += _custom_lines(fighters if prefix else ())

    # The stand keyframe: every boxer in the guard, ctrl holding it.
    qpos, ctrl = [], []
    for pos, quat in placements:
        qpos += [*pos, *quat, *guard_hinges()]
        ctrl += guard_hinges()
    lines += [
        "<keyframe>",
        f'  <key name="{names.STAND_KEY}" qpos="{_v(qpos)}" ctrl="{_v(ctrl)}"/>',
        "</keyframe>",
        "</mujoco>",
        "",
    ]
    return "\n".join(lines)


def boxer_xml() -> str:
    """One boxer (names unprefixed, red gloves) standing at the origin facing +x, on a floor."""
    z = stand_height()
    return _model("aip_boxer", ("red",), [((0.0, 0.0, z), (1.0, 0.0, 0.0, 0.0))], prefix=False)


def arena_xml() -> str:
    """Floor and two boxers, red at x=-0.9 facing +x, blue at x=+0.9 facing -x."""
    z, half = stand_height(), STAND_DISTANCE_M / 2
    placements = [((-half, 0.0, z), (1.0, 0.0, 0.0, 0.0)), ((half, 0.0, z), (0.0, 0.0, 0.0, 1.0))]
    return _model("aip_arena", names.FIGHTERS, placements, prefix=True)


def write_assets(directory: Path = ASSET_DIR) -> list[Path]:
    """Write boxer.xml and arena.xml; return their paths."""
    directory.mkdir(parents=True, exist_ok=True)
    out = []
    for filename, text in (("boxer.xml", boxer_xml()), ("arena.xml", arena_xml())):
        path = directory / filename
        path.write_text(text)
        out.append(path)
    return out


if __name__ == "__main__":
    for p in write_assets():
        print(f"wrote {p}")
