"""The Godot addon ships the trainer's arena model byte for byte."""

from __future__ import annotations

import hashlib
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_addon_arena_is_the_trainers_arena():
    trainer = REPO / "trainer" / "aip" / "assets" / "arena.xml"
    shipped = REPO / "demo_project" / "addons" / "aip" / "models" / "arena.xml"
    assert shipped.exists(), f"{shipped} missing: copy {trainer} there (make assets)"
    assert sha256(shipped) == sha256(trainer), (
        f"{shipped} differs from {trainer}: run `make assets` after changing the character")


def test_gdextension_names_built_libraries():
    text = (REPO / "demo_project" / "addons" / "aip" / "aip.gdextension").read_text()
    assert 'entry_symbol = "aip_library_init"' in text
    assert 'compatibility_minimum = "4.6"' in text
    for lib in ("libmujoco.so.4.0.1", "libonnxruntime.so.1", "libaip.linux.template_debug.x86_64.so"):
        assert lib in text


def test_shipped_policies_come_with_their_evaluation():
    """demo_project/policies/evaluation.json is trainer/evaluate.py's report of the very
    snapshot the ONNX models were exported from (the demo's tests rely on its figures)."""
    import json

    import onnx

    policies = REPO / "demo_project" / "policies"
    report = json.loads((policies / "evaluation.json").read_text())
    for fighter in ("red", "blue"):
        meta = {p.key: p.value for p in onnx.load(str(policies / f"{fighter}.onnx")).metadata_props}
        assert meta["aip/run_id"] == report["run_id"], fighter
        assert int(meta["aip/iteration"]) == report["iteration"], fighter
    start = report["policy"]["demo_start"]
    assert 0 < start["mean_time_standing_s"] <= start["episode_s"]


def test_spar_policy_comes_with_its_evaluation():
    """demo_project/policies/spar/red.onnx (red in spar mode) is the snapshot its evaluation.json
    reports on, for this arena, trained with the balance help spar mode gives it."""
    import json

    import onnx

    spar = REPO / "demo_project" / "policies" / "spar"
    report = json.loads((spar / "evaluation.json").read_text())
    meta = {p.key: p.value for p in onnx.load(str(spar / "red.onnx")).metadata_props}
    assert meta["aip/run_id"] == report["run_id"]
    assert int(meta["aip/iteration"]) == report["iteration"]
    watch = {p.key: p.value for p in onnx.load(str(spar.parent / "red.onnx")).metadata_props}
    assert meta["aip/arena_sha256"] == watch["aip/arena_sha256"]
    main = (REPO / "demo_project" / "scenes" / "main.gd").read_text()
    assist = float(main.split("var spar_assist := ")[1].split()[0])
    against = report["policy"]["against_partner"]["red"]
    assert against["assist"] == assist, "evaluated (and trained) with spar mode's balance help"
    assert 0 < against["mean_time_standing_s"] <= against["episode_s"]
