"""Observation and discriminator features, in torch, from raw simulator state.

This module is the single observation function of the project: training calls it on batches
gathered from `mujoco.batch`, and the exporter puts the very same functions into the ONNX graph.
Every feature function here is therefore pure torch on batched tensors (any leading batch
shape): no data-dependent Python control flow, no in-place writes (the exporter's constants,
`observation_program`, are built once, in numpy, outside any graph).

Raw state of one fighter (`RawState`), all world frame, z up, MuJoCo's quaternion order wxyz:

    qpos  (..., 7 + J)      root position (3), root quaternion (4), J hinge angles (JOINTS order)
    qvel  (..., 6 + J)      root linear velocity (world, 3), root angular velocity (root's local
                            frame, 3, as MuJoCo's free joint), J hinge velocities
    xpos  (..., B, 3)       world position of each of the fighter's B bodies (BODIES order)

In C++ these are plain slices of `mjData.qpos`, `mjData.qvel` and `mjData.xpos` (after
`mj_kinematics`), at the fighter's offsets in the arena model.

Feature blocks (sizes for J = 28 hinges and K = 5 key bodies):

    self block (84)      root height 1 | root rotation in heading frame, tangent-normal 6 |
                         root linear velocity in heading frame 3 | root angular velocity in
                         heading frame 3 | joint angles J | joint velocities J |
                         key-body positions relative to the root, heading frame 3K
    relative block (26)  opponent root position relative to own root, own heading frame 3 |
                         opponent heading relative to own heading (cos, sin) 2 | opponent key
                         bodies relative to own root, own heading frame 3K | opponent root
                         linear and angular velocity, own heading frame 3 + 3

    observation o_s      = self(s) | self(-s) | relative(s, -s)       (194)
    D_common input       = self(s, t) | self(s, t+1)                  (168)
    D_int input          = o_s(t) | self(s, t+1)                      (278)

The heading frame is the yaw of the root's forward axis (`FORWARD_AXIS`, +x of the root body):
features do not change when both fighters are turned together about the vertical axis or moved
together on the floor (tested).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import NamedTuple

import torch

# ---------------------------------------------------------------------------------------------
# Raw state layout (one fighter)
# ---------------------------------------------------------------------------------------------

QPOS_ROOT_POS = slice(0, 3)
QPOS_ROOT_QUAT = slice(3, 7)
QPOS_JOINTS_START = 7
QVEL_ROOT_LINVEL = slice(0, 3)
QVEL_ROOT_ANGVEL = slice(3, 6)
QVEL_JOINTS_START = 6
FORWARD_AXIS = "+x"  # the boxer faces +x of its root body (aip.names)


class RawState(NamedTuple):
    """Raw simulator state of one fighter (see the module doc for the layout)."""

    qpos: torch.Tensor
    qvel: torch.Tensor
    xpos: torch.Tensor


@dataclass(frozen=True)
class FeatureSpec:
    """What the feature functions need to know about the character (plain ints, exportable)."""

    num_joints: int
    """hinge joints per fighter (J)"""
    num_bodies: int
    """bodies per fighter (B), the rows of RawState.xpos"""
    key_body_ids: tuple[int, ...]
    """rows of RawState.xpos used as key bodies (head, hands, feet)"""

    @property
    def qpos_size(self) -> int:
        return QPOS_JOINTS_START + self.num_joints

    @property
    def qvel_size(self) -> int:
        return QVEL_JOINTS_START + self.num_joints

    @property
    def self_size(self) -> int:
        return 1 + 6 + 3 + 3 + 2 * self.num_joints + 3 * len(self.key_body_ids)

    @property
    def relative_size(self) -> int:
        return 3 + 2 + 3 * len(self.key_body_ids) + 3 + 3

    @property
    def obs_size(self) -> int:
        return 2 * self.self_size + self.relative_size

    @property
    def disc_common_size(self) -> int:
        return 2 * self.self_size

    @property
    def disc_int_size(self) -> int:
        return self.obs_size + self.self_size

    def layout(self) -> dict[str, tuple[int, int]]:
        """Named [start, stop) ranges of the observation vector, for docs and export metadata."""
        j, k = self.num_joints, len(self.key_body_ids)
        names = []
        for who in ("self", "opp"):
            names += [
                (f"{who}/root_height", 1),
                (f"{who}/root_rot_tn", 6),
                (f"{who}/root_linvel_heading", 3),
                (f"{who}/root_angvel_heading", 3),
                (f"{who}/joint_pos", j),
                (f"{who}/joint_vel", j),
                (f"{who}/key_body_pos", 3 * k),
            ]
        names += [
            ("rel/root_pos", 3),
            ("rel/heading_cos_sin", 2),
            ("rel/key_body_pos", 3 * k),
            ("rel/root_linvel", 3),
            ("rel/root_angvel", 3),
        ]
        out, start = {}, 0
        for name, size in names:
            out[name] = (start, start + size)
            start += size
        return out

    def to_dict(self) -> dict:
        return asdict(self)


# ---------------------------------------------------------------------------------------------
# Rotation helpers (wxyz quaternions, explicit components so that they export to ONNX)
# ---------------------------------------------------------------------------------------------


def heading_cos_sin(q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Cosine and sine of the yaw of the forward axis (local +x) rotated by q, each (...,)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    fx = 1 - 2 * (y * y + z * z)
    fy = 2 * (x * y + w * z)
    norm = torch.sqrt(fx * fx + fy * fy + 1e-12)
    return fx / norm, fy / norm


def _quat_to_mat_terms() -> tuple[torch.Tensor, torch.Tensor]:
    """Constants of quat_to_mat: R (row-major, 9) = flatten(q q^T) (16) @ W + b for q = wxyz.

    Every entry of the rotation matrix is a constant plus a sum of products of two quaternion
    components, so one outer product and one matrix product give all nine (a handful of graph
    nodes instead of dozens when exported)."""
    w, x, y, z = range(4)
    weights = torch.zeros(4, 4, 9)
    bias = torch.tensor([1.0, 0, 0, 0, 1, 0, 0, 0, 1])
    terms = {
        0: {(y, y): -2, (z, z): -2}, 1: {(x, y): 2, (w, z): -2}, 2: {(x, z): 2, (w, y): 2},
        3: {(x, y): 2, (w, z): 2}, 4: {(x, x): -2, (z, z): -2}, 5: {(y, z): 2, (w, x): -2},
        6: {(x, z): 2, (w, y): -2}, 7: {(y, z): 2, (w, x): 2}, 8: {(x, x): -2, (y, y): -2},
    }  # fmt: skip
    for entry, products in terms.items():
        for (a, b), k in products.items():
            weights[a, b, entry] = k
    return weights.reshape(16, 9), bias


_QUAT_W, _QUAT_B = _quat_to_mat_terms()
# heading matrix (row-major) = c * _HEAD_C + s * _HEAD_S + _HEAD_1
_HEAD_C = torch.tensor([1.0, 0, 0, 0, 1, 0, 0, 0, 0])
_HEAD_S = torch.tensor([0.0, 1, 0, -1, 0, 0, 0, 0, 0])
_HEAD_1 = torch.tensor([0.0, 0, 0, 0, 0, 0, 0, 0, 1])


def quat_to_mat(q: torch.Tensor) -> torch.Tensor:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4) wxyz; column j = local axis j.

    R = [[1-2(y²+z²), 2(xy-wz), 2(xz+wy)], [2(xy+wz), 1-2(x²+z²), 2(yz-wx)],
         [2(xz-wy), 2(yz+wx), 1-2(x²+y²)]], computed as one outer product and one matmul."""
    outer = (q.unsqueeze(-1) * q.unsqueeze(-2)).flatten(-2)
    flat = torch.matmul(outer, _QUAT_W.to(q)) + _QUAT_B.to(q)
    return flat.unflatten(-1, (3, 3))


