#!/usr/bin/env python3
"""Rewrites exported fighter policies in the exporter's current graph, from the weights and
metadata inside them: for shipped models whose training checkpoints are not at hand.

    python export/reexport.py MODEL.onnx [MODEL.onnx ...] [--fixtures]

Each model's actor (its MLP layers), observation normaliser (mean and standard deviation) and
ctrl range are read back from its graph, rebuilt as the exporter's `StateToCtrl` and exported
again with the same metadata. The new graph must give the old one's ctrl on interaction-set states
(and on the parity fixture's states beside the model, if any) to 1e-5, or nothing is written.
--fixtures rewrites parity/states.txt and parity/rollout.txt beside a red.onnx + blue.onnx pair
from the new graphs, as the exporter writes them (docs/policy_format.md).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

import mujoco
import numpy as np
import onnx
import torch
from onnx import numpy_helper

import export_onnx as ex
from aip import names
from aip.env import ArenaLayout
from aip.networks import Actor

REPO = Path(__file__).resolve().parents[1]
ARENA = REPO / "trainer" / "aip" / "assets" / "arena.xml"


def _initializers(model: onnx.ModelProto) -> dict[str, np.ndarray]:
    return {i.name: numpy_helper.to_array(i) for i in model.graph.initializer}


def _normaliser(model: onnx.ModelProto, init: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, float]:
    """mean, std and clip of the graph's observation normaliser ((x - mean) / std, clipped)."""
    consts = {n.output[0]: numpy_helper.to_array(n.attribute[0].t) for n in model.graph.node if n.op_type == "Constant"}
    values = {**consts, **init}
    by_name = {n.name: n for n in model.graph.node}
    try:
        sub, div, clip = (by_name[f"/actor/obs_norm/{op}"] for op in ("Sub", "Div", "Clip"))
    except KeyError as e:
        raise SystemExit(f"no observation normaliser node {e} in the graph: not an export of the first form") from None
    return values[sub.input[1]], values[div.input[1]], float(values[clip.input[2]])


def rebuilt(path: Path, layout: ArenaLayout) -> tuple[ex.StateToCtrl, dict[str, str], int]:
    """The exporter's module for an exported model, its metadata and its fighter index."""
    model = onnx.load(str(path))
    meta = {p.key: p.value for p in model.metadata_props}
    fighter = meta.get("aip/fighter", "")
    if fighter not in names.FIGHTERS:
        raise SystemExit(f"{path}: aip/fighter is {fighter!r}, expected one of {names.FIGHTERS}")
    f = names.FIGHTERS.index(fighter)
    init = _initializers(model)
    weights = [init[f"actor.net.{2 * i}.weight"] for i in range(len([k for k in init if k.endswith(".weight")]))]
    biases = [init[f"actor.net.{2 * i}.bias"] for i in range(len(weights))]
    hidden = [w.shape[0] for w in weights[:-1]]
    spec = layout.spec
    actor = Actor(spec.obs_size, weights[-1].shape[0], hidden, action_std=1.0)
    mean, std, clip = _normaliser(model, init)
    with torch.no_grad():
        for i, (w, b) in enumerate(zip(weights, biases)):
            actor.net[2 * i].weight.copy_(torch.from_numpy(np.array(w)))
            actor.net[2 * i].bias.copy_(torch.from_numpy(np.array(b)))
        actor.obs_norm.mean.copy_(torch.from_numpy(mean.astype(np.float64)))
        actor.obs_norm.var.copy_(torch.from_numpy(std.astype(np.float64) ** 2 - actor.obs_norm.eps))
    actor.obs_norm.clip = clip
    actor.eval()
    ids = layout.fighters[f]
    if "ctrl_low" in init and not np.allclose(init["ctrl_low"], ids.ctrl_low, atol=1e-6):
        raise SystemExit(f"{path}: its ctrl range is not the arena's")
    return ex.StateToCtrl(spec, actor, ids.ctrl_low, ids.ctrl_high).eval(), meta, f


