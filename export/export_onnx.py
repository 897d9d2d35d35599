#!/usr/bin/env python3
"""Export trained fighter policies (or a tracker, export_tracker.py) to ONNX for the Godot
runtime, then check them.

    python export/export_onnx.py runs/<run>/checkpoint.pt [-o DIR]     (default DIR: runs/<run>/export)

Writes, for every fighter of the run:

    DIR/<fighter>.onnx      raw MuJoCo state in, actuator targets out (see docs/policy_format.md)
and
    DIR/parity/states.txt   raw states (from the interaction set) with the ctrl each policy gave
    DIR/parity/rollout.txt  a 2 s closed-loop bout from the stand keyframe: body positions per
                            policy step, both fighters driven by the exported models

The graph holds the trainer's own feature function (aip.features.observation), the observation
normaliser, the actor's mean and aip.features.action_to_ctrl: the runtime gathers arrays and
writes ctrl, nothing else. After writing, the command compares torch with ONNX Runtime on the
dataset states (goal: largest difference <= 1e-5) and the graph's folded form with the policy as
training runs it (<= 1e-4), times the graph against the bare MLP at batch 1 (goal: <= 1.5x), and
prints all three; it exits 1 when parity fails (latency is only a figure), 2 on a mistake in its
input (a missing or truncated checkpoint, another arena).

Every file is written to a temporary folder beside DIR first and moved into DIR only when parity
holds; each file it replaces is printed. Files tracked by git (the demo's shipped policies) are
replaced only with --replace: `make ship` replaces them together with the README.md and
evaluation.json that describe them (export/ship.py).
"""

from __future__ import annotations

import argparse
import hashlib
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import onnx
import onnxruntime as ort
import torch
from torch import nn
from torch.nn import functional as F

from aip import cli
from aip import features as feat
from aip.features import FeatureSpec, RawState
from aip.networks import Actor
from aip.runlog import CheckpointError, load_checkpoint

FORMAT_VERSION = "1"  # must match kPolicyFormatVersion in godot_plugin/src/core/policy.h
INPUTS = ("self_qpos", "self_qvel", "self_xpos", "opp_qpos", "opp_qvel", "opp_xpos")
OPSET = 17
IR_VERSION = 9
ROLLOUT_S = 2.0
LATENCY_GOAL = 1.5  # the whole graph against the bare MLP at batch 1 (a figure, not a check)


class ExportError(Exception):
    pass


# ---------------------------------------------------------------------------------------------
# The exported graph
# ---------------------------------------------------------------------------------------------


class StateToCtrl(nn.Module):
    """Raw state of a fighter and its opponent -> ctrl of the fighter's actuators (batch first).

    The training's policy, `action_to_ctrl(actor(observation(me, opp)))`, in fewer operations:
    the observation as aip.features.observation_program computes it (sums of products, a few
    large operations), the actor behind it (NormalisedActor), and action_to_ctrl as one
    per-entry affine map after the clip. `reference` is the plain composition; the exporter
    holds the two equal."""

    def __init__(self, spec: FeatureSpec, actor: Actor, ctrl_low: np.ndarray, ctrl_high: np.ndarray):
        super().__init__()
        self.spec = spec
        self.actor = actor
        low = torch.as_tensor(ctrl_low, dtype=torch.float64)
        high = torch.as_tensor(ctrl_high, dtype=torch.float64)
        self.register_buffer("ctrl_low", low.float())
        self.register_buffer("ctrl_high", high.float())
        self.policy = NormalisedActor(feat.observation_program(spec), actor)
        half = 0.5 * (high - low)  # ctrl = low + half (a + 1)
        self.register_buffer("ctrl_half", half.float())
        self.register_buffer("ctrl_mid", (low + half).float())

    def forward(self, self_qpos, self_qvel, self_xpos, opp_qpos, opp_qvel, opp_xpos):
        raw = feat.raw_vector(RawState(self_qpos, self_qvel, self_xpos), RawState(opp_qpos, opp_qvel, opp_xpos))
        action = torch.clamp(self.policy(raw), -1.0, 1.0)
        return affine(action, self.ctrl_half, self.ctrl_mid)

    def reference(self, self_qpos, self_qvel, self_xpos, opp_qpos, opp_qvel, opp_xpos):
        """The policy as training runs it: features, actor (normaliser, MLP), action_to_ctrl."""
        me = RawState(self_qpos, self_qvel, self_xpos)
        opp = RawState(opp_qpos, opp_qvel, opp_xpos)
        obs = feat.observation(self.spec, me, opp)
        return feat.action_to_ctrl(self.actor(obs), self.ctrl_low, self.ctrl_high)