def _mat3(*rows) -> torch.Tensor:
    """(..., 3, 3) from three rows of three (...,) tensors (stacks only: any batch shape exports)."""
    return torch.stack([torch.stack(row, dim=-1) for row in rows], dim=-2)


def heading_mat(rot: torch.Tensor) -> torch.Tensor:
    """World -> heading frame (..., 3, 3): minus the yaw of the forward axis (column 0 of rot),
    i.e. [[c, s, 0], [-s, c, 0], [0, 0, 1]]."""
    fx, fy = rot[..., 0, 0:1], rot[..., 1, 0:1]
    inv = torch.rsqrt(fx * fx + fy * fy + 1e-12)
    c, s = fx * inv, fy * inv
    return (c * _HEAD_C.to(rot) + s * _HEAD_S.to(rot) + _HEAD_1.to(rot)).unflatten(-1, (3, 3))


def _rows_times(vecs: torch.Tensor, mat: torch.Tensor) -> torch.Tensor:
    """mat @ v for every row v of vecs (..., n, 3): one MatMul."""
    return torch.matmul(vecs, mat.transpose(-1, -2))


# ---------------------------------------------------------------------------------------------
# Feature blocks
# ---------------------------------------------------------------------------------------------


def root_frames(me: RawState) -> tuple[torch.Tensor, torch.Tensor]:
    """(root -> world, world -> heading) rotation matrices (..., 3, 3) of one fighter."""
    rot = quat_to_mat(me.qpos[..., QPOS_ROOT_QUAT])
    return rot, heading_mat(rot)


