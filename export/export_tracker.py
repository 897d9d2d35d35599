"""Export a trained tracker (the motor layer, aip.tracker) to ONNX, then check it.

    python export/export_onnx.py runs/<tracker run>/checkpoint.pt -o DIR    (dispatches here)

Writes
    DIR/tracker.onnx                 raw state + reference frames in, actuator targets out
    DIR/parity/tracker_states.txt    states with reference frames and the ctrl ONNX Runtime gave
    DIR/parity/tracker_rollout.txt   2 s closed loop: both boxers tracking the stand keyframe's
                                     pose from it, on ONNX Runtime; body positions per step

The graph is the trainer's `aip.tracker.policy.TrackerPolicy` (tracker_observation, the
observation normaliser, the actor's mean, residual_to_ctrl) in fewer operations (`LeanTracker`:
the observation as aip.tracker.features.tracker_program computes it, the normaliser as one
BatchNormalization); the exporter holds the two equal. Inputs `self_qpos` [1, 35],
`self_qvel` [1, 34], `self_xpos` [1, B, 3] and `ref_qpos` [1, R, 35] (the reference at
`aip/ref_offsets` policy steps ahead, world frame); output `ctrl` [1, A]. Metadata `aip/kind`
= `tracker` (fighter policies say `fighter`); it names no fighter: it drives either.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import torch
from torch import nn

import export_onnx as ex
from aip.feature_program import take
from aip.tracker.features import tracker_program
from aip.tracker.policy import TrackerPolicy, from_payload

INPUTS = ("self_qpos", "self_qvel", "self_xpos", "ref_qpos")


def build(payload: dict) -> TrackerPolicy:
    return from_payload(payload)


class LeanTracker(nn.Module):
    """A TrackerPolicy in fewer operations (the exported graph): raw vector [qpos | qvel | xpos |
    ref_qpos | 1], the observation program, the normalised actor (export_onnx.NormalisedActor)
    with residual_scale_rad folded into its last layer (scale * clip(a, -1, 1) = clip(scale * a,
    -scale, scale)), plus the next reference frame's hinges, clipped to the ctrl range."""

    def __init__(self, tracker: TrackerPolicy):
        super().__init__()
        self.tracker = tracker
        spec, tspec = tracker.spec, tracker.tspec
        self.policy = ex.NormalisedActor(tracker_program(spec, tspec), tracker.actor)
        self.scale = float(tspec.residual_scale_rad)
        with torch.no_grad():
            self.policy.net[-1].weight.mul_(self.scale)
            self.policy.net[-1].bias.mul_(self.scale)
        base = spec.qpos_size + spec.qvel_size + 3 * spec.num_bodies
        hinges = torch.arange(base + 7, base + spec.qpos_size)  # reference frame 0's hinge angles
        self.register_buffer("hinges", hinges)
        self.register_buffer("ctrl_low", tracker.ctrl_low.clone())
        self.register_buffer("ctrl_high", tracker.ctrl_high.clone())

    def forward(self, self_qpos, self_qvel, self_xpos, ref_qpos):
        one = torch.ones(self_qpos.shape[:-1] + (1,), dtype=self_qpos.dtype)
        raw = torch.cat([self_qpos, self_qvel, self_xpos.flatten(-2), ref_qpos.flatten(-2), one], dim=-1)
        target = take(raw, self.hinges) + torch.clamp(self.policy(raw), -self.scale, self.scale)
        return torch.minimum(torch.maximum(target, self.ctrl_low), self.ctrl_high)


def metadata(payload: dict) -> dict[str, str]:
    t = payload["tracker_spec"]
    return {
        "aip/format_version": ex.FORMAT_VERSION,
        "aip/kind": "tracker",
        "aip/arena_sha256": payload["arena_sha256"],
        "aip/bodies": " ".join(payload["bodies"]),
        "aip/joints": " ".join(payload["joints"]),
        "aip/actuators": " ".join(payload["actuators"]),
        "aip/sim_dt_s": repr(float(payload["sim_dt_s"])),
        "aip/policy_hz": repr(float(payload["policy_hz"])),
        "aip/ref_offsets": " ".join(str(k) for k in t["ref_offsets"]),
        "aip/residual_scale_rad": repr(float(t["residual_scale_rad"])),
        "aip/run_id": str(payload["run_id"]),
        "aip/config_hash": str(payload["config_hash"]),
        "aip/iteration": str(payload["iteration"]),
        "aip/env_steps": str(payload["env_steps"]),
        "aip/key_body_ids": " ".join(str(k) for k in payload["feature_spec"]["key_body_ids"]),
        "aip/inputs": " ".join(INPUTS),
        "aip/outputs": "ctrl",
    }


def example_inputs(payload: dict) -> tuple[torch.Tensor, ...]:
    s = payload["feature_spec"]
    nq, nv, nb = 7 + s["num_joints"], 6 + s["num_joints"], s["num_bodies"]
    R = len(payload["tracker_spec"]["ref_offsets"])
    q = torch.zeros(1, nq)
    q[:, 3] = 1.0
    return q, torch.zeros(1, nv), torch.zeros(1, nb, 3), q[:, None].repeat(1, R, 1)


def fighter_layout(arena: Path, payload: dict) -> ex.ArenaLayout:
    """The arena's index arrays for both fighters (looked up by name: a tracker names no fighter)."""
    import hashlib

    from aip import names
    from aip.env import ArenaLayout

    digest = hashlib.sha256(arena.read_bytes()).hexdigest()
    if digest != payload["arena_sha256"]:
        raise ex.ExportError(f"{arena} (sha256 {digest[:12]}) is not the arena the run trained on "
                             f"({payload['arena_sha256'][:12]})")
    model = mujoco.MjModel.from_xml_path(str(arena))
    L = ArenaLayout.from_model(model, names).fighters
    return ex.ArenaLayout(model, [f.qpos_idx for f in L], [f.qvel_idx for f in L], [f.body_ids for f in L],
                          [f.actuator_ids for f in L])


