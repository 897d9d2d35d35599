"""Every method, property and signal the extension registers has a class-reference entry."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
GLUE = REPO / "godot_plugin" / "src" / "godot"
DOCS = REPO / "godot_plugin" / "doc_classes"
CLASSES = {"AIPArena": "arena_node.cpp", "AIPFighter": "fighter_node.cpp", "AIPPolicyModel": "policy_model.cpp"}


def registered(source: str) -> tuple[set[str], set[str], set[str], set[str]]:
    text = (GLUE / source).read_text()
    methods = set(re.findall(r'bind_method<[^>]+>\(c, "(\w+)"', text))
    props = set(re.findall(r'bind_(?:enum_)?property\(c, "(\w+)"', text))
    signals = set(re.findall(r'bind_signal\(c, "(\w+)"', text))
    # constants: bound from arrays of names (const char* const kFooConstants[] = {"A", "B"})
    constants = set()
    for names in re.findall(r"const char\* const k\w+Constants\[\] = \{([^}]*)\}", text):
        constants |= set(re.findall(r'"(\w+)"', names))
    return methods, props, signals, constants


@pytest.mark.parametrize("cls", sorted(CLASSES))
def test_class_reference_covers_the_bindings(cls):
    methods, props, signals, constants = registered(CLASSES[cls])
    assert methods, f"no bind_method found in {CLASSES[cls]}"
    root = ET.parse(DOCS / f"{cls}.xml").getroot()
    assert root.get("name") == cls
    doc_methods = {m.get("name") for m in root.iter("method")}
    doc_props = {m.get("name") for m in root.iter("member")}
    doc_signals = {s.get("name") for s in root.iter("signal")}
    # Property accessors are documented through their member entry.
    accessors = set()
    for m in root.iter("member"):
        accessors |= {m.get("setter"), m.get("getter")}
    assert methods - doc_methods - accessors == set(), "undocumented methods"
    assert props == doc_props, "members differ from the registered properties"
    assert signals == doc_signals, "signals differ"
    assert constants == {c.get("name") for c in root.iter("constant")}, "constants differ"
    for node in root.iter():
        if node.tag in ("method", "member", "signal", "constant"):
            text = "".join(node.itertext()).strip()
            assert text, f"{cls}.{node.get('name')} has an empty description"