class NormalisedActor(nn.Module):
    """A feature program's output -> the actor's output: the actor's observation normaliser as
    one per-entry operation (ONNX BatchNormalization, whose formula (x - mean) / sqrt(var + eps)
    is the normaliser's own), its clip and the actor's layers. Fighter policies, commanders (export_commander.py) and the tracker
    (export_tracker.py) share it."""

    def __init__(self, program: nn.Module, actor: nn.Module):
        super().__init__()
        norm = actor.obs_norm
        self.program = program
        self.register_buffer("obs_mean", norm.mean.float())
        self.register_buffer("obs_var", norm.var.float())
        self.obs_eps, self.obs_clip = float(norm.eps), float(norm.clip)
        layers = [_copy_linear(layer) if isinstance(layer, nn.Linear) else layer for layer in actor.net]
        self.net = nn.Sequential(*layers)

    def forward(self, raw: torch.Tensor) -> torch.Tensor:
        obs = F.batch_norm(self.program(raw), self.obs_mean, self.obs_var, training=False, eps=self.obs_eps)
        return self.net(torch.clamp(obs, -self.obs_clip, self.obs_clip))


def affine(x: torch.Tensor, scale: torch.Tensor, shift: torch.Tensor) -> torch.Tensor:
    """x * scale + shift per entry of the last axis, as one operation (BatchNormalization with
    mean 0, variance 1 and no epsilon)."""
    ones = torch.ones_like(scale)
    return F.batch_norm(x, torch.zeros_like(scale), ones, scale, shift, training=False, eps=0.0)


def _copy_linear(layer: nn.Linear) -> nn.Linear:
    out = nn.Linear(layer.in_features, layer.out_features)
    out.load_state_dict(layer.state_dict())
    return out


@dataclass
class FighterPolicy:
    name: str
    module: StateToCtrl
    index: int


POLICY_KINDS = {"aip.policy/1": "fighter", "aip.tracker/1": "tracker"}
# env.fighter_drive of an AIP policy: PD targets (fighter policies) or clip-player commands (commanders)
DRIVES = ("policy", "commanded")


def load_payload(checkpoint: Path, kinds=tuple(POLICY_KINDS)) -> dict:
    """The exporter's payload of a checkpoint (or policy file) whose format is one of kinds."""
    try:
        state = load_checkpoint(checkpoint)
    except CheckpointError as e:
        raise ExportError(str(e)) from None
    payload = state.get("policy", state)
    if not isinstance(payload, dict) or payload.get("format") not in kinds:
        raise ExportError(f"{checkpoint}: not an AIP checkpoint (no 'policy' payload of format "
                          f"{' or '.join(kinds)})")
    if payload.get("drive", "policy") not in DRIVES:
        raise ExportError(f"{checkpoint}: a policy of env.fighter_drive = {payload['drive']!r}; "
                          f"exported are {', '.join(repr(d) for d in DRIVES)}")
    return payload


def build_policies(payload: dict) -> list[FighterPolicy]:
    s = payload["feature_spec"]
    spec = FeatureSpec(num_joints=s["num_joints"], num_bodies=s["num_bodies"], key_body_ids=tuple(s["key_body_ids"]))
    out = []
    for i, name in enumerate(payload["fighters"]):
        actor = Actor(payload["obs_size"], payload["act_size"], list(payload["actor_hidden"]), action_std=1.0)
        actor.load_state_dict(payload["actors"][i])
        actor.eval()
        mapping = payload["action_mapping"]
        module = StateToCtrl(spec, actor, np.array(mapping["ctrl_low"][name]), np.array(mapping["ctrl_high"][name]))
        module.eval()
        out.append(FighterPolicy(name, module, i))
    return out


