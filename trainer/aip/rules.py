"""The constants of the rules that trainer and runtime both implement, in one place.

docs/rules.md defines each rule and names its two implementations. The trainer reads these names
(aip.strikes, aip.env, aip.assist, aip.partner, aip.config's defaults); the runtime's core reads
the C++ header that the build generates from this file (SConstruct runs `cpp_header()`:
build/<target>/gen/aip_rules.gen.h, constants `aip::rules::kName`), so no number is copied by
hand. tests/python/test_rules.py fails when the built header and this file differ.

Plain Python with no imports: the build loads this file on its own, outside the trainer's package.
"""

from __future__ import annotations

# --- hits (aip.strikes, core/rules.h HitRule) ------------------------------------------------
HIT_SPEED_M_S = 2.0
"""a new touch of glove and head or torso scores when the glove closes on it at least this fast"""
HIT_TOUCH_MARGIN_M = 0.02
"""glove and target surfaces closer than this touch"""

# --- falls (aip.env ArenaEnv.lowest_point / fallen, core/rules.h geom_lowest_point) ----------
FALL_MARGIN_M = 0.01
"""a geom of a body other than the feet whose lowest point is below this height touches the floor"""

# --- balance assist (aip.assist, core/rules.h balance_torque) --------------------------------
ASSIST_FREE_LEAN_DEG = 8.0
"""lean of the centre of mass off the feet's midpoint left wholly to the policy"""
ASSIST_DAMPING_RATIO = 1.0
"""damping of the tipping rate, for a pendulum of the fighter's mass and height"""
ASSIST_MIN_HEIGHT_M = 0.1
"""the centre of mass's height above the feet is taken as at least this"""

# --- physical puppet drive (aip.partner, core/rules.h puppet_root_wrench) --------------------
PUPPET_ROOT_HZ = 3.0
"""natural frequency of the root spring: stiffness M (2 pi f)^2"""
PUPPET_DAMPING_RATIO = 1.0
"""of the root spring-damper (1: critically damped)"""
PUPPET_MAX_FORCE_G = 1.0
"""the root spring's force is at most this many times the fighter's weight"""
PUPPET_TURN_RADIUS_M = 0.2
"""rotation gains and torque cap are the linear ones times r^2 and r"""
PUPPET_MAX_LAG_M = 0.25
"""a clip farther than this from its body waits for it (physical and tracked drives)"""

# --- auto-face (aip.partner.face, aip.command_player.face, core/command_player.h face) --------
FACE_GAIN = 3.0
"""turn rate per radian of heading error"""
FACE_MAX_RAD_S = 2.5
"""largest auto-face turn rate"""

# --- reference clips (aip.tracker.reference.check_clip, core/puppet.h check_reference_clips) ---
REFERENCE_RANGE_TOLERANCE_RAD = 0.05
"""a reference clip is refused where a hinge leaves its model range by more than this"""
REFERENCE_MAX_ROOT_JUMP_M = 0.5
"""a reference clip is refused where its root moves farther than this between two frames"""

# --- game ticks (aip.tracked_drive, core/arena.cpp commanded fighters) ------------------------
GAME_TICK_SUBSTEPS = 2
"""physics steps per game tick (120 Hz physics, 60 Hz ticks): commands and auto-face act once a tick"""


def constants() -> dict[str, tuple[float, str]]:
    """name -> (value, doc line) of every rule constant, in file order."""
    import ast
    from pathlib import Path

    tree = ast.parse(Path(__file__).read_text(encoding="utf-8"))
    out: dict[str, tuple[float, str]] = {}
    body = tree.body
    for i, node in enumerate(body):
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            name = node.targets[0].id
            if not name.isupper():
                continue
            doc = ""
            nxt = body[i + 1] if i + 1 < len(body) else None
            if isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant) and isinstance(nxt.value.value, str):
                doc = nxt.value.value
            out[name] = (float(globals()[name]), doc)
    return out


def cpp_name(name: str) -> str:
    """HIT_SPEED_M_S -> kHitSpeedMS (the generated header's spelling)."""
    return "k" + "".join(part.capitalize() for part in name.lower().split("_"))


def cpp_header() -> str:
    """The C++ header the build generates (build/<target>/gen/aip_rules.gen.h)."""
    lines = [
        "// Generated at build time by SConstruct from trainer/aip/rules.py. Do not edit:",
        "// change the rule constant there (docs/rules.md), for trainer and runtime at once.",
        "#pragma once",
        "",
        "namespace aip {",
        "namespace rules {",
        "",
    ]
    for name, (value, doc) in constants().items():
        lines.append(f"// {doc}")
        lines.append(f"constexpr double {cpp_name(name)} = {value!r};")
    lines += ["", "}  // namespace rules", "}  // namespace aip", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    import sys

    text = cpp_header()
    if len(sys.argv) > 1:
        with open(sys.argv[1], "w", encoding="utf-8") as f:
            f.write(text)
    else:
        sys.stdout.write(text)
