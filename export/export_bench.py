#!/usr/bin/env python3
"""The exported fighter graph's cost at batch 1 against the bare actor MLP (`make bench`):

    export_graph_batch1_us      the whole graph the exporter writes (raw state in, ctrl out)
    export_mlp_batch1_us        the actor's MLP alone, observation in, action out
    export_graph_over_mlp       their ratio (goal <= 1.5)
    export_graph_over_mlp_bound the same with inputs and output bound once, as the C++ runtime
                                calls ONNX Runtime (no numpy conversion of six inputs per call)
    export_graph_nodes          operations in the graph, as written and as ONNX Runtime runs it
    shipped_graph_batch1_us     the shipped watch pair's red.onnx, as exported then

each the fastest of 20 rounds of 50 calls, graph and MLP alternated (docs/policy_format.md), on
ONNX Runtime with one thread, the actor of CONFIG's sizes (shadowbox.toml: [512, 256]) with
random weights and normaliser statistics (the cost does not depend on the values), the arena's
ctrl ranges. The parity of the same graph with the policy as training runs it is checked too.

    python export/export_bench.py [--config trainer/configs/shadowbox.toml]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import mujoco
import numpy as np
import onnx
import torch

import export_onnx as ex
from aip import names
from aip.config import load_config
from aip.env import ArenaLayout
from aip.networks import Actor

REPO = Path(__file__).resolve().parents[1]
ARENA = REPO / "trainer" / "aip" / "assets" / "arena.xml"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", type=Path, default=REPO / "trainer" / "configs" / "shadowbox.toml")
    args = ap.parse_args()
    cfg = load_config(args.config)
    model = mujoco.MjModel.from_xml_path(str(ARENA))
    layout = ArenaLayout.from_model(model, names)
    spec = layout.spec
    torch.manual_seed(0)
    actor = Actor(spec.obs_size, len(names.ACTUATORS), list(cfg.ppo.actor_hidden), action_std=1.0)
    with torch.no_grad():
        actor.obs_norm.mean.normal_(0.0, 0.5)
        actor.obs_norm.var.uniform_(0.1, 2.0)
        actor.net[-1].weight.normal_(0.0, 0.05)
    actor.eval()
    red = layout.fighters[0]
    module = ex.StateToCtrl(spec, actor, red.ctrl_low, red.ctrl_high).eval()

    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(names.STAND_KEY).id)
    rng = np.random.default_rng(0)
    data.qvel[:] = rng.normal(0.0, 0.5, model.nv)
    mujoco.mj_kinematics(model, data)

    def raw(f):
        return (data.qpos[red.qpos_idx if f == 0 else layout.fighters[1].qpos_idx].astype(np.float32)[None],
                data.qvel[red.qvel_idx if f == 0 else layout.fighters[1].qvel_idx].astype(np.float32)[None],
                data.xpos[layout.fighters[f].body_ids].astype(np.float32)[None])  # fmt: skip

    state = raw(0) + raw(1)
    feed = dict(zip(ex.INPUTS, state))
    with tempfile.TemporaryDirectory() as tmp:
        graph_path, mlp_path = Path(tmp) / "graph.onnx", Path(tmp) / "mlp.onnx"
        ex.export_graph(module, ex.example_inputs({"feature_spec": spec.to_dict()}), ex.INPUTS, ["ctrl"], graph_path, {})
        ex.export_graph(actor.net, (torch.zeros(1, spec.obs_size),), ["obs"], ["action"], mlp_path, {})
        opts = ex.ort.SessionOptions()
        opts.optimized_model_filepath = str(Path(tmp) / "graph.opt.onnx")
        ex.ort.InferenceSession(str(graph_path), opts, providers=["CPUExecutionProvider"])
        optimized = len(onnx.load(opts.optimized_model_filepath).graph.node)
        graph = ex.ort_session(graph_path)
        with torch.no_grad():
            training = module.reference(*(torch.from_numpy(a) for a in state)).numpy()
        diff = float(np.abs(ex.run_ort(graph, state) - training).max())
        mlp = ex.ort_session(mlp_path)
        mlp_feed = {"obs": np.zeros((1, spec.obs_size), np.float32)}
        graph_us, mlp_us = ex.batch1_latency_us([(graph, feed), (mlp, mlp_feed)])
        graph_bound_us, mlp_bound_us = ex.batch1_latency_us([(graph, feed), (mlp, mlp_feed)], bound=True)
        nodes = sum(n.op_type != "Constant" for n in onnx.load(str(graph_path)).graph.node)
    shipped = REPO / "demo_project" / "policies" / "red.onnx"
    print(f"export_actor_hidden: {list(cfg.ppo.actor_hidden)}")
    print(f"export_graph_batch1_us: {graph_us:.1f}")
    print(f"export_mlp_batch1_us: {mlp_us:.1f}")
    print(f"export_graph_over_mlp: {graph_us / mlp_us:.2f}")
    print(f"export_graph_bound_batch1_us: {graph_bound_us:.1f}")
    print(f"export_mlp_bound_batch1_us: {mlp_bound_us:.1f}")
    print(f"export_graph_over_mlp_bound: {graph_bound_us / mlp_bound_us:.2f}")
    print(f"export_graph_nodes: {nodes} written, {optimized} after ONNX Runtime's optimiser (the MLP: 3)")
    print(f"export_graph_vs_training_policy_max_abs_diff: {diff:.2e}")
    if shipped.exists():
        print(f"shipped_graph_batch1_us: {ex.batch1_latency_us([(ex.ort_session(shipped), feed)])[0]:.1f}")
    return 0 if diff <= 1e-4 else 1


if __name__ == "__main__":
    sys.exit(main())
