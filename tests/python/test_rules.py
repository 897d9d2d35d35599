"""One set of rule constants (trainer/aip/rules.py, docs/rules.md): the runtime's header is
generated from it, the trainer reads it, and no second copy of a number lives anywhere else."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from aip import assist, command_player, config, partner, rules

REPO = Path(__file__).resolve().parents[2]


def built_headers() -> list[Path]:
    found = sorted((REPO / "build").glob("template_*/gen/aip_rules.gen.h"))
    if not found:
        pytest.fail("build/<target>/gen/aip_rules.gen.h missing: run scons (make build) first")
    return found


def test_the_built_header_is_generated_from_rules_py():
    for header in built_headers():
        assert header.read_text() == rules.cpp_header(), f"{header} is stale: rebuild (make build)"


def test_the_header_holds_every_constant_with_its_value():
    text = rules.cpp_header()
    for name, (value, doc) in rules.constants().items():
        assert doc, f"rules.{name} has no doc line"
        match = re.search(rf"constexpr double {rules.cpp_name(name)} = ([^;]+);", text)
        assert match and float(match.group(1)) == value, name
    assert rules.cpp_name("HIT_SPEED_M_S") == "kHitSpeedMS"


def test_the_trainer_reads_the_rules():
    env = config.EnvConfig()
    assert env.hit_speed_m_s == rules.HIT_SPEED_M_S
    assert env.fall_contact_margin_m == rules.FALL_MARGIN_M
    assert (assist.FREE_LEAN_DEG, assist.DAMPING_RATIO) == (rules.ASSIST_FREE_LEAN_DEG, rules.ASSIST_DAMPING_RATIO)
    assert (partner.ROOT_HZ, partner.DAMPING_RATIO, partner.MAX_FORCE_G, partner.TURN_RADIUS_M, partner.MAX_LAG_M) == (
        rules.PUPPET_ROOT_HZ, rules.PUPPET_DAMPING_RATIO, rules.PUPPET_MAX_FORCE_G, rules.PUPPET_TURN_RADIUS_M,
        rules.PUPPET_MAX_LAG_M)  # fmt: skip
    assert (partner.TURN_GAIN, partner.MAX_TURN_RAD_S) == (rules.FACE_GAIN, rules.FACE_MAX_RAD_S)
    # aip.command_player keeps its own names for the auto-face gains: they must stay the rule's
    assert (command_player.FACE_GAIN, command_player.FACE_MAX_RAD_S) == (rules.FACE_GAIN, rules.FACE_MAX_RAD_S)


# Where the numbers lived before they had one place: a second definition must not come back.
COPIES = {
    "godot_plugin/src": [r"hit_speed_mps_? = \d", r"fall_margin_m = \d", r"free_lean_deg = \d", r"root_hz = \d",
                         r"max_lag_m = \d", r"kFaceGain = \d", r"kFaceMaxRadS = \d", r"std::max\(0\.1, "],
    "demo_project/scenes": [r"hit_speed\w* := \d", r"error \* 3\.0"],
    "trainer/aip": [r"^(FREE_LEAN_DEG|ROOT_HZ|MAX_LAG_M|TURN_GAIN|HIT_SPEED\w*) = \d", r"hit_speed_m_s: float = \d",
                    r"fall_contact_margin_m: float = \d"],
}  # fmt: skip


def test_no_second_copy_of_a_rule_constant():
    found = []
    for folder, patterns in COPIES.items():
        for path in sorted((REPO / folder).rglob("*")):
            if path.suffix not in (".h", ".cpp", ".gd", ".py") or path.name == "rules.py":
                continue
            text = path.read_text(encoding="utf-8")
            for p in patterns:
                found += [f"{path.relative_to(REPO)}: {m.group(0)}" for m in re.finditer(p, text, flags=re.M)]
    assert not found, "rule constants defined outside trainer/aip/rules.py:\n" + "\n".join(found)


def test_the_class_reference_gives_the_rules_default():
    doc = (REPO / "godot_plugin" / "doc_classes" / "AIPArena.xml").read_text()
    default = re.search(r'<member name="hit_speed"[^>]*default="([^"]+)"', doc).group(1)
    assert float(default) == rules.HIT_SPEED_M_S
