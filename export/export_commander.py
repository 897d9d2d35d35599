"""Export the policies of commanded fighters (env.fighter_drive = "commanded",
aip.commanded_fighters) to ONNX, then check them.

    python export/export_onnx.py runs/<commanded run>/checkpoint.pt -o DIR    (dispatches here)

Writes, for every fighter of the run:

    DIR/<fighter>_commander.onnx       raw state of the fighter and its opponent in (a fighter
                                       policy's six inputs), the K logits of its actions out
    DIR/parity/commander_states.txt    states with the logits ONNX Runtime gave

The graph is the commander's observation, normaliser and MLP (aip.networks.CommandActor) with
the normaliser as in a fighter policy's graph (export_onnx.NormalisedActor). Its output is
`logits` [1, K] only: action 0 issues no new command, action k the clip-player command
`aip/commands` word k; the runtime takes the argmax (the trainer's deterministic action: the
first of equal maxima, as torch.argmax) or samples the softmax with its own seed. Metadata
`aip/kind` = `commander`, `aip/commands`, `aip/decision_steps`, `aip/commit_moves` ("1": it
decides only while its clip player plays the looping guard), the tracker and clip library it
was trained with (paths, repository-relative where inside it, and SHA-256).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import torch
from torch import nn

import export_onnx as ex
from aip import features as feat
from aip import names
from aip.features import FeatureSpec, RawState
from aip.networks import CommandActor

KEEP_WORD = "keep"  # aip/commands word 0: the action that issues no new command
OUTPUTS = ("logits",)
REPO = Path(__file__).resolve().parents[1]


def repo_path(path: str) -> str:
    """path relative to the repository when inside it (what another checkout finds), else as given."""
    p = Path(path).resolve()
    return p.relative_to(REPO).as_posix() if p.is_relative_to(REPO) else str(p)


class StateToLogits(nn.Module):
    """Raw state of a fighter and its opponent -> logits (batch, K) of its commands: the
    commander's `actor(observation(me, opp))` with the normaliser folded into the features."""

    def __init__(self, spec: FeatureSpec, actor: CommandActor):
        super().__init__()
        self.spec = spec
        self.actor = actor
        self.policy = ex.NormalisedActor(feat.observation_program(spec), actor)

    def forward(self, self_qpos, self_qvel, self_xpos, opp_qpos, opp_qvel, opp_xpos):
        raw = feat.raw_vector(RawState(self_qpos, self_qvel, self_xpos), RawState(opp_qpos, opp_qvel, opp_xpos))
        return self.policy(raw)

    def reference(self, self_qpos, self_qvel, self_xpos, opp_qpos, opp_qvel, opp_xpos):
        """The commander as training runs it: features, then the actor (normaliser, MLP)."""
        me = RawState(self_qpos, self_qvel, self_xpos)
        opp = RawState(opp_qpos, opp_qvel, opp_xpos)
        return self.actor(feat.observation(self.spec, me, opp))


def build(payload: dict) -> list[ex.FighterPolicy]:
    s = payload["feature_spec"]
    spec = FeatureSpec(num_joints=s["num_joints"], num_bodies=s["num_bodies"], key_body_ids=tuple(s["key_body_ids"]))
    out = []
    for i, name in enumerate(payload["fighters"]):
        actor = CommandActor(payload["obs_size"], payload["act_size"], list(payload["actor_hidden"]))
        actor.load_state_dict(payload["actors"][i])
        actor.eval()
        out.append(ex.FighterPolicy(name, StateToLogits(spec, actor), i))
    return out


def tracker_provenance(path: str) -> dict[str, str]:
    """Run id and iteration of the tracker file the commander trained with (what its ONNX export
    carries as aip/run_id, aip/iteration), or nothing when the file is not at hand."""
    try:
        t = torch.load(path, map_location="cpu", weights_only=False)
    except (OSError, RuntimeError):
        return {}
    t = t.get("policy", t) if isinstance(t, dict) else {}
    if "run_id" not in t:
        return {}
    return {"aip/tracker_run_id": str(t["run_id"]), "aip/tracker_iteration": str(t["iteration"])}


