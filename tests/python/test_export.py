"""ONNX export of a (tiny) trained run, and the runtime's parity with it: C++ core and Godot."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import onnx
import pytest
from onnx import TensorProto, helper

from godot_env import make_project, run_godot

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "export"))
import export_onnx  # noqa: E402

ARENA = REPO / "trainer" / "aip" / "assets" / "arena.xml"


def tiny_checkpoint(root: Path) -> Path:
    """A real training run of three iterations (the smoke config), for its checkpoint."""
    runs = root / "runs"
    subprocess.run([sys.executable, str(REPO / "trainer" / "train.py"), "--config", str(REPO / "trainer/configs/smoke.toml"),
                    "--set", "run.iterations=2", "--set", "run.checkpoint_every_iters=2", "--set", f"run.runs_dir={runs}"],
                   check=True, capture_output=True, timeout=600)
    return next(runs.glob("*/checkpoint.pt"))


def write_bad_models(out: Path) -> None:
    bad = out / "bad"
    bad.mkdir()
    good = onnx.load(str(out / "red.onnx"))

    def with_meta(model, **changes):
        m = onnx.ModelProto()
        m.CopyFrom(model)
        props = {p.key: p.value for p in m.metadata_props}
        props.update(changes)
        del m.metadata_props[:]
        for k, v in props.items():
            if v is not None:
                m.metadata_props.append(onnx.StringStringEntryProto(key=k, value=v))
        return m

    onnx.save(with_meta(good, **{"aip/arena_sha256": "0" * 64}), str(bad / "other_arena.onnx"))
    renamed = onnx.ModelProto()
    renamed.CopyFrom(good)
    renamed.graph.input[0].name = "qpos"
    for node in renamed.graph.node:
        for i, name in enumerate(node.input):
            if name == "self_qpos":
                node.input[i] = "qpos"
    onnx.save(renamed, str(bad / "renamed_input.onnx"))
    # Right names and metadata, one input one number too long.
    inputs = []
    for inp in good.graph.input:
        dims = [d.dim_value for d in inp.type.tensor_type.shape.dim]
        if inp.name == "self_qpos":
            dims[1] += 1
        inputs.append(helper.make_tensor_value_info(inp.name, TensorProto.FLOAT, dims))
    nu = good.graph.output[0].type.tensor_type.shape.dim[1].dim_value
    graph = helper.make_graph([helper.make_node("Constant", [], ["ctrl"], value=helper.make_tensor(
        "c", TensorProto.FLOAT, [1, nu], [0.0] * nu))], "wrong", inputs,
        [helper.make_tensor_value_info("ctrl", TensorProto.FLOAT, [1, nu])])
    wrong = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], ir_version=9)
    onnx.save(with_meta(wrong, **{p.key: p.value for p in good.metadata_props}), str(bad / "wrong_shape.onnx"))
    # Right names, shapes and metadata, but it answers NaN: refused at run time, not at load.
    nan_inputs = [helper.make_tensor_value_info(i.name, TensorProto.FLOAT,
                                                [d.dim_value for d in i.type.tensor_type.shape.dim])
                  for i in good.graph.input]
    nan_graph = helper.make_graph([helper.make_node("Constant", [], ["ctrl"], value=helper.make_tensor(
        "c", TensorProto.FLOAT, [1, nu], [float("nan")] * nu))], "nan", nan_inputs,
        [helper.make_tensor_value_info("ctrl", TensorProto.FLOAT, [1, nu])])
    nan_model = helper.make_model(nan_graph, opset_imports=[helper.make_opsetid("", 17)], ir_version=9)
    onnx.save(with_meta(nan_model, **{p.key: p.value for p in good.metadata_props}), str(bad / "nan_ctrl.onnx"))
    (bad / "corrupt.onnx").write_bytes((out / "red.onnx").read_bytes()[:200])
    stripped = onnx.ModelProto()
    stripped.CopyFrom(good)
    del stripped.metadata_props[:]
    onnx.save(stripped, str(bad / "no_metadata.onnx"))


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    root = tmp_path_factory.mktemp("export")
    checkpoint = tiny_checkpoint(root)
    out = root / "policies"
    report = export_onnx.export(checkpoint, out, ARENA, 32, synthetic=True)
    write_bad_models(out)
    return out, report


def test_export_writes_a_model_per_fighter_with_metadata(exported):
    out, _ = exported
    for fighter in ("red", "blue"):
        model = onnx.load(str(out / f"{fighter}.onnx"))
        meta = {p.key: p.value for p in model.metadata_props}
        assert meta["aip/fighter"] == fighter
        assert meta["aip/format_version"] == export_onnx.FORMAT_VERSION
        assert len(meta["aip/arena_sha256"]) == 64
        assert meta["aip/bodies"].split()[0] == "pelvis"
        assert [i.name for i in model.graph.input] == list(export_onnx.INPUTS)
        assert [o.name for o in model.graph.output] == ["ctrl"]
        assert model.opset_import[0].version == 17 and model.ir_version == 9
        assert not list(out.glob("*.onnx.data")), "weights must live inside the .onnx file"


def test_torch_and_onnxruntime_agree(exported):
    _, report = exported
    assert report["parity_ok"], report
    assert float(report["torch_vs_onnxruntime_max_abs_diff"]) <= 1e-5


def test_export_refuses_a_checkpoint_for_another_arena(exported, tmp_path):
    out, _ = exported
    other = tmp_path / "arena.xml"
    other.write_text(ARENA.read_text().replace('timestep="', 'timestep="0', 1))
    checkpoint = next(out.parent.glob("runs/*/checkpoint.pt"))
    with pytest.raises(export_onnx.ExportError, match="not the arena the run trained on"):
        export_onnx.export(checkpoint, tmp_path / "x", other, 4, synthetic=True)


def test_core_runtime_parity(exported):
    out, _ = exported
    exe = REPO / "build" / "template_debug" / "core_tests"
    proc = subprocess.run([str(exe), "--gtest_filter=PolicyParity.*"], capture_output=True, text=True, timeout=300,
                          env=dict(os.environ, AIP_POLICY_DIR=str(out), AIP_ARENA_XML=str(ARENA)))
    print(proc.stdout[-4000:])
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-2000:]
    assert "SKIPPED" not in proc.stdout and "[  PASSED  ] 4 tests" in proc.stdout


def test_godot_fighters_parity_and_refusals(exported, tmp_path):
    out, _ = exported
    project = make_project(tmp_path, [REPO / "tests" / "godot" / "test_fighters.gd"])
    run = run_godot(project, ["--script", "res://test_fighters.gd", "--", str(out), str(ARENA)])
    print(run.stdout)
    assert run.returncode == 0 and not run.fails, run.stdout + run.stderr[-4000:]
    for needed in ("closed-loop bout", "another arena refused", "falls back to passive", "keeps running",
                   "hit_landed emitted", "failing at run time", "knocked down once per bout"):
        assert any(needed in line for line in run.passes), f"no PASS for {needed!r}\n{run.stdout}"
    assert "AIPFighter 'red'" in run.stderr, "refusals must go through Godot's error output"


def test_shipped_policies_reproduce_their_parity_fixtures():
    """The pair in demo_project/policies (exported from our training run) runs in the C++ runtime
    exactly as the exporter saw it: ctrl on dataset states and a 2 s closed-loop bout."""
    shipped = REPO / "demo_project" / "policies"
    exe = REPO / "build" / "template_debug" / "core_tests"
    proc = subprocess.run([str(exe), "--gtest_filter=PolicyParity.CtrlMatches*:PolicyParity.ClosedLoop*"],
                          capture_output=True, text=True, timeout=300,
                          env=dict(os.environ, AIP_POLICY_DIR=str(shipped), AIP_ARENA_XML=str(ARENA)))
    print(proc.stdout[-3000:])
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-2000:]
    assert "[  PASSED  ] 2 tests" in proc.stdout
