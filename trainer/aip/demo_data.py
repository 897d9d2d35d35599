"""Motion data for training: reset frames and the discriminators' dataset ("real") samples.

From the two sets of `aip.motion.dataset` (or a small synthetic stand-in for tests):

- every clip is resampled to the policy rate (`MotionClip.resample`), velocities from
  `MotionClip.qvel()`, body positions from MuJoCo forward kinematics of the arena model;
- `common` real samples are self(t) | self(t+1) of every single-actor clip and of each actor of
  every pair clip, weighted by clip weight and spread evenly over the clip's transitions;
- `interaction[f]` real samples are o_f(t) | self_f(t+1) of role f of every pair clip;
- the reset pool holds every resampled frame (single frames, and pair frames with both actors);
- `bc_obs` / `bc_target` pair each frame's observation with the next frame's joint angles, for
  the optional behaviour-cloning warm start of the actors (`ppo.bc_pretrain_iters`). A
  single-actor frame is observed against a copy of itself placed face to face at
  `BC_SINGLE_DISTANCE_M`, the way single-actor resets are placed.

Everything goes through `aip.features`, the same functions the environment's states go through.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
import torch

from aip import features as feat
from aip.env import ArenaLayout, ResetPool, heading_np, place
from aip.features import RawState


@dataclass
class DemoData:
    pool: ResetPool
    common: torch.Tensor  # (M, disc_common_size)
    common_w: torch.Tensor  # (M,)
    interaction: list[torch.Tensor]  # per fighter (P, disc_int_size)
    interaction_w: torch.Tensor  # (P,) shared by the roles (same pair transitions)
    single_self: torch.Tensor  # (S, self_size) self features of every single-actor frame
    pair_distance_m: np.ndarray  # (P,) root distances of the pair frames
    pair_facing_cos: np.ndarray  # (P, F) facing cosines of the pair frames
    bc_obs: torch.Tensor  # (K, obs_size) observations of data frames (both roles, all clips)
    bc_target: torch.Tensor  # (K, num_joints) the joint angles one policy step later
    summary: dict

    def sample_common(self, n: int, gen: torch.Generator) -> torch.Tensor:
        return self.common[torch.multinomial(self.common_w, n, replacement=True, generator=gen)]

    def sample_interaction(self, f: int, n: int, gen: torch.Generator) -> torch.Tensor:
        idx = torch.multinomial(self.interaction_w, n, replacement=True, generator=gen)
        return self.interaction[f][idx]


# ---------------------------------------------------------------------------------------------
# Kinematics: clip frames -> RawState
# ---------------------------------------------------------------------------------------------


class Kinematics:
    """Body positions of fighter states by mj_kinematics on one MjData of the arena."""

    def __init__(self, model: mujoco.MjModel, layout: ArenaLayout):
        self.model = model
        self.data = mujoco.MjData(model)
        self.layout = layout

    def raw(self, qpos: np.ndarray, qvel: np.ndarray) -> RawState:
        """qpos (T, F', 35), qvel (T, F', 34) for the first F' fighters -> RawState (T, F', ...)."""
        T, Fp = qpos.shape[:2]
        m, d = self.model, self.data
        xpos = np.zeros((T, Fp, self.layout.spec.num_bodies, 3))
        base = m.key_qpos[0].copy() if m.nkey else m.qpos0.copy()
        for t in range(T):
            d.qpos[:] = base
            for f in range(Fp):
                d.qpos[self.layout.fighters[f].qpos_idx] = qpos[t, f]
            mujoco.mj_kinematics(m, d)
            for f in range(Fp):
                xpos[t, f] = d.xpos[self.layout.fighters[f].body_ids]
        return RawState(
            *(torch.from_numpy(np.ascontiguousarray(a)).float() for a in (qpos, qvel, xpos))
        )


# root distance at which a single-actor frame faces its mirror copy in the behaviour-cloning set
BC_SINGLE_DISTANCE_M = 1.6


def _facing_copy(qpos: np.ndarray, qvel: np.ndarray, distance: float):
    """(T, 35), (T, 34) -> (T, 2, 35), (T, 2, 34): the frames, and a copy of them turned to face
    them from `distance` ahead along their heading."""
    yaw = heading_np(qpos[:, 3:7])
    ahead = np.stack([np.cos(yaw), np.sin(yaw)], -1) * distance
    opp_q, opp_v = place(qpos, qvel, np.full(len(qpos), np.pi), qpos[:, 0:2] + ahead, qpos[:, 0:2])
    return np.stack([qpos, opp_q], 1), np.stack([qvel, opp_v], 1)


def _resampled(clip, fps: float) -> tuple[np.ndarray, np.ndarray]:
    c = clip.resample(fps) if abs(clip.fps - fps) > 1e-9 else clip
    return c.qpos, c.qvel()


# ---------------------------------------------------------------------------------------------
# Building
# ---------------------------------------------------------------------------------------------


def build_demo_data(
    model: mujoco.MjModel, layout: ArenaLayout, single_set, pair_set, policy_hz: float
) -> DemoData:
    """single_set: [(MotionClip, weight)], pair_set: [(PairClip, weight)] -> DemoData."""
    if not single_set and not pair_set:
        raise ValueError("no motion data: both the single-actor and the interaction set are empty")
    spec = layout.spec
    kin = Kinematics(model, layout)
    F = len(layout.fighters)

    common, common_w, single_self = [], [], []
    bc_obs, bc_target = [], []
    pool_sq, pool_sv, pool_sw, pool_sn = [], [], [], []
    for clip, weight in single_set:
        qpos, qvel = _resampled(clip, policy_hz)
        if len(qpos) < 2:
            continue
        raw = kin.raw(qpos[:, None], qvel[:, None])
        self_f = feat.self_features(spec, RawState(*(t[:, 0] for t in raw)))
        common.append(torch.cat([self_f[:-1], self_f[1:]], -1))
        common_w.append(torch.full((len(qpos) - 1,), weight / (len(qpos) - 1)))
        single_self.append(self_f)
        pool_sq.append(qpos)
        pool_sv.append(qvel)
        pool_sw.append(np.full(len(qpos), weight / len(qpos)))
        start = sum(len(x) for x in pool_sn)
        pool_sn.append(np.append(np.arange(start + 1, start + len(qpos)), -1))
        two_q, two_v = _facing_copy(qpos, qvel, BC_SINGLE_DISTANCE_M)
        two = kin.raw(two_q, two_v)
        bc_obs.append(
            feat.observation(
                spec, RawState(*(t[:-1, 0] for t in two)), RawState(*(t[:-1, 1] for t in two))
            )
        )
        bc_target.append(torch.from_numpy(qpos[1:, feat.QPOS_JOINTS_START :]).float())

    interaction = [[] for _ in range(F)]
    inter_w, pool_pq, pool_pv, pool_pw, distances, facings = [], [], [], [], [], []
    for pair, weight in pair_set:
        parts = [_resampled(a, policy_hz) for a in pair.actors]
        T = min(len(p[0]) for p in parts)
        if T < 2:
            continue
        qpos = np.stack([p[0][:T] for p in parts], 1)
        qvel = np.stack([p[1][:T] for p in parts], 1)
        raw = kin.raw(qpos, qvel)
        opp = RawState(*(t.flip(1) for t in raw))
        obs = feat.observation(spec, raw, opp)  # (T, F, obs)
        for f in range(F):
            interaction[f].append(feat.disc_int_input(spec, obs[:-1, f], obs[1:, f]))
            common.append(feat.disc_common_input(spec, obs[:-1, f], obs[1:, f]))
            common_w.append(torch.full((T - 1,), weight / (T - 1) / F))
            bc_obs.append(obs[:-1, f])
            bc_target.append(torch.from_numpy(qpos[1:, f, feat.QPOS_JOINTS_START :]).float())
        inter_w.append(torch.full((T - 1,), weight / (T - 1)))
        pool_pq.append(qpos)
        pool_pv.append(qvel)
        pool_pw.append(np.full(T, weight / T))
        distances.append(feat.root_distance(raw, opp)[:, 0].numpy())
        facings.append(feat.facing_cos(raw, opp).numpy())

    def cat_np(xs, shape):
        return np.concatenate(xs) if xs else np.zeros(shape)

    pool = ResetPool(
        single_qpos=cat_np(pool_sq, (0, spec.qpos_size)),
        single_qvel=cat_np(pool_sv, (0, spec.qvel_size)),
        single_w=cat_np(pool_sw, (0,)),
        pair_qpos=cat_np(pool_pq, (0, F, spec.qpos_size)),
        pair_qvel=cat_np(pool_pv, (0, F, spec.qvel_size)),
        pair_w=cat_np(pool_pw, (0,)),
        single_next=cat_np(pool_sn, (0,)).astype(np.int64),
    )
    if len(pool.single_w) == 0:  # no single-actor clips: single resets come from the pair actors
        pool.single_qpos = pool.pair_qpos.reshape(-1, spec.qpos_size)
        pool.single_qvel = pool.pair_qvel.reshape(-1, spec.qvel_size)
        pool.single_w = np.repeat(pool.pair_w, F)
        pool.single_next = None
    if not interaction[0]:
        raise ValueError(
            "the interaction set is empty: the interaction discriminators have no data"
        )
    data = DemoData(
        pool=pool,
        common=torch.cat(common),
        common_w=torch.cat(common_w),
        interaction=[torch.cat(x) for x in interaction],
        interaction_w=torch.cat(inter_w),
        single_self=torch.cat(single_self) if single_self else torch.zeros(0, spec.self_size),
        pair_distance_m=np.concatenate(distances),
        pair_facing_cos=np.concatenate(facings),
        bc_obs=torch.cat(bc_obs),
        bc_target=torch.cat(bc_target),
        summary={},
    )
    data.summary = {
        "single_clips": len(single_set),
        "pair_clips": len(pair_set),
        "common_samples": int(data.common.shape[0]),
        "interaction_samples": int(data.interaction[0].shape[0]),
        "single_seconds": float(sum(c.duration_s for c, _ in single_set)),
        "pair_seconds": float(sum(p.duration_s for p, _ in pair_set)),
    }
    for name, t in [("common", data.common)] + [
        (f"int_{i}", x) for i, x in enumerate(data.interaction)
    ]:
        if not torch.isfinite(t).all():
            raise ValueError(f"motion data gives non-finite {name} discriminator samples")
    return data


# ---------------------------------------------------------------------------------------------
# Sources: the project's datasets, or synthetic clips for tests
# ---------------------------------------------------------------------------------------------


def load_sets(source: str, seed: int = 0):
    """(single_set, pair_set) lists of (clip, weight) from 'dataset' or 'synthetic'."""
    if source == "synthetic":
        return synthetic_sets(seed)
    from aip.motion import dataset

    try:
        single, pairs = dataset.load_single_set(), dataset.load_pair_set()
    except FileNotFoundError:
        single, pairs = [], []
    if not single or not pairs:
        build = getattr(dataset, "build", None)
        if build is None:
            raise FileNotFoundError(
                "the motion dataset cache is empty and aip.motion.dataset has no build()"
            )
        build(sheets=False)
        single, pairs = dataset.load_single_set(), dataset.load_pair_set()
    return single, pairs


def synthetic_sets(seed: int = 0, num_clips: int = 3, seconds: float = 4.0, fps: float = 30.0):
    """Made-up boxing-like clips: the guard pose with smooth joint oscillation, a gentle sway,
    and pairs facing each other at 1.2-1.6 m. Deterministic in seed. For tests only."""
    from aip import character, names
    from aip.motion.clip import MotionClip, PairClip

    rng = np.random.default_rng(seed)
    T = int(seconds * fps) + 1
    t = np.arange(T) / fps
    guard = np.array(character.guard_hinges())
    z0 = character.stand_height()
    arm = np.array(["shoulder" in j or "elbow" in j for j in names.JOINTS], dtype=float)

    def actor(x: float, yaw: float, name: str) -> MotionClip:
        freq = rng.uniform(0.6, 1.4, size=len(guard))
        phase = rng.uniform(0, 2 * math.pi, size=len(guard))
        amp = 0.25 * arm + 0.04
        hinges = guard + amp * np.sin(2 * math.pi * freq * t[:, None] + phase)
        lo = np.array([character.joint_range_rad(j)[0] for j in names.JOINTS])
        hi = np.array([character.joint_range_rad(j)[1] for j in names.JOINTS])
        hinges = np.clip(hinges, lo, hi)
        sway = 0.05 * np.sin(2 * math.pi * 0.5 * t + rng.uniform(0, 6))
        yaw_t = yaw + 0.1 * np.sin(2 * math.pi * 0.3 * t)
        qpos = np.zeros((T, 7 + len(guard)))
        qpos[:, 0] = x + sway * math.cos(yaw)
        qpos[:, 1] = sway * math.sin(yaw)
        qpos[:, 2] = z0
        qpos[:, 3] = np.cos(yaw_t / 2)
        qpos[:, 6] = np.sin(yaw_t / 2)
        qpos[:, 7:] = hinges
        return MotionClip(name, fps, qpos, {"synthetic": True})

    single = [
        (actor(0.0, rng.uniform(-3, 3), f"synthetic_single_{i}"), 1.0) for i in range(num_clips)
    ]
    pairs = []
    for i in range(num_clips):
        half = rng.uniform(0.6, 0.8)
        a, b = (
            actor(-half, 0.0, f"synthetic_pair_{i}_red"),
            actor(half, math.pi, f"synthetic_pair_{i}_blue"),
        )
        pairs.append((PairClip(f"synthetic_pair_{i}", fps, (a, b), {"synthetic": True}), 1.0))
    return single, pairs