def metadata(payload: dict, fighter: str) -> dict[str, str]:
    spec = payload["feature_spec"]
    return {
        "aip/format_version": FORMAT_VERSION,
        "aip/kind": "fighter",
        "aip/arena_sha256": payload["arena_sha256"],
        "aip/fighter": fighter,
        "aip/bodies": " ".join(payload["bodies"]),
        "aip/joints": " ".join(payload["joints"]),
        "aip/actuators": " ".join(payload["action_mapping"]["actuators"]),
        "aip/sim_dt_s": repr(float(payload["sim_dt_s"])),
        "aip/policy_hz": repr(float(payload["policy_hz"])),
        "aip/run_id": str(payload["run_id"]),
        "aip/config_hash": str(payload["config_hash"]),
        "aip/iteration": str(payload["iteration"]),
        "aip/env_steps": str(payload["env_steps"]),
        "aip/reward_form": str(payload.get("reward_form", "")),
        "aip/key_body_ids": " ".join(str(k) for k in spec["key_body_ids"]),
        "aip/inputs": " ".join(INPUTS),
        "aip/outputs": "ctrl",
    }


def example_inputs(payload: dict) -> tuple[torch.Tensor, ...]:
    s = payload["feature_spec"]
    nq, nv, nb = 7 + s["num_joints"], 6 + s["num_joints"], s["num_bodies"]
    q = torch.zeros(1, nq)
    q[:, 3] = 1.0
    return (q, torch.zeros(1, nv), torch.zeros(1, nb, 3), q.clone(), torch.zeros(1, nv), torch.zeros(1, nb, 3))


def export_graph(module: nn.Module, inputs: tuple, input_names, output_names, path: Path, meta: dict[str, str]) -> None:
    """torch -> ONNX (opset 17, IR 9, weights inside the file), metadata attached, checked."""
    with torch.no_grad():
        torch.onnx.export(module, inputs, str(path), input_names=list(input_names), output_names=list(output_names),
                          opset_version=OPSET, dynamo=False, do_constant_folding=True)
    model = onnx.load(str(path))
    model.ir_version = IR_VERSION
    del model.metadata_props[:]
    for k, v in meta.items():
        model.metadata_props.append(onnx.StringStringEntryProto(key=k, value=v))
    onnx.checker.check_model(model)
    onnx.save(model, str(path))


# ---------------------------------------------------------------------------------------------
# The arena, states and parity fixtures
# ---------------------------------------------------------------------------------------------


@dataclass
class ArenaLayout:
    model: mujoco.MjModel
    qpos_idx: list[np.ndarray]
    qvel_idx: list[np.ndarray]
    body_ids: list[np.ndarray]
    act_ids: list[np.ndarray]


def arena_layout(arena_path: Path, payload: dict) -> ArenaLayout:
    digest = hashlib.sha256(arena_path.read_bytes()).hexdigest()
    if digest != payload["arena_sha256"]:
        raise ExportError(f"{arena_path} (sha256 {digest[:12]}) is not the arena the run trained on "
                          f"({payload['arena_sha256'][:12]})")
    model = mujoco.MjModel.from_xml_path(str(arena_path))
    raw = payload["raw_layout"]
    f = payload["fighters"]
    return ArenaLayout(model, [np.array(raw[n]["qpos_idx"]) for n in f], [np.array(raw[n]["qvel_idx"]) for n in f],
                       [np.array(raw[n]["body_ids"]) for n in f], [np.array(raw[n]["actuator_ids"]) for n in f])


