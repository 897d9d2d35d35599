"""The tracker's episodes on MuJoCo Warp (`sim.backend = "warp"`, `run.kind = "tracker"`): the
physics of every arena copy on the device of `run.device` (aip.warp_env.WarpArenaEnv), the
tracker's rules run there on torch tensors, the reference bookkeeping on the host.

`WarpTrackerEnv` is a TrackerEnv (aip.tracker.env) with the same contract (reset, step,
reset_fighters, state_dict), its TrackState's tensors on the device. What runs where:

- device: the residual PD targets (`residual_to_ctrl`), the physics, the failure check, the
  simulated side of the reward (poses, hinge rates, body positions, centre of mass), the reward
  and its terms, the body errors, root drift, falls (`aip.env.lowest_point`), lost tracks and
  terminations: the CPU backend's functions (aip.tracker.reward, TrackerEnv._judge) on torch
  through aip.xp.
- host, shared with the CPU backend and with its generator (the same draws on the same seeds):
  the reference library's frame indices and placements, the hold within reach of the body, the
  commanded episodes' clip and command players (aip.tracker.commanded), the start sampler, the
  draws of resets (reference-state initialisation) and pushes, the episode clocks. The reference
  poses are computed here in float64 and sent in float32.

Per policy step, two read-backs (the host waits for the device): every fighter's root (N x F x 7
floats) with the failed copies and the overflow flag after the physics (the hold and the clip
players move from the roots; without either, this one joins the next), then the terminations
(N x F bytes as floats). Host->device copies, none waited for: the references (the frame now for
the reward, the frames at the offsets for the next observation, the episode-over mask and
clocks) each step, the pushes in steps with one, the fresh episodes' states and references in
steps with a reset. The host keeps the roots it read (and those it wrote at resets) for the next
resets' placements.
"""

from __future__ import annotations

import mujoco
import numpy as np
import torch

from aip import features as feat
from aip import names
from aip.config import ConfigError, TrainConfig
from aip.env import ResetPool
from aip.tracker import reward as rw
from aip.tracker.env import TrackerEnv, TrackState
from aip.tracker.features import residual_to_ctrl
from aip.tracker.reference import ReferenceLibrary
from aip.warp_env import MAX_VALUE, WarpArenaEnv