def self_features(spec: FeatureSpec, me: RawState, frames=None) -> torch.Tensor:
    """The self block (..., spec.self_size) of one fighter (frames: its root_frames, if known)."""
    root_pos = me.qpos[..., QPOS_ROOT_POS]
    rot, head = root_frames(me) if frames is None else frames
    head_rot = torch.matmul(head, rot)  # root -> heading
    k = len(spec.key_body_ids)

    # tangent (local +x) and normal (local +z) axes in the heading frame
    rot_tn = torch.cat([head_rot[..., :, 0], head_rot[..., :, 2]], dim=-1)
    angvel = _rows_times(me.qvel[..., None, QVEL_ROOT_ANGVEL], head_rot)[..., 0, :]
    # root linear velocity and key bodies relative to the root, world -> heading in one product
    key = me.xpos[..., list(spec.key_body_ids), :] - root_pos.unsqueeze(-2)
    vecs = _rows_times(torch.cat([me.qvel[..., None, QVEL_ROOT_LINVEL], key], dim=-2), head)
    linvel = vecs[..., 0, :]
    key = vecs[..., 1 : 1 + k, :].flatten(-2)

    return torch.cat(
        [
            root_pos[..., 2:3],
            rot_tn,
            linvel,
            angvel,
            me.qpos[..., QPOS_JOINTS_START:],
            me.qvel[..., QVEL_JOINTS_START:],
            key,
        ],
        dim=-1,
    )


def relative_features(
    spec: FeatureSpec, me: RawState, opp: RawState, my_frames=None, opp_frames=None
) -> torch.Tensor:
    """The opponent seen from `me`: relative block (..., spec.relative_size)."""
    my_pos = me.qpos[..., QPOS_ROOT_POS]
    _, head = root_frames(me) if my_frames is None else my_frames
    opp_rot, opp_head = root_frames(opp) if opp_frames is None else opp_frames
    k = len(spec.key_body_ids)

    # opponent heading relative to mine: rows 0 of the heading matrices hold (cos, sin)
    c, s = head[..., 0, 0], head[..., 0, 1]
    oc, os_ = opp_head[..., 0, 0], opp_head[..., 0, 1]
    rel_heading = torch.stack([c * oc + s * os_, c * os_ - s * oc], dim=-1)

    # root position, key bodies, linear and angular velocity, world -> my heading in one product
    rel_pos = opp.qpos[..., None, QPOS_ROOT_POS] - my_pos.unsqueeze(-2)
    key = opp.xpos[..., list(spec.key_body_ids), :] - my_pos.unsqueeze(-2)
    angvel_world = _rows_times(opp.qvel[..., None, QVEL_ROOT_ANGVEL], opp_rot)
    vecs = torch.cat([rel_pos, key, opp.qvel[..., None, QVEL_ROOT_LINVEL], angvel_world], dim=-2)
    vecs = _rows_times(vecs, head)
    return torch.cat(
        [
            vecs[..., 0, :],
            rel_heading,
            vecs[..., 1 : 1 + k, :].flatten(-2),
            vecs[..., 1 + k :, :].flatten(-2),
        ],
        dim=-1,
    )


def observation(spec: FeatureSpec, me: RawState, opp: RawState) -> torch.Tensor:
    """Policy observation o_s (..., spec.obs_size): self | opponent's self | relative.

    Both fighters go through the feature functions together (a fighter axis): each operation runs
    once for the pair. The exporter writes the same function in fewer operations
    (`observation_program`, below)."""
    both = RawState(
        torch.stack([me.qpos, opp.qpos], dim=-2),
        torch.stack([me.qvel, opp.qvel], dim=-2),
        torch.stack([me.xpos, opp.xpos], dim=-3),
    )
    return observation_both(spec, both)[..., 0, :]