def test_states(layout: ex.ArenaLayout, R: int, count: int, seed: int):
    """(arena qpos+qvel, per-fighter reference frames (R, 35)): states near the stand keyframe
    with random joint offsets and velocities, references the same pose moved a little."""
    rng = np.random.default_rng(seed)
    out = []
    for qv in ex.synthetic_states(layout, count, seed):
        refs = []
        for f in range(len(layout.qpos_idx)):
            base = qv[layout.qpos_idx[f]].copy()
            frames = np.repeat(base[None], R, 0)
            frames[:, 0:2] += rng.normal(0, 0.05, (R, 2))
            frames[:, 7:] += rng.normal(0, 0.1, (R, base.size - 7))
            refs.append(frames.astype(np.float32))
        out.append((qv, refs))
    return out


def run_ort(session, state: tuple) -> np.ndarray:
    return session.run(["ctrl"], dict(zip(INPUTS, state)))[0]


def export(checkpoint: Path, out: Path, arena: Path | None, n_states: int) -> dict:
    from aip.character import ASSET_DIR

    payload = ex.load_payload(checkpoint, kinds=("aip.tracker/1",))
    module = LeanTracker(build(payload)).eval()
    layout = fighter_layout(arena or Path(ASSET_DIR) / "arena.xml", payload)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "tracker.onnx"
    ex.export_graph(module, example_inputs(payload), INPUTS, ["ctrl"], path, metadata(payload))
    session = ex.ort_session(path)
    R = len(payload["tracker_spec"]["ref_offsets"])

    # torch against ONNX Runtime, and the parity fixture
    m = layout.model
    d = mujoco.MjData(m)
    worst = lean = 0.0
    states = test_states(layout, R, n_states, 0)
    lines = [f"aip-tracker-parity 1 {len(states) * len(layout.qpos_idx)} {R}"]
    for qv, refs in states:
        d.qpos[:], d.qvel[:] = qv[: m.nq], qv[m.nq:]
        mujoco.mj_kinematics(m, d)
        for f, ref in enumerate(refs):
            state = ex.gather(layout, d, f) + (ref[None],)
            ctrl = run_ort(session, state)
            with torch.no_grad():
                want = module(*(torch.from_numpy(a) for a in state)).numpy()
                training = module.tracker(*(torch.from_numpy(a) for a in state)).numpy()
            worst = max(worst, float(np.abs(want - ctrl).max()))
            lean = max(lean, float(np.abs(want - training).max()))
            lines.append(" ".join(f"{v:.9g}" for a in (*state, ctrl) for v in a.ravel()))
    parity = out / "parity"
    parity.mkdir(parents=True, exist_ok=True)
    (parity / "tracker_states.txt").write_text("\n".join(lines) + "\n")

    # closed loop: both fighters track their own stand pose (every reference frame the same)
    substeps = int(payload["substeps"])
    steps = round(ex.ROLLOUT_S * float(payload["policy_hz"]))
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "stand")
    mujoco.mj_resetDataKeyframe(m, d, max(key, 0))
    mujoco.mj_forward(m, d)
    stand = [np.repeat(d.qpos[idx].astype(np.float32)[None, None], R, 1) for idx in layout.qpos_idx]
    lines = [f"aip-tracker-rollout 1 {steps} {substeps} {m.nbody}"]
    for _ in range(steps):
        ctrls = [run_ort(session, ex.gather(layout, d, f) + (stand[f],)) for f in range(len(stand))]
        for f, ctrl in enumerate(ctrls):
            d.ctrl[layout.act_ids[f]] = ctrl.ravel()
        for _ in range(substeps):
            mujoco.mj_step(m, d)
        mujoco.mj_kinematics(m, d)
        lines.append(" ".join(f"{v:.17g}" for v in d.xpos.ravel()))
    (parity / "tracker_rollout.txt").write_text("\n".join(lines) + "\n")

    # batch-1 latency of the graph against its bare MLP
    mlp_path = parity / "bare_mlp.onnx"
    ex.export_graph(module.tracker.actor.net, (torch.zeros(1, payload["obs_size"]),), ["obs"], ["action"], mlp_path, {})
    qv, refs = states[0]
    d.qpos[:], d.qvel[:] = qv[: m.nq], qv[m.nq:]
    mujoco.mj_kinematics(m, d)
    feed = dict(zip(INPUTS, ex.gather(layout, d, 0) + (refs[0][None],)))
    mlp, mlp_feed = ex.ort_session(mlp_path), {"obs": np.zeros((1, payload["obs_size"]), np.float32)}
    graph_us, mlp_us = ex.batch1_latency_us([(session, feed), (mlp, mlp_feed)])
    bound_us = ex.batch1_latency_us([(session, feed), (mlp, mlp_feed)], bound=True)
    mlp_path.unlink()
    return {
        "models": str(path),
        "kind": "tracker",
        "states": f"{len(states)} (synthetic, near the stand keyframe)",
        "torch_vs_onnxruntime_max_abs_diff": f"{worst:.3e}",
        "graph_vs_training_policy_max_abs_diff": f"{lean:.3e}",
        "parity_ok": worst <= 1e-5 and lean <= 1e-4,
        "graph_batch1_us": f"{graph_us:.1f}",
        "bare_mlp_batch1_us": f"{mlp_us:.1f}",
        "graph_over_mlp": f"{graph_us / mlp_us:.2f}",
        "graph_over_mlp_bound": f"{bound_us[0] / bound_us[1]:.2f}",
        "fixtures": str(parity),
    }