def _fixture_diff(fixture: Path, fighter: str, session) -> float:
    """Largest |ctrl| difference of session against a parity/states.txt's rows of fighter."""
    sizes = [(1, names.NQ_BOXER), (1, names.NV_BOXER), (1, len(names.BODIES), 3)] * 2
    worst = 0.0
    for line in fixture.read_text().splitlines()[1:]:
        word = line.split()
        if not word or word[0] != fighter:
            continue
        values, state, at = np.array(word[1:], dtype=np.float32), [], 0
        for shape in sizes:
            n = int(np.prod(shape))
            state.append(values[at : at + n].reshape(shape))
            at += n
        worst = max(worst, float(np.abs(ex.run_ort(session, tuple(state))[0] - values[at:]).max()))
    return worst


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("models", type=Path, nargs="+")
    ap.add_argument("--fixtures", action="store_true", help="rewrite parity/ beside a red.onnx + blue.onnx pair")
    ap.add_argument("--states", type=int, default=64)
    args = ap.parse_args(argv)
    mj = mujoco.MjModel.from_xml_path(str(ARENA))
    layout = ArenaLayout.from_model(mj, names)
    payload = {"arena_sha256": "", "raw_layout": {}, "fighters": list(names.FIGHTERS)}
    xl = ex.ArenaLayout(mj, [f.qpos_idx for f in layout.fighters], [f.qvel_idx for f in layout.fighters],
                        [f.body_ids for f in layout.fighters], [f.actuator_ids for f in layout.fighters])  # fmt: skip
    states = ex.dataset_states(xl, args.states, 0)
    data = mujoco.MjData(mj)
    staged: list[tuple[Path, Path]] = []
    policies, sessions = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for path in args.models:
            module, meta, f = rebuilt(path, layout)
            if payload["arena_sha256"] and meta["aip/arena_sha256"] != payload["arena_sha256"]:
                raise SystemExit("the models were exported for different arenas")
            payload.update(arena_sha256=meta["aip/arena_sha256"], policy_hz=meta["aip/policy_hz"],
                           substeps=round(1.0 / (float(meta["aip/sim_dt_s"]) * float(meta["aip/policy_hz"]))))  # fmt: skip
            new = Path(tmp) / f"{path.stem}_{f}.onnx"
            ex.export_graph(module, ex.example_inputs({"feature_spec": layout.spec.to_dict()}), ex.INPUTS, ["ctrl"], new, meta)
            old_s, new_s = ex.ort_session(path), ex.ort_session(new)
            worst = 0.0
            for qv in states:
                data.qpos[:], data.qvel[:] = qv[: mj.nq], qv[mj.nq:]
                mujoco.mj_kinematics(mj, data)
                state = ex.gather(xl, data, f) + ex.gather(xl, data, 1 - f)
                worst = max(worst, float(np.abs(ex.run_ort(old_s, state) - ex.run_ort(new_s, state)).max()))
            fixture = path.parent / "parity" / "states.txt"
            where = f"{len(states)} states"
            if fixture.exists():  # the old graph's own answers, as the runtime's tests replay them
                worst = max(worst, _fixture_diff(fixture, meta["aip/fighter"], new_s))
                where += f" and {fixture}'s"
            old_us, new_us = ex.batch1_latency_us([(old_s, dict(zip(ex.INPUTS, state))), (new_s, dict(zip(ex.INPUTS, state)))])
            nodes = (len(onnx.load(str(path)).graph.node), len(onnx.load(str(new)).graph.node))
            print(f"{path}: {meta['aip/fighter']}, max |ctrl new - old| = {worst:.2e} rad on {where}, "
                  f"{nodes[0]} -> {nodes[1]} nodes, {old_us:.1f} -> {new_us:.1f} us at batch 1")  # fmt: skip
            if worst > 1e-5:
                raise SystemExit(f"{path}: the rebuilt graph differs from the old one by {worst:.2e}: nothing written")
            staged.append((new, path))
            policies.append(ex.FighterPolicy(meta["aip/fighter"], module, f))
            sessions.append(new_s)
        fixture_dir = None
        if args.fixtures:
            folders = {p.parent for p in args.models}
            if len(folders) != 1 or sorted(p.name for p in policies) != sorted(names.FIGHTERS):
                raise SystemExit("--fixtures needs the pair red.onnx and blue.onnx of one folder")
            fixture_dir = folders.pop()
            order = sorted(range(len(policies)), key=lambda i: policies[i].index)
            ex.write_fixtures(Path(tmp), xl, payload, [policies[i] for i in order], [sessions[i] for i in order],
                              states[:16])  # fmt: skip
        for new, path in staged:
            shutil.copyfile(new, path)
            print(f"replaced {path}")
        if fixture_dir is not None:
            for name in ("states.txt", "rollout.txt"):
                shutil.copyfile(Path(tmp) / "parity" / name, fixture_dir / "parity" / name)
                print(f"replaced {fixture_dir / 'parity' / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
