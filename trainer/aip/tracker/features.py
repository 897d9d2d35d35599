"""The tracker's observation and action mapping, in torch (the exporter puts both in the graph).

Inputs: the fighter's RawState (`aip.features`) and `ref_qpos` (..., R, 35): the reference pose R
times ahead (at `TrackerSpec.ref_offsets` policy steps), world frame, as the clip player places it.

    tracker observation = self block (aip.features.self_features) | per reference frame:
        root position relative to own root, own heading frame       3
        root axes (local +x, +z) in own heading frame               6
        hinge angles                                                J
        hinge angles minus own                                      J

Everything is relative to the fighter's own root and heading, so moving or turning the fighter
and its reference together about the vertical axis changes nothing (tested).

Action: a residual on the next reference frame's hinge angles (the first offset):
    ctrl = clip(ref_hinges + residual_scale_rad * clip(a, -1, 1), ctrl_low, ctrl_high)
so that an untrained tracker (a = 0) already holds PD targets on the reference.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch

from aip import features as feat
from aip.features import FeatureSpec, RawState


@dataclass(frozen=True)
class TrackerSpec:
    """What the tracker's features need besides the character (plain values, exportable)."""

    ref_offsets: tuple[int, ...]
    """policy steps ahead of each reference frame the tracker sees (the first drives the residual)"""
    residual_scale_rad: float
    """PD-target residual at a normalised action of 1"""

    def frame_size(self, spec: FeatureSpec) -> int:
        return 3 + 6 + 2 * spec.num_joints

    def obs_size(self, spec: FeatureSpec) -> int:
        return spec.self_size + len(self.ref_offsets) * self.frame_size(spec)

    def layout(self, spec: FeatureSpec) -> dict[str, tuple[int, int]]:
        """Named [start, stop) ranges of the observation, for docs and export metadata."""
        parts = [("self", spec.self_size)]
        for k in self.ref_offsets:
            j = spec.num_joints
            parts += [
                (f"ref+{k}/root_pos", 3),
                (f"ref+{k}/root_axes", 6),
                (f"ref+{k}/joint_pos", j),
                (f"ref+{k}/joint_pos_error", j),
            ]
        out, start = {}, 0
        for name, size in parts:
            out[name] = (start, start + size)
            start += size
        return out

    def to_dict(self) -> dict:
        d = asdict(self)
        d["ref_offsets"] = list(self.ref_offsets)
        return d


def reference_block(spec: FeatureSpec, me: RawState, ref_qpos: torch.Tensor, frames=None) -> torch.Tensor:
    """(..., R * frame_size) the reference frames seen from the fighter's root and heading."""
    _, head = feat.root_frames(me) if frames is None else frames
    my_pos = me.qpos[..., feat.QPOS_ROOT_POS]
    rel = ref_qpos[..., feat.QPOS_ROOT_POS] - my_pos.unsqueeze(-2)  # (..., R, 3)
    rel = torch.matmul(rel, head.transpose(-1, -2))
    ref_rot = feat.quat_to_mat(ref_qpos[..., feat.QPOS_ROOT_QUAT])  # (..., R, 3, 3)
    in_head = torch.matmul(head.unsqueeze(-3), ref_rot)
    axes = torch.cat([in_head[..., :, 0], in_head[..., :, 2]], dim=-1)  # (..., R, 6)
    hinges = ref_qpos[..., feat.QPOS_JOINTS_START :]
    error = hinges - me.qpos[..., None, feat.QPOS_JOINTS_START :]
    return torch.cat([rel, axes, hinges, error], dim=-1).flatten(-2)


def tracker_observation(spec: FeatureSpec, me: RawState, ref_qpos: torch.Tensor) -> torch.Tensor:
    """(..., obs_size) the tracker's observation; any leading shape (e.g. a fighter axis)."""
    frames = feat.root_frames(me)
    return torch.cat(
        [feat.self_features(spec, me, frames), reference_block(spec, me, ref_qpos, frames)], dim=-1
    )


def tracker_program(spec: FeatureSpec, tspec: TrackerSpec):
    """`tracker_observation` of the raw vector [qpos | qvel | xpos (flattened) | ref_qpos
    (flattened) | 1] as an aip.feature_program.FeatureProgram module (the exporter's form)."""
    from aip import feature_program as fp

    nq, j = spec.qpos_size, spec.num_joints
    base = nq + spec.qvel_size + 3 * spec.num_bodies
    out, (_, frame) = feat.self_terms(spec, 0)
    for r in range(len(tspec.ref_offsets)):
        at = base + r * nq  # this reference frame's qpos in the raw vector
        rot = fp.quat_rotation(tuple(at + feat.QPOS_ROOT_QUAT.start + a for a in range(4)))
        out += fp.turn(frame, fp.vec([fp.psub(fp.var(at + c), fp.var(c)) for c in range(3)]))
        out += fp.turn(frame, fp.vec([rot[i][0] for i in range(3)]))
        out += fp.turn(frame, fp.vec([rot[i][2] for i in range(3)]))
        hinges = [feat.QPOS_JOINTS_START + i for i in range(j)]
        out += [fp.factor(fp.var(at + h)) for h in hinges]
        out += [fp.ssub(fp.factor(fp.var(at + h)), fp.factor(fp.var(h))) for h in hinges]
    assert len(out) == tspec.obs_size(spec), (len(out), tspec.obs_size(spec))
    n_raw = base + len(tspec.ref_offsets) * nq + 1
    return fp.FeatureProgram(out, n_raw, n_raw - 1)


def residual_to_ctrl(
    action: torch.Tensor,
    ref_qpos_next: torch.Tensor,
    scale_rad: float,
    ctrl_low: torch.Tensor,
    ctrl_high: torch.Tensor,
) -> torch.Tensor:
    """PD targets (..., J): the next reference frame's hinges plus the bounded residual."""
    target = ref_qpos_next[..., feat.QPOS_JOINTS_START :] + scale_rad * torch.clamp(action, -1.0, 1.0)
    return torch.minimum(torch.maximum(target, ctrl_low), ctrl_high)