def gather(layout: ArenaLayout, data: mujoco.MjData, f: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return (data.qpos[layout.qpos_idx[f]].astype(np.float32)[None],
            data.qvel[layout.qvel_idx[f]].astype(np.float32)[None],
            data.xpos[layout.body_ids[f]].astype(np.float32)[None])


def dataset_states(layout: ArenaLayout, count: int, seed: int) -> list[np.ndarray]:
    """Arena qpos/qvel pairs from the interaction set (both fighters from one frame)."""
    from aip.motion.dataset import load_pair_set

    try:
        pairs = load_pair_set()
    except (FileNotFoundError, OSError, KeyError) as e:
        raise ExportError(f"the interaction set is not built ({e}); run `make data` first") from e
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        pair, _w = pairs[rng.integers(len(pairs))]
        t = rng.integers(pair.actors[0].qpos.shape[0])
        qpos = np.zeros(layout.model.nq)
        qvel = np.zeros(layout.model.nv)
        for f, actor in enumerate(pair.actors):
            qpos[layout.qpos_idx[f]] = actor.qpos[t]
            qvel[layout.qvel_idx[f]] = actor.qvel()[t]
        out.append(np.concatenate([qpos, qvel]))
    return out


def run_ort(session: ort.InferenceSession, state: tuple) -> np.ndarray:
    return session.run(["ctrl"], dict(zip(INPUTS, state)))[0]


def write_fixtures(out: Path, layout: ArenaLayout, payload: dict, policies: list[FighterPolicy], sessions,
                   states: list[np.ndarray]) -> None:
    """parity/states.txt and parity/rollout.txt, read by the C++ and Godot parity tests."""
    parity = out / "parity"
    parity.mkdir(parents=True, exist_ok=True)
    m = layout.model
    d = mujoco.MjData(m)
    lines = [f"aip-parity-states 1 {len(states)} {len(policies)}"]
    for qv in states:
        d.qpos[:] = qv[: m.nq]
        d.qvel[:] = qv[m.nq:]
        mujoco.mj_kinematics(m, d)
        for p, sess in zip(policies, sessions):
            me, opp = gather(layout, d, p.index), gather(layout, d, 1 - p.index)
            ctrl = run_ort(sess, me + opp)
            lines.append(p.name + " " + " ".join(f"{v:.9g}" for a in (*me, *opp, ctrl) for v in a.ravel()))
    (parity / "states.txt").write_text("\n".join(lines) + "\n")

    # Closed loop from the stand keyframe, both fighters on ONNX Runtime as the game runs them:
    # gather, act, hold ctrl for `substeps` physics steps, record every body position.
    substeps = int(payload["substeps"])
    steps = round(ROLLOUT_S * float(payload["policy_hz"]))
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "stand")
    mujoco.mj_resetDataKeyframe(m, d, max(key, 0))
    mujoco.mj_forward(m, d)
    lines = [f"aip-parity-rollout 1 {steps} {substeps} {m.nbody}"]
    for _ in range(steps):
        ctrls = [run_ort(sess, gather(layout, d, p.index) + gather(layout, d, 1 - p.index))
                 for p, sess in zip(policies, sessions)]
        for p, ctrl in zip(policies, ctrls):
            d.ctrl[layout.act_ids[p.index]] = ctrl.ravel()
        for _ in range(substeps):
            mujoco.mj_step(m, d)
        mujoco.mj_kinematics(m, d)
        lines.append(" ".join(f"{v:.17g}" for v in d.xpos.ravel()))
    (parity / "rollout.txt").write_text("\n".join(lines) + "\n")


def synthetic_states(layout: ArenaLayout, count: int, seed: int) -> list[np.ndarray]:
    """States near the stand keyframe with random joint offsets and velocities (for runs whose
    datasets are not at hand, e.g. tests)."""
    m = layout.model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(seed)
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "stand")
    out = []
    for _ in range(count):
        mujoco.mj_resetDataKeyframe(m, d, max(key, 0))
        for f in range(len(layout.qpos_idx)):
            d.qpos[layout.qpos_idx[f][7:]] += rng.normal(0, 0.2, len(layout.qpos_idx[f]) - 7)
            d.qvel[layout.qvel_idx[f]] = rng.normal(0, 0.5, len(layout.qvel_idx[f]))
        out.append(np.concatenate([d.qpos.copy(), d.qvel.copy()]))
    return out


def ort_session(path: Path) -> ort.InferenceSession:
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    opts.inter_op_num_threads = 1
    return ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])


def batch1_latency_us(runs: list[tuple[ort.InferenceSession, dict]], bound: bool = False, rounds: int = 20,
                      calls: int = 50) -> list[float]:
    """Microseconds per call at batch 1 of each (session, feed): the fastest of `rounds` rounds of
    `calls` calls, the sessions alternated round by round so that a load on the machine (two
    cores shared with training) weighs on all alike. bound: inputs and output bound once to ONNX
    Runtime values and reused, as the C++ runtime calls it (onnx_model.cpp); else session.run
    with numpy arrays (what Python pays per input besides)."""
    def caller(session: ort.InferenceSession, feed: dict):
        if not bound:
            return lambda: session.run(None, feed)
        binding = session.io_binding()
        for name, value in feed.items():
            binding.bind_ortvalue_input(name, ort.OrtValue.ortvalue_from_numpy(value))
        out = session.get_outputs()[0]
        shape = [d if isinstance(d, int) else 1 for d in out.shape]
        binding.bind_ortvalue_output(out.name, ort.OrtValue.ortvalue_from_numpy(np.zeros(shape, np.float32)))
        return lambda: session.run_with_iobinding(binding)

    calls_of = [caller(s, f) for s, f in runs]
    for call in calls_of:
        for _ in range(50):
            call()
    best = [float("inf")] * len(runs)
    for _ in range(rounds):
        for i, call in enumerate(calls_of):
            t0 = time.perf_counter()
            for _ in range(calls):
                call()
            best[i] = min(best[i], (time.perf_counter() - t0) / calls * 1e6)
    return best


