"""The extension inside headless Godot, checked against Python's MuJoCo and onnxruntime."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import onnx
import onnxruntime as ort
import pytest
from onnx import TensorProto, helper

from godot_env import make_project, run_godot

HERE = Path(__file__).resolve().parent
GODOT_TESTS = HERE.parent / "godot"

# A three-link chain that falls, swings and hits the floor: contacts and joints, so a parity
# failure in any part of stepping shows up.
CHAIN_XML = """
<mujoco model="chain">
  <option timestep="0.004" integrator="implicitfast"/>
  <worldbody>
    <geom name="floor" type="plane" size="4 4 0.1" rgba="0.6 0.6 0.6 1"/>
    <body name="base" pos="0 0 1.2" euler="20 10 0">
      <freejoint/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.05" rgba="0.8 0.2 0.2 1"/>
      <body name="mid" pos="0.3 0 0">
        <joint name="j1" type="hinge" axis="0 1 0" damping="0.1"/>
        <geom type="box" pos="0.15 0 0" size="0.15 0.04 0.04" rgba="0.2 0.2 0.8 1"/>
        <body name="tip" pos="0.3 0 0">
          <joint name="j2" type="hinge" axis="0 0 1" range="-60 60"/>
          <geom type="sphere" pos="0.1 0 0" size="0.07" rgba="0.2 0.8 0.2 1"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator><position joint="j1" kp="5"/></actuator>
</mujoco>
"""
STEPS = 400


def write_fixtures(folder: Path) -> None:
    (folder / "chain.xml").write_text(CHAIN_XML)
    model = mujoco.MjModel.from_xml_path(str(folder / "chain.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for _ in range(STEPS):
        mujoco.mj_step(model, data)
    mujoco.mj_kinematics(model, data)
    (folder / "chain_expected.json").write_text(json.dumps({
        "nbody": model.nbody, "steps": STEPS,
        "xpos": data.xpos.ravel().tolist(), "qpos": data.qpos.tolist()}))
    (folder / "malformed.xml").write_text("<mujoco><worldbody><body name='x'><geom size='0.1'/></worldbody>")

    # tiny.onnx: act = tanh(obs @ W + b), obs [1, 4] -> act [1, 3]
    rng = np.random.default_rng(7)
    w = rng.normal(size=(4, 3)).astype(np.float32)
    b = rng.normal(size=(3,)).astype(np.float32)
    graph = helper.make_graph(
        [helper.make_node("MatMul", ["obs", "W"], ["h"]), helper.make_node("Add", ["h", "b"], ["z"]),
         helper.make_node("Tanh", ["z"], ["act"])],
        "tiny",
        [helper.make_tensor_value_info("obs", TensorProto.FLOAT, [1, 4])],
        [helper.make_tensor_value_info("act", TensorProto.FLOAT, [1, 3])],
        initializer=[helper.make_tensor("W", TensorProto.FLOAT, w.shape, w.ravel()),
                     helper.make_tensor("b", TensorProto.FLOAT, b.shape, b)])
    m = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], ir_version=9)
    m.metadata_props.append(onnx.StringStringEntryProto(key="purpose", value="test"))
    onnx.checker.check_model(m)
    onnx.save(m, str(folder / "tiny.onnx"))
    session = ort.InferenceSession(str(folder / "tiny.onnx"), providers=["CPUExecutionProvider"])
    cases = []
    for _ in range(5):
        obs = rng.normal(size=(1, 4)).astype(np.float32)
        act = session.run(["act"], {"obs": obs})[0]
        cases.append({"obs": obs.ravel().tolist(), "act": act.ravel().tolist()})
    (folder / "tiny_expected.json").write_text(json.dumps({"cases": cases}))
    (folder / "garbage.onnx").write_bytes(b"\x08\x07this is not an onnx model" * 10)


@pytest.fixture(scope="module")
def godot_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("godot_runtime")
    fixtures = root / "fixtures"
    fixtures.mkdir()
    write_fixtures(fixtures)
    project = make_project(root, [GODOT_TESTS / "test_runtime.gd"])
    run = run_godot(project, ["--script", "res://test_runtime.gd", "--", str(fixtures)])
    print(run.stdout)
    return run


REQUIRED = [
    "extension loaded and class registered: AIPArena",
    "MJCF stepped 400 steps matches Python MuJoCo to 1e-9",
    "qpos matches Python MuJoCo to 1e-9",
    "ONNX output matches onnxruntime in Python to 1e-6",
    "missing MJCF refused, node inert",
    "malformed MJCF refused, node inert",
    "missing ONNX refused",
    "malformed ONNX refused",
    "ONNX with the wrong input shape refused",
    "AIPArena steps in _physics_process",
]


def test_godot_runtime_passes(godot_run):
    assert godot_run.returncode == 0, f"Godot exited {godot_run.returncode}\n{godot_run.stdout}\n{godot_run.stderr[-4000:]}"
    assert not godot_run.fails, "\n".join(godot_run.fails)


@pytest.mark.parametrize("check", REQUIRED)
def test_required_check_passed(godot_run, check):
    assert any(line.startswith("PASS " + check) for line in godot_run.passes), \
        f"no PASS line for {check!r}\n{godot_run.stdout}\n{godot_run.stderr[-3000:]}"


def test_bad_input_reported_through_godot(godot_run):
    # Refusals are printed by Godot's error output (print_error) with the reason and our file.
    err = godot_run.stderr
    assert "AIPArena: cannot load MJCF" in err and "missing.xml" in err, err[-3000:]
    assert "AIPPolicyModel" in err and "shape" in err, err[-3000:]
    assert "arena_node.cpp" in err or "policy_model.cpp" in err, "error lines should carry file and line"