def observation_both(spec: FeatureSpec, raw: RawState) -> torch.Tensor:
    """Observations of both fighters at once from a RawState with a fighter axis (..., 2, ...)
    at dim -2 of qpos: (..., 2, obs_size). Equal to `observation` per fighter (tested), but
    computes each fighter's self block once (the training loop's fast path)."""
    frames = root_frames(raw)
    self_f = self_features(spec, raw, frames)  # (..., 2, S)
    opp = RawState(raw.qpos.flip(-2), raw.qvel.flip(-2), raw.xpos.flip(-3))
    opp_frames = (frames[0].flip(-3), frames[1].flip(-3))
    rel = relative_features(spec, raw, opp, frames, opp_frames)
    return torch.cat([self_f, self_f.flip(-2), rel], dim=-1)


def raw_vector(me: RawState, opp: RawState) -> torch.Tensor:
    """(..., 2 (nq + nv + 3B) + 1) the two fighters' raw state in one vector: me, then the
    opponent, each qpos | qvel | xpos (flattened), and a constant 1 (for the products)."""
    one = torch.ones(me.qpos.shape[:-1] + (1,), dtype=me.qpos.dtype)
    return torch.cat([me.qpos, me.qvel, me.xpos.flatten(-2), opp.qpos, opp.qvel, opp.xpos.flatten(-2), one], dim=-1)


# ---------------------------------------------------------------------------------------------
# The observation as sums of products: the exporter's form
# ---------------------------------------------------------------------------------------------
# `observation` above is the definition (and what training computes, on batches). At batch 1 an
# exported graph pays per operation rather than per multiply, so the exporter computes the same
# function with aip.feature_program (a few large operations), held equal to the blocks by the
# tests and by the exporter's own parity check (docs/policy_format.md "The graph").


def raw_offsets(spec: FeatureSpec, base: int = 0):
    """Index functions (qpos i, qvel i, xpos body b component c) of one fighter's raw block
    (qpos | qvel | xpos flattened) starting at `base` of a raw vector."""
    nq, nv = spec.qpos_size, spec.qvel_size
    return (lambda i: base + i), (lambda i: base + nq + i), (lambda b, c: base + nq + nv + 3 * b + c)


def self_terms(spec: FeatureSpec, base: int = 0) -> tuple[list, tuple]:
    """(the self block as sums of products, the fighter's (rotation, heading)) for the fighter
    whose raw block starts at `base`."""
    from aip import feature_program as fp

    q, v, x = raw_offsets(spec, base)
    rot = fp.quat_rotation(tuple(q(QPOS_ROOT_QUAT.start + a) for a in range(4)))
    frame = fp.heading(rot)
    root = [fp.var(q(c)) for c in range(3)]
    out = [fp.factor(fp.var(q(2)))]
    out += fp.turn(frame, fp.vec([rot[i][0] for i in range(3)]))  # tangent, heading frame
    out += fp.turn(frame, fp.vec([rot[i][2] for i in range(3)]))  # normal
    out += fp.turn(frame, fp.vec([fp.var(v(QVEL_ROOT_LINVEL.start + c)) for c in range(3)]))
    out += fp.turn(frame, fp.vec(fp.mat_vec(rot, [fp.var(v(QVEL_ROOT_ANGVEL.start + c)) for c in range(3)])))
    out += [fp.factor(fp.var(q(QPOS_JOINTS_START + i))) for i in range(spec.num_joints)]
    out += [fp.factor(fp.var(v(QVEL_JOINTS_START + i))) for i in range(spec.num_joints)]
    for kb in spec.key_body_ids:
        out += fp.turn(frame, fp.vec([fp.psub(fp.var(x(kb, c)), root[c]) for c in range(3)]))
    return out, (rot, frame)