def default_out(checkpoint: Path) -> Path:
    """Where an export goes without -o: the run's own folder, runs/<run>/export/."""
    return Path(checkpoint).parent / "export"


def tracked_by_git(paths: list[Path]) -> list[Path]:
    """The paths among `paths` that git tracks (none when git or the repository is absent)."""
    tracked = []
    for path in paths:
        try:
            proc = subprocess.run(["git", "-C", str(path.parent), "ls-files", "--error-unmatch", path.name],
                                  capture_output=True, timeout=30)
        except (OSError, subprocess.SubprocessError):
            return []
        if proc.returncode == 0:
            tracked.append(path)
    return tracked


def install(staging: Path, out: Path, replace_tracked: bool) -> list[str]:
    """Move every file of `staging` into `out` (same relative paths); one line per file replaced.
    Refuses (ExportError, nothing moved) to replace a git-tracked file without replace_tracked."""
    files = sorted(p.relative_to(staging) for p in staging.rglob("*") if p.is_file())
    existing = [out / f for f in files if (out / f).exists()]
    tracked = set(tracked_by_git(existing))
    if tracked and not replace_tracked:
        raise ExportError(
            f"{out} holds files tracked by git ({', '.join(str(p.relative_to(out)) for p in sorted(tracked))}): "
            f"nothing written; `make ship CHECKPOINT=...` replaces the shipped policies with their README.md "
            f"and evaluation.json, or pass --replace, or export elsewhere with -o"
        )
    lines = []
    for f in files:
        target = out / f
        target.parent.mkdir(parents=True, exist_ok=True)
        if target.exists():
            lines.append(f"replaced {target}" + (" (tracked by git)" if target in tracked else ""))
        (staging / f).replace(target)
    return lines


