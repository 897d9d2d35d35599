"""Test fixture, not the exporter: tracker ONNX models for the C++ core tests (TrackerModel.*,
TrackedDrive.* in godot_plugin/tests/test_tracker.cpp).

A zero-residual (untrained) tracker is exactly ``ctrl = clip(ref_qpos[:, 0, 7:], ctrl_low,
ctrl_high)``: PD targets at the reference's next frame. Its inputs, output and metadata are the
tracker format's (docs/godot_runtime.md, "The tracker"), filled from the arena as the exporter
fills a fighter policy's. Beside it, models the runtime must refuse.

    python tests/python/tracker_fixture.py OUT_DIR [ARENA_XML]
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import mujoco
import numpy as np
import onnx
from onnx import TensorProto, helper

from aip.config import SimConfig

REPO = Path(__file__).resolve().parents[2]
ARENA = REPO / "trainer" / "aip" / "assets" / "arena.xml"
REF_OFFSETS = (1, 2, 8)


def custom_text(model: mujoco.MjModel, name: str) -> str:
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXT, name)
    return bytes(model.text_data[model.text_adr[i]:model.text_adr[i] + model.text_size[i] - 1]).decode()


def arena_facts(arena: Path) -> tuple[dict[str, str], np.ndarray, np.ndarray, int, int, int]:
    """Metadata shared with a fighter policy, ctrl range of the first fighter, nq, nv, nbody."""
    model = mujoco.MjModel.from_xml_path(str(arena))
    fighter = custom_text(model, "aip:fighters").split()[0]
    bodies, joints, actuators = (custom_text(model, k).split() for k in ("aip:bodies", "aip:joints", "aip:actuators"))
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{fighter}/{a}") for a in actuators]
    ctrl = model.actuator_ctrlrange[ids].astype(np.float32)
    meta = {
        "aip/format_version": "1",
        "aip/kind": "tracker",
        "aip/arena_sha256": hashlib.sha256(arena.read_bytes()).hexdigest(),
        "aip/bodies": " ".join(bodies),
        "aip/joints": " ".join(joints),
        "aip/actuators": " ".join(actuators),
        "aip/sim_dt_s": repr(float(model.opt.timestep)),
        "aip/policy_hz": repr(float(SimConfig().policy_hz)),
        "aip/ref_offsets": " ".join(str(k) for k in REF_OFFSETS),
        "aip/run_id": "tracker_fixture",
        "aip/inputs": "self_qpos self_qvel self_xpos ref_qpos",
        "aip/outputs": "ctrl",
    }
    return meta, ctrl[:, 0], ctrl[:, 1], 7 + len(joints), 6 + len(joints), len(bodies)


def save(graph: onnx.GraphProto, meta: dict[str, str], path: Path) -> None:
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], ir_version=9)
    for k, v in meta.items():
        if v is not None:
            model.metadata_props.append(onnx.StringStringEntryProto(key=k, value=v))
    onnx.checker.check_model(model)
    onnx.save(model, str(path))


def zero_residual_graph(low, high, nq: int, nv: int, nbody: int, frames: int) -> onnx.GraphProto:
    """ctrl = min(max(ref_qpos[:, 0, 7:], low), high)."""
    nu = len(low)
    nodes = [
        helper.make_node("Gather", ["ref_qpos", "first"], ["next"], axis=1),  # [1, nq]
        helper.make_node("Slice", ["next", "hinge_start", "hinge_end", "axis1"], ["hinges"]),
        helper.make_node("Max", ["hinges", "low"], ["above"]),
        helper.make_node("Min", ["above", "high"], ["ctrl"]),
    ]
    inputs = [helper.make_tensor_value_info("self_qpos", TensorProto.FLOAT, [1, nq]),
              helper.make_tensor_value_info("self_qvel", TensorProto.FLOAT, [1, nv]),
              helper.make_tensor_value_info("self_xpos", TensorProto.FLOAT, [1, nbody, 3]),
              helper.make_tensor_value_info("ref_qpos", TensorProto.FLOAT, [1, frames, nq])]
    init = [helper.make_tensor("first", TensorProto.INT64, [], [0]),
            helper.make_tensor("hinge_start", TensorProto.INT64, [1], [7]),
            helper.make_tensor("hinge_end", TensorProto.INT64, [1], [nq]),
            helper.make_tensor("axis1", TensorProto.INT64, [1], [1]),
            helper.make_tensor("low", TensorProto.FLOAT, [nu], low),
            helper.make_tensor("high", TensorProto.FLOAT, [nu], high)]
    return helper.make_graph(nodes, "zero_residual_tracker", inputs,
                             [helper.make_tensor_value_info("ctrl", TensorProto.FLOAT, [1, nu])], initializer=init)


def fighter_graph(nq: int, nv: int, nbody: int, nu: int) -> onnx.GraphProto:
    """A fighter policy's signature answering zeros."""
    inputs = [helper.make_tensor_value_info(f"{who}_{what}", TensorProto.FLOAT, shape)
              for who in ("self", "opp") for what, shape in (("qpos", [1, nq]), ("qvel", [1, nv]), ("xpos", [1, nbody, 3]))]
    node = helper.make_node("Constant", [], ["ctrl"], value=helper.make_tensor("c", TensorProto.FLOAT, [1, nu], [0.0] * nu))
    return helper.make_graph([node], "fighter", inputs, [helper.make_tensor_value_info("ctrl", TensorProto.FLOAT, [1, nu])])


def nan_graph(nq: int, nv: int, nbody: int, frames: int, nu: int) -> onnx.GraphProto:
    """A tracker's signature answering NaN: accepted at load, refused at run time."""
    g = zero_residual_graph(np.zeros(nu, np.float32), np.zeros(nu, np.float32), nq, nv, nbody, frames)
    node = helper.make_node("Constant", [], ["ctrl"], value=helper.make_tensor("c", TensorProto.FLOAT, [1, nu], [float("nan")] * nu))
    return helper.make_graph([node], "nan_tracker", list(g.input), list(g.output))


def write_tracker_fixtures(folder: Path, arena: Path = ARENA) -> None:
    """tracker_zero.onnx and the models a runtime must refuse, into folder."""
    folder.mkdir(parents=True, exist_ok=True)
    meta, low, high, nq, nv, nbody = arena_facts(arena)
    frames = len(REF_OFFSETS)
    save(zero_residual_graph(low, high, nq, nv, nbody, frames), meta, folder / "tracker_zero.onnx")
    fighter = {**meta, "aip/kind": "fighter", "aip/ref_offsets": None, "aip/fighter": "red"}
    save(fighter_graph(nq, nv, nbody, len(low)), fighter, folder / "fighter.onnx")
    save(fighter_graph(nq, nv, nbody, len(low)), {**fighter, "aip/kind": None}, folder / "fighter_no_kind.onnx")
    save(zero_residual_graph(low, high, nq, nv, nbody, frames), {**meta, "aip/ref_offsets": "1 2"},
         folder / "tracker_wrong_frames.onnx")
    save(zero_residual_graph(low, high, nq, nv, nbody, frames), {**meta, "aip/ref_offsets": "1 soon 8"},
         folder / "tracker_bad_offsets.onnx")
    save(zero_residual_graph(low, high, nq, nv, nbody, frames), {**meta, "aip/kind": "coach"},
         folder / "tracker_unknown_kind.onnx")
    save(nan_graph(nq, nv, nbody, frames, len(low)), meta, folder / "tracker_nan.onnx")


if __name__ == "__main__":
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    write_tracker_fixtures(Path(sys.argv[1]), Path(sys.argv[2]) if len(sys.argv) == 3 else ARENA)