def metadata(payload: dict, fighter: str) -> dict[str, str]:
    m = payload["action_mapping"]
    if m.get("keep_index", 0) != 0 or payload["act_size"] != 1 + len(m["commands"]):
        raise ex.ExportError(f"commanded payload: keep_index {m.get('keep_index')} and act_size {payload['act_size']} "
                             f"for {len(m['commands'])} commands; expected keep_index 0 and 1 + commands")
    if KEEP_WORD in m["commands"]:
        raise ex.ExportError(f"commanded payload: a clip command is named {KEEP_WORD!r}, the word of action 0")
    # a commander writes no ctrl; its arena's actuators are listed as every model's are
    meta = ex.metadata({**payload, "action_mapping": {**m, "actuators": list(names.ACTUATORS)}}, fighter)
    meta.update({
        "aip/kind": "commander",
        "aip/commands": " ".join([KEEP_WORD, *m["commands"]]),
        "aip/decision_steps": str(int(m["decision_steps"])),
        # payloads of runs before the rule decided at every decision step
        "aip/commit_moves": "1" if m.get("commit_moves", False) else "0",
        "aip/tracker": repo_path(m["tracker"]),
        "aip/tracker_sha256": str(m["tracker_sha256"]),
        **tracker_provenance(m["tracker"]),
        "aip/clips": repo_path(m["clips"]),
        "aip/clips_sha256": str(m["clips_sha256"]),
        "aip/outputs": " ".join(OUTPUTS),
    })
    return meta


def run_ort(session, state: tuple) -> np.ndarray:
    return session.run(["logits"], dict(zip(ex.INPUTS, state)))[0]


def export(payload: dict, out: Path, arena: Path | None, n_states: int, synthetic: bool) -> dict:
    from aip.character import ASSET_DIR

    policies = build(payload)
    layout = ex.arena_layout(arena or Path(ASSET_DIR) / "arena.xml", payload)
    paths = []
    for p in policies:
        path = out / f"{p.name}_commander.onnx"
        ex.export_graph(p.module, ex.example_inputs(payload), ex.INPUTS, OUTPUTS, path, metadata(payload, p.name))
        paths.append(path)
    sessions = [ex.ort_session(path) for path in paths]

    # torch against ONNX Runtime, the folded graph against training's composition, their argmax
    states = ex.synthetic_states(layout, n_states, 0) if synthetic else ex.dataset_states(layout, n_states, 0)
    m = layout.model
    d = mujoco.MjData(m)
    worst = lean = scale = 0.0
    argmax_same = total = 0
    K = int(payload["act_size"])
    lines = [f"aip-commander-parity 1 {len(states)} {len(policies)} {K}"]
    for qv in states:
        d.qpos[:], d.qvel[:] = qv[: m.nq], qv[m.nq:]
        mujoco.mj_kinematics(m, d)
        for p, sess in zip(policies, sessions):
            state = ex.gather(layout, d, p.index) + ex.gather(layout, d, 1 - p.index)
            logits = run_ort(sess, state)
            with torch.no_grad():
                want = p.module(*(torch.from_numpy(a) for a in state)).numpy()
                training = p.module.reference(*(torch.from_numpy(a) for a in state)).numpy()
            worst = max(worst, float(np.abs(want - logits).max()))
            scale = max(scale, float(np.abs(want).max()))
            lean = max(lean, float(np.abs(want - training).max()))
            argmax_same += int(np.argmax(logits) == np.argmax(training))
            total += 1
            lines.append(p.name + " " + " ".join(f"{v:.9g}" for a in (*state, logits) for v in a.ravel()))
    parity = out / "parity"
    parity.mkdir(parents=True, exist_ok=True)
    (parity / "commander_states.txt").write_text("\n".join(lines) + "\n")

    # batch-1 latency of the graph against its bare MLP
    mlp_path = parity / "bare_mlp.onnx"
    ex.export_graph(policies[0].module.actor.net, (torch.zeros(1, payload["obs_size"]),), ["obs"], ["logits"], mlp_path, {})
    d.qpos[:], d.qvel[:] = states[0][: m.nq], states[0][m.nq:]
    mujoco.mj_kinematics(m, d)
    graph_us, mlp_us = ex.batch1_latency_us([
        (sessions[0], dict(zip(ex.INPUTS, ex.gather(layout, d, 0) + ex.gather(layout, d, 1)))),
        (ex.ort_session(mlp_path), {"obs": np.zeros((1, payload["obs_size"]), np.float32)})])
    mlp_path.unlink()
    return {
        "models": " ".join(str(p) for p in paths),
        "kind": "commander",
        "states": f"{len(states)} ({'synthetic' if synthetic else 'interaction set'})",
        "torch_vs_onnxruntime_max_abs_diff": f"{worst:.3e}",
        "graph_vs_training_policy_max_abs_diff": f"{lean:.3e}",
        "argmax_same_as_training": f"{argmax_same}/{total}",
        "logit_scale": f"{scale:.3g}",
        # float32 rounds logits relative to their size: 1e-5 of the largest (at least 1e-5)
        "parity_ok": worst <= 1e-5 * max(1.0, scale) and lean <= 1e-4 * max(1.0, scale) and argmax_same == total,
        "graph_batch1_us": f"{graph_us:.1f}",
        "bare_mlp_batch1_us": f"{mlp_us:.1f}",
        "graph_over_mlp": f"{graph_us / mlp_us:.2f}",
        "fixtures": str(parity),
    }
