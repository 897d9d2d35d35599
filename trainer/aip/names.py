"""The one place for the boxer's names: bodies, joints, actuators, key bodies, fighters.

Everything that indexes the boxer (trainer, exporter, motion tools) looks names up here and
turns them into MuJoCo ids once, at start-up. The order of `JOINTS` is the order of the hinge
angles in qpos (after the 7 numbers of the free root) and in every motion clip.

Frame convention of the boxer (the MJCF in `aip.character`): z up, metres, the character faces
+x and its left is +y at the rest pose (qpos of the hinges all zero: upright, arms and legs
hanging straight down). Three-axis joints are three hinges in one body, composed intrinsically in
the order listed (first name = first rotation, as MuJoCo composes joints of one body).
"""

from __future__ import annotations

FIGHTERS: tuple[str, str] = ("red", "blue")

# Bodies in model order, root first (the pelvis carries the free joint). Hands have no joint of
# their own: they are welded to the forearm and carry the glove.
ROOT_BODY = "pelvis"
BODIES: tuple[str, ...] = (
    "pelvis",
    "torso",
    "head",
    "right_upper_arm",
    "right_lower_arm",
    "right_hand",
    "left_upper_arm",
    "left_lower_arm",
    "left_hand",
    "right_thigh",
    "right_shin",
    "right_foot",
    "left_thigh",
    "left_shin",
    "left_foot",
)

# The 28 hinges in qpos order. Sign conventions (rest pose, character facing +x):
#   abdomen/neck: z = turn left, y = bend forward, x = lean to the right
#   shoulder_y: negative = arm forward (flexion); shoulder_x: abduction is negative on the right,
#   positive on the left; shoulder_z: twist about the upper arm
#   elbow, knee: positive = flexion; hip_y: negative = thigh forward; ankle_y: positive = toes down
ROOT_JOINT = "root"
JOINTS: tuple[str, ...] = (
    "abdomen_z", "abdomen_y", "abdomen_x",
    "neck_z", "neck_y", "neck_x",
    "right_shoulder_y", "right_shoulder_x", "right_shoulder_z", "right_elbow",
    "left_shoulder_y", "left_shoulder_x", "left_shoulder_z", "left_elbow",
    "right_hip_y", "right_hip_x", "right_hip_z", "right_knee",
    "right_ankle_y", "right_ankle_x", "right_ankle_z",
    "left_hip_y", "left_hip_x", "left_hip_z", "left_knee",
    "left_ankle_y", "left_ankle_x", "left_ankle_z",
)  # fmt: skip

# One position actuator per hinge, same order, same name.
ACTUATORS: tuple[str, ...] = JOINTS

HEAD_BODY = "head"
HAND_BODIES: tuple[str, str] = ("right_hand", "left_hand")
FOOT_BODIES: tuple[str, str] = ("right_foot", "left_foot")
TORSO_BODIES: tuple[str, str] = ("pelvis", "torso")
KEY_BODIES: tuple[str, ...] = (HEAD_BODY, *HAND_BODIES, *FOOT_BODIES)

# Geoms the other code may need by name (the glove is the striking surface).
GLOVE_GEOMS: tuple[str, str] = ("right_glove", "left_glove")
# What a glove scores on (the hit rule, docs/rules.md) is every geom of HEAD_BODY and TORSO_BODIES.
FOOT_GEOMS: tuple[str, str] = ("right_foot", "left_foot")
FLOOR_GEOM = "floor"

# Sizes of the state layout of one boxer.
N_HINGES = len(JOINTS)  # 28
NQ_BOXER = 7 + N_HINGES  # 35: root pos (3), root quat wxyz (4), hinges
NV_BOXER = 6 + N_HINGES  # 34: root lin vel (world), root ang vel (local), hinges

# Keyframe holding the standing guard pose (both boxers in the arena).
STAND_KEY = "stand"


def prefixed(fighter: str, name: str) -> str:
    """Name of a boxer element inside the arena model, e.g. prefixed("red", "pelvis") -> "red/pelvis"."""
    if fighter not in FIGHTERS:
        raise ValueError(f"unknown fighter {fighter!r}; valid: {', '.join(FIGHTERS)}")
    return f"{fighter}/{name}"