def export(checkpoint: Path, out: Path, arena: Path | None, n_states: int, synthetic: bool,
           replace_tracked: bool = False) -> dict:
    """Export into a temporary folder beside `out`, check, then move the files into `out` (only
    if parity holds; else they stay in `<out>.parity-failed/`). The report's `replaced` lists
    the files it replaced."""
    payload = load_payload(checkpoint)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}-", dir=out.parent))
    try:
        if POLICY_KINDS[payload["format"]] == "tracker":
            import export_tracker

            report = export_tracker.export(checkpoint, staging, arena, n_states)
        elif payload.get("drive") == "commanded":
            import export_commander

            report = export_commander.export(payload, staging, arena, n_states, synthetic)
        else:
            report = _export_fighters(payload, staging, arena, n_states, synthetic)
        report = {k: str(v).replace(str(staging), str(out)) if isinstance(v, str) else v
                  for k, v in report.items()}
        if not report["parity_ok"]:
            failed = out.with_name(out.name + ".parity-failed")
            shutil.rmtree(failed, ignore_errors=True)
            staging.rename(failed)
            report["models"] = f"not installed into {out}: parity failed; the models are in {failed}"
            report["replaced"] = []
            return report
        report["replaced"] = install(staging, out, replace_tracked)
        return report
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _export_fighters(payload: dict, out: Path, arena: Path | None, n_states: int, synthetic: bool) -> dict:
    from aip.character import ASSET_DIR

    policies = build_policies(payload)
    layout = arena_layout(arena or Path(ASSET_DIR) / "arena.xml", payload)
    # 1. One graph per fighter.
    paths = []
    for p in policies:
        path = out / f"{p.name}.onnx"
        export_graph(p.module, example_inputs(payload), INPUTS, ["ctrl"], path, metadata(payload, p.name))
        paths.append(path)
    sessions = [ort_session(path) for path in paths]

    # 2. torch against ONNX Runtime on dataset states.
    states = synthetic_states(layout, n_states, 0) if synthetic else dataset_states(layout, n_states, 0)
    m = layout.model
    d = mujoco.MjData(m)
    worst = lean = 0.0
    for qv in states:
        d.qpos[:] = qv[: m.nq]
        d.qvel[:] = qv[m.nq:]
        mujoco.mj_kinematics(m, d)
        for p, sess in zip(policies, sessions):
            state = gather(layout, d, p.index) + gather(layout, d, 1 - p.index)
            with torch.no_grad():
                ref = p.module(*(torch.from_numpy(a) for a in state)).numpy()
                training = p.module.reference(*(torch.from_numpy(a) for a in state)).numpy()
            worst = max(worst, float(np.abs(ref - run_ort(sess, state)).max()))
            lean = max(lean, float(np.abs(ref - training).max()))

    # 3. Batch-1 latency of the whole graph against the bare MLP of the same actor.
    p0 = policies[0]
    mlp_path = out / "parity" / "bare_mlp.onnx"
    mlp_path.parent.mkdir(parents=True, exist_ok=True)
    export_graph(p0.module.actor.net, (torch.zeros(1, payload["obs_size"]),), ["obs"], ["action"], mlp_path, {})
    d.qpos[:] = states[0][: m.nq]
    d.qvel[:] = states[0][m.nq:]
    mujoco.mj_kinematics(m, d)
    feed = dict(zip(INPUTS, gather(layout, d, 0) + gather(layout, d, 1)))
    mlp, mlp_feed = ort_session(mlp_path), {"obs": np.zeros((1, payload["obs_size"]), np.float32)}
    graph_us, mlp_us = batch1_latency_us([(sessions[0], feed), (mlp, mlp_feed)])
    bound_us = batch1_latency_us([(sessions[0], feed), (mlp, mlp_feed)], bound=True)
    mlp_path.unlink()

    # 4. Fixtures for the C++ and Godot parity tests.
    write_fixtures(out, layout, payload, policies, sessions, states[: min(16, len(states))])

    ratio = graph_us / mlp_us
    return {
        "models": " ".join(str(p) for p in paths),
        "states": f"{len(states)} ({'synthetic' if synthetic else 'interaction set'})",
        "torch_vs_onnxruntime_max_abs_diff": f"{worst:.3e}",
        "graph_vs_training_policy_max_abs_diff": f"{lean:.3e}",
        "parity_ok": worst <= 1e-5 and lean <= 1e-4,
        "graph_batch1_us": f"{graph_us:.1f}",
        "bare_mlp_batch1_us": f"{mlp_us:.1f}",
        "graph_over_mlp": f"{ratio:.2f}",
        "graph_over_mlp_bound": f"{bound_us[0] / bound_us[1]:.2f}",
        "latency_ok": ratio <= LATENCY_GOAL,
        "fixtures": str(out / "parity"),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint", type=Path, help="runs/<run>/checkpoint.pt, policy.pt or policy_<iter>.pt")
    ap.add_argument("-o", "--out", type=Path, default=None,
                    help="output folder (default: export/ in the checkpoint's run folder)")
    ap.add_argument("--arena", type=Path, default=None, help="arena MJCF (default: the trainer's assets/arena.xml)")
    ap.add_argument("--states", type=int, default=64, help="dataset states for the parity check")
    ap.add_argument("--synthetic-states", action="store_true",
                    help="use states from a short passive rollout instead of the interaction set")
    ap.add_argument("--replace", action="store_true",
                    help="allow replacing files tracked by git (make ship does, with their README and evaluation)")
    ap.add_argument("--debug", action="store_true", help="show the traceback of an error")
    args = ap.parse_args(argv)
    if args.states < 1:
        ap.error(f"--states {args.states}: must be >= 1")
    out = args.out or default_out(args.checkpoint)
    report = export(args.checkpoint, out, args.arena, args.states, args.synthetic_states, args.replace)
    for line in report.pop("replaced"):
        print(line)
    for k, v in report.items():
        print(f"{k}: {v}")
    # latency is a figure to read; only a parity failure makes the export fail
    return 0 if report["parity_ok"] else 1


if __name__ == "__main__":
    sys.exit(cli.run(main, errors=(ExportError,)))