class WarpTrackerEnv(TrackerEnv):
    def __init__(self, cfg: TrainConfig, model: mujoco.MjModel, lib: ReferenceLibrary, device="cpu"):
        self.device = torch.device(device)
        super().__init__(cfg, model, lib)
        a, dev = self.arena, self.device
        self._key_rows = torch.as_tensor(self._key_rows, device=dev)  # an index tensor for the reward
        self._root_bodies = torch.as_tensor(self._roots, device=dev)
        self._root_cols = a._idx["qpos"][:, 0:7]  # (F, 7) every root's qpos columns
        key = model.key_qpos[0] if model.nkey else model.qpos0
        self._key_dev = torch.as_tensor(key, device=dev, dtype=torch.float32)
        self._key_roots = key[a._qpos_idx[:, 0:7]]  # (F, 7)
        # every fighter's root qpos (N, F, 7) on the host: as read back after the last physics,
        # and as written at resets since (the next resets are placed from it)
        self._root_qpos = np.tile(self._key_roots, (self.num_envs, 1, 1))

    def _make_arena(self, cfg: TrainConfig, model: mujoco.MjModel, pool: ResetPool) -> WarpArenaEnv:
        return WarpArenaEnv(cfg, model, pool, names, self.device)

    # --- the host's view of the roots --------------------------------------------------------

    def _other_xy(self, envs: np.ndarray, other: np.ndarray) -> np.ndarray:
        return self._root_qpos[envs, other, 0:2]

    def _body_xy(self, ids: np.ndarray) -> np.ndarray:
        return self._root_qpos[ids][..., 0:2]

    def _root_pairs(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        e, f = rows[:, 0], rows[:, 1]
        return self._root_qpos[e, f], self._root_qpos[e, 1 - f]

    def _read_state(self, overflow: torch.Tensor, failed: torch.Tensor, *more: torch.Tensor) -> list[np.ndarray]:
        """Read back the overflow flag, the failed copies, every root and `more`, in one copy: stop
        on an overflow, count the failures, keep the roots; answers failed (N,) and `more`."""
        a = self.arena
        back = a.read_back(overflow[None], failed, a.qpos[:, self._root_cols], *more)
        if back[0][0]:
            raise ConfigError(a._overflow_message())
        self._root_qpos[:] = back[2]
        failed_h = back[1].astype(bool)
        self.sim_failures += int(failed_h.sum())
        return [failed_h, *back[3:]]

    # --- the reference and the simulated sample ----------------------------------------------

    def reference(self, ids: np.ndarray | None = None) -> torch.Tensor:
        return self.arena.send(self._reference_np(ids))[0]

    def simulated(self, ids: np.ndarray | None = None, raw=None) -> rw.Sample:
        """The reward's simulated side of every copy, on the device (raw: the gathered state)."""
        if ids is not None and len(ids) != self.num_envs:
            raise ValueError("sim.backend = 'warp' judges every copy at once (ids must be every copy)")
        a = self.arena
        raw = a.gather() if raw is None else raw
        return rw.Sample(
            qpos=raw.qpos.reshape(-1, raw.qpos.shape[-1]),
            qvel=raw.qvel.reshape(-1, raw.qvel.shape[-1]),
            xpos=raw.xpos.reshape(-1, raw.xpos.shape[-2], 3),
            com=a.subtree_com[:, self._root_bodies].reshape(-1, 3),
        )

    # --- resets ------------------------------------------------------------------------------

    def _write_fighters(self, envs: np.ndarray, fighters: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        self._write_starts(envs, fighters, qpos, qvel)

    def _write_starts(self, envs, fighters, qpos, qvel, *extra) -> list[torch.Tensor]:
        """Fighter fighters[i] of copy envs[i] to qpos[i], qvel[i], its PD targets on its pose,
        in one host->device copy with the arrays `extra` (answered on the device)."""
        a, i = self.arena, self.arena._idx
        self._root_qpos[envs, fighters] = qpos[:, 0:7]
        e, f, q, v, *rest = a.send(envs, fighters, qpos, qvel, *extra)
        e, f = e.long()[:, None], f.long()
        a.qpos[e, i["qpos"][f]] = q
        a.qvel[e, i["qvel"][f]] = v
        a.ctrl[e, i["act"][f]] = torch.clamp(q[:, feat.QPOS_JOINTS_START :], a.ctrl_low[f], a.ctrl_high[f])
        a._on_warp(a._poses_now)
        return rest

    def _reset_copies(self, rows: torch.Tensor) -> None:
        """Copies rows (bool (N,)) as mj_resetData leaves them, qpos at the keyframe (the CPU
        backend's batch.reset and keyframe)."""
        a = self.arena
        a._reset_warp_state(rows)
        a.qpos[rows] = self._key_dev
        a.qvel[rows] = 0.0
        a.ctrl[rows] = 0.0

    def reset(self, seed: int | None = None) -> TrackState:
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        a, N, F, dev = self.arena, self.num_envs, self.num_fighters, self.device
        self._reset_copies(torch.ones(N, dtype=torch.bool, device=dev))
        self._root_qpos[:] = self._key_roots
        ids = np.arange(N)
        # fighter 0 where the keyframe put it, then fighter 1 relative to it, then 0 relative to 1
        for f in (1, 0):
            self.reset_fighters(ids, np.full(N, f))
        raw, ref = a.gather(), self.reference()
        zeros = torch.zeros(N, F, device=dev)
        no = zeros.bool()
        return TrackState(
            raw, ref, raw, ref, zeros, {}, no, no, no, zeros.long(), torch.zeros(N, F, self.spec.num_bodies, device=dev),
            zeros, no, torch.zeros(N, dtype=torch.bool, device=dev),
        )  # fmt: skip

    # --- step --------------------------------------------------------------------------------

    def _push(self) -> None:
        """Zero the applied forces, then push the fighters drawn for this step (drawn on the
        host, one copy to the device)."""
        a = self.arena
        a.xfrc.zero_()
        drawn = self._draw_pushes()
        if drawn is None:
            return
        e, _, body, fx, fy = drawn
        e, body, fx, fy = a.send(e, body, fx, fy)
        e, body = e.long(), body.long()
        a.xfrc[e, body, 0] = fx  # one row per pushed fighter: its own bodies
        a.xfrc[e, body, 1] = fy

    def step(
        self, actions: torch.Tensor, ref: torch.Tensor | None = None, torso_force: np.ndarray | None = None
    ) -> TrackState:
        a, N, F, dev = self.arena, self.num_envs, self.num_fighters, self.device
        ids = np.arange(N)
        t = self.cfg.tracker
        ref = self.reference() if ref is None else ref.to(dev)
        ctrl = residual_to_ctrl(
            actions.detach().to(dev).float(), ref[:, :, 0], self.tspec.residual_scale_rad,
            a.ctrl_low[None], a.ctrl_high[None],
        )  # fmt: skip
        a.ctrl[:, a._idx["act"]] = ctrl
        if torso_force is None:
            self._push()
        else:
            a.xfrc.zero_()
            (force,) = a.send(torso_force)
            torso = names.TORSO_BODIES.index("torso")
            for f in range(F):
                a.xfrc[:, int(self._push_bodies[f, torso]), 0:3] = force[:, f]
        a._physics_all()
        a._overflow |= a.wdata_overflow()
        q, v, acc = a.qpos, a.qvel, a.qacc
        failed = ~(
            (q.abs() <= MAX_VALUE).all(-1) & (v.abs() <= MAX_VALUE).all(-1) & (acc.abs() <= MAX_VALUE).all(-1)
        )  # NaN compares false: not finite is failed too
        overflow = (a._overflow & a._capacity_mask).any()
        # the roots now, for the hold and the clip players (otherwise they come with the flags)
        early = t.hold_within_m > 0 or self.cmd is not None
        if early:
            (failed_h,) = self._read_state(overflow, failed)

        next_raw = a.gather()
        sim = self.simulated(raw=next_raw)
        fell = a.fallen()
        # the references move on (host), then one copy of what the rules need of them
        self._advance_references(ids)
        refs = self.reference_now(ids)
        commanded = self.cmd.active if self.cmd is not None else np.zeros((N, F), dtype=bool)
        *now, over, steps, commanded_d, next_ref = a.send(
            refs.qpos, refs.qvel, refs.xpos, refs.com, self._over(), self.steps, commanded, self._reference_np()
        )
        terms, reward, body_err, root_drift, terminated = self._judge(
            sim, rw.Sample(*now), fell, failed, None if self.cmd is None else commanded_d.bool()
        )
        truncated = ~terminated & over.bool()
        done = terminated | truncated
        episode_steps = torch.where(done, steps.long(), 0)

        # the terminations to the host: the start sampler and the resets are drawn there
        if early:
            (term_h,) = self.arena.read_back(terminated)
        else:
            failed_h, term_h = self._read_state(overflow, failed, terminated)
        term_h = term_h.astype(bool)
        self._record_starts(failed_h, term_h)
        done_h = term_h | self._over() | failed_h[:, None]  # the truncated ones are over
        if failed_h.any():  # a failed copy's state is not usable: both of its fighters start again
            self._reset_copies(failed)
            self._root_qpos[failed_h] = self._key_roots
        e, f = np.nonzero(done_h)
        raw, ref_out = next_raw, next_ref
        if len(e):
            qpos, qvel, started = self._draw_starts(e, f)
            self._root_qpos[e, f] = qpos[:, 0:7]
            self._start_commanded(e, f, qpos, started)
            touched = np.unique(e)
            fresh, at = self._write_starts(e, f, qpos, qvel, self._reference_np(touched), touched)
            raw = a.gather()
            ref_out = next_ref.clone()
            ref_out[at.long()] = fresh
        return TrackState(
            raw=raw, ref=ref_out, next_raw=next_raw, next_ref=next_ref,
            reward=reward.float(), terms={k: x.reshape(N, F).float() for k, x in terms.items()},
            terminated=terminated, truncated=truncated, done=done | failed[:, None],
            episode_steps=episode_steps, body_error_m=body_err.float(), root_drift_m=root_drift.float(),
            fell=fell & ~failed[:, None], sim_failed=failed,
        )  # fmt: skip

    # --- resume ------------------------------------------------------------------------------

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        a = self.arena
        (self._root_qpos[:],) = a.read_back(a.qpos[:, self._root_cols])