def observation_terms(spec: FeatureSpec) -> list:
    """`observation` of `raw_vector(me, opp)` as sums of products (aip.feature_program), one per
    entry, in the observation's order."""
    from aip import feature_program as fp

    one = spec.qpos_size + spec.qvel_size + 3 * spec.num_bodies
    mine, (_, frame) = self_terms(spec, 0)
    theirs, (opp_rot, opp_frame) = self_terms(spec, one)
    q0, _, _ = raw_offsets(spec, 0)
    q1, v1, x1 = raw_offsets(spec, one)
    my_root = [fp.var(q0(c)) for c in range(3)]
    rel = fp.turn(frame, fp.vec([fp.psub(fp.var(q1(c)), my_root[c]) for c in range(3)]))
    rel += fp.turn(frame, [opp_frame[0], opp_frame[1], {}])[:2]
    for kb in spec.key_body_ids:
        rel += fp.turn(frame, fp.vec([fp.psub(fp.var(x1(kb, c)), my_root[c]) for c in range(3)]))
    rel += fp.turn(frame, fp.vec([fp.var(v1(QVEL_ROOT_LINVEL.start + c)) for c in range(3)]))
    rel += fp.turn(frame, fp.vec(fp.mat_vec(opp_rot, [fp.var(v1(QVEL_ROOT_ANGVEL.start + c)) for c in range(3)])))
    out = mine + theirs + rel
    assert len(out) == spec.obs_size, (len(out), spec.obs_size)
    return out


def observation_program(spec: FeatureSpec):
    """`observation` of `raw_vector(me, opp)` as an aip.feature_program.FeatureProgram module."""
    from aip.feature_program import FeatureProgram

    n_raw = 2 * (spec.qpos_size + spec.qvel_size + 3 * spec.num_bodies) + 1
    return FeatureProgram(observation_terms(spec), n_raw, n_raw - 1)


def self_block(spec: FeatureSpec, obs: torch.Tensor) -> torch.Tensor:
    """The fighter's own self block, the first part of an observation."""
    return obs[..., : spec.self_size]


def disc_common_input(spec: FeatureSpec, obs_t: torch.Tensor, obs_t1: torch.Tensor) -> torch.Tensor:
    """Input of the common motion prior: self(t) | self(t+1)."""
    return torch.cat([self_block(spec, obs_t), self_block(spec, obs_t1)], dim=-1)


def disc_int_input(spec: FeatureSpec, obs_t: torch.Tensor, obs_t1: torch.Tensor) -> torch.Tensor:
    """Input of an interaction discriminator: o_s(t) | self(t+1); the opponent's next state is
    deliberately left out (the reward must not depend on what the other fighter did next)."""
    return torch.cat([obs_t, self_block(spec, obs_t1)], dim=-1)


# ---------------------------------------------------------------------------------------------
# Quantities for task terms and evaluation
# ---------------------------------------------------------------------------------------------


def root_distance(me: RawState, opp: RawState) -> torch.Tensor:
    """Horizontal distance between the two roots (...,)."""
    d = opp.qpos[..., 0:2] - me.qpos[..., 0:2]
    return torch.sqrt((d**2).sum(-1) + 1e-12)


def facing_cos(me: RawState, opp: RawState) -> torch.Tensor:
    """Cosine of the angle between my heading and the direction to the opponent (...,)."""
    c, s = heading_cos_sin(me.qpos[..., QPOS_ROOT_QUAT])
    d = opp.qpos[..., 0:2] - me.qpos[..., 0:2]
    n = torch.sqrt((d**2).sum(-1) + 1e-12)
    return (c * d[..., 0] + s * d[..., 1]) / n


# ---------------------------------------------------------------------------------------------
# Actions: normalised policy output -> position-actuator targets
# ---------------------------------------------------------------------------------------------


def action_to_ctrl(
    action: torch.Tensor, ctrl_low: torch.Tensor, ctrl_high: torch.Tensor
) -> torch.Tensor:
    """Map normalised actions (..., J) in [-1, 1] (clipped) to ctrl in [ctrl_low, ctrl_high].

    The position actuators' ctrlrange equals the joint range, so -1/+1 are the joint limits and
    0 is the middle of the range. The exporter puts this function at the end of the graph.
    """
    a = torch.clamp(action, -1.0, 1.0)
    return ctrl_low + 0.5 * (a + 1.0) * (ctrl_high - ctrl_low)


def ctrl_to_action(
    ctrl: torch.Tensor, ctrl_low: torch.Tensor, ctrl_high: torch.Tensor
) -> torch.Tensor:
    """Inverse of action_to_ctrl (without the clip)."""
    return 2.0 * (ctrl - ctrl_low) / (ctrl_high - ctrl_low) - 1.0
