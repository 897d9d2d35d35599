"""A trained tracker as a function of raw state and reference frames to actuator targets: what
the exporter puts into the ONNX graph and what the trainer's tracked partners run.

    tracker = load_tracker("runs/tracker-<stamp>/policy.pt")
    ctrl = tracker(qpos, qvel, xpos, ref_qpos)   # (n, 35), (n, 34), (n, B, 3), (n, R, 35) -> (n, A)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch import nn

from aip.features import FeatureSpec, RawState
from aip.networks import Actor
from aip.tracker.features import TrackerSpec, residual_to_ctrl, tracker_observation

POLICY_FORMAT = "aip.tracker/1"


class TrackerPolicy(nn.Module):
    """Raw state of a fighter and its reference frames -> ctrl of its actuators (batch first)."""

    def __init__(self, spec: FeatureSpec, tspec: TrackerSpec, actor: Actor, ctrl_low, ctrl_high):
        super().__init__()
        self.spec, self.tspec, self.actor = spec, tspec, actor
        self.register_buffer("ctrl_low", torch.as_tensor(np.asarray(ctrl_low), dtype=torch.float32))
        self.register_buffer("ctrl_high", torch.as_tensor(np.asarray(ctrl_high), dtype=torch.float32))

    def forward(self, self_qpos, self_qvel, self_xpos, ref_qpos):
        me = RawState(self_qpos, self_qvel, self_xpos)
        action = self.actor(tracker_observation(self.spec, me, ref_qpos))
        return residual_to_ctrl(action, ref_qpos[..., 0, :], self.tspec.residual_scale_rad, self.ctrl_low, self.ctrl_high)


def from_payload(payload: dict) -> TrackerPolicy:
    """The tracker of a policy payload (`TrackerAgent.policy_payload`), in eval mode."""
    if payload.get("format") != POLICY_FORMAT:
        raise ValueError(f"not a tracker policy: format {payload.get('format')!r}, expected {POLICY_FORMAT!r}")
    s, t = payload["feature_spec"], payload["tracker_spec"]
    spec = FeatureSpec(s["num_joints"], s["num_bodies"], tuple(s["key_body_ids"]))
    tspec = TrackerSpec(tuple(t["ref_offsets"]), float(t["residual_scale_rad"]))
    actor = Actor(payload["obs_size"], payload["act_size"], list(payload["actor_hidden"]), action_std=1.0)
    actor.load_state_dict(payload["actor"])
    return TrackerPolicy(spec, tspec, actor.eval(), payload["ctrl_low"], payload["ctrl_high"]).eval()


def load_tracker(path: str | Path) -> tuple[TrackerPolicy, dict]:
    """(tracker, payload) from a tracker run's policy.pt, checkpoint.pt or weights file."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such tracker file")
    state = torch.load(path, map_location="cpu", weights_only=False)
    payload = state.get("policy", state) if isinstance(state, dict) else None
    if not isinstance(payload, dict):
        raise ValueError(f"{path}: not a tracker policy file")
    try:
        return from_payload(payload), payload
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None
