"""Both boxers of the arena tracking reference clips: the tracker's training environment.

The physics, raw state and fall rule are the arena environment's (`aip.env.ArenaEnv`, used here
for its batched MuJoCo copies); this module adds what tracking needs:

    env = TrackerEnv(cfg, model, library)
    state = env.reset(seed)                  # every fighter at a drawn reference frame
    state = env.step(actions)                # (N, F, A) normalised residuals

    state.raw, state.ref      what the tracker acts on next: RawState (N, F, ...) and the
                              reference frames at the offsets, (N, F, R, 35) world
    state.next_raw, next_ref  the state each fighter reached and the reference it then had,
                              before any reset (for bootstrapping truncated episodes)
    state.reward (N, F), state.terms {term: (N, F)}, state.terminated / truncated / done (N, F)

Each fighter has an episode of its own: it starts at a drawn frame of a drawn clip (reference
state initialisation, with velocity noise), placed `opponent_distance_m` from the other boxer
and facing it, and ends when its clip ends or `episode_s` passes (truncated), or when it falls or
a body drifts past `max_body_error_m` (terminated). The other boxer keeps going, so gloves of a
boxer tracking a punch land on one tracking something else. Pushes: with `push_prob` per policy
step a fighter's torso or pelvis gets a horizontal impulse from `push_impulse_ns`, in a random
direction, delivered over one policy step.

With `command_frac`, that share of the episodes follows the runtime's clip player driven by a
command player instead of a data clip (aip.tracker.commanded): the fighter starts at the stand
keyframe, as the player's boxer does, and the episode ends only by the clock or a lost track.

`make_tracker_env` picks the backend of `sim.backend`: this class (classic MuJoCo on the CPU) or
aip.tracker.warp.WarpTrackerEnv (MuJoCo Warp: the physics and the rules on the device, the
reference bookkeeping here, shared through the methods below).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import torch

from aip import features as feat
from aip import names, xp
from aip.config import TrainConfig
from aip.env import BAD_STATE_WARNINGS, ArenaEnv, ResetPool, heading_np, place
from aip.features import RawState
from aip.tracker import reward as rw
from aip.tracker.commanded import CommandedReferences
from aip.tracker.features import TrackerSpec, residual_to_ctrl
from aip.tracker.reference import PLACE_SIZE, ReferenceLibrary
from aip.tracker.starts import StartSampler


@dataclass
class TrackState:
    raw: RawState
    ref: torch.Tensor
    next_raw: RawState
    next_ref: torch.Tensor
    reward: torch.Tensor
    terms: dict[str, torch.Tensor]
    terminated: torch.Tensor
    truncated: torch.Tensor
    done: torch.Tensor
    episode_steps: torch.Tensor  # (N, F) steps of the episodes that ended here (0 elsewhere)
    body_error_m: torch.Tensor  # (N, F, B) body-position error, each body relative to its root
    root_drift_m: torch.Tensor  # (N, F) horizontal root distance from the reference's
    fell: torch.Tensor  # (N, F) the fall rule ended the episode (not the drift rule)
    sim_failed: torch.Tensor  # (N,)


def pool_of(lib: ReferenceLibrary) -> ResetPool:
    """A reset pool for the arena environment (it is only used for its physics here)."""
    F = len(names.FIGHTERS)
    return ResetPool(
        lib.qpos, lib.qvel, lib.weight,
        np.zeros((0, F, lib.qpos.shape[1])), np.zeros((0, F, lib.qvel.shape[1])), np.zeros(0),
    )  # fmt: skip


def make_tracker_env(cfg: TrainConfig, model: mujoco.MjModel, lib: ReferenceLibrary, device="cpu") -> TrackerEnv:
    """The tracker env of cfg.sim.backend: TrackerEnv (classic MuJoCo) or, for 'warp',
    aip.tracker.warp.WarpTrackerEnv on `device` (the run's torch device)."""
    if cfg.sim.backend == "warp":
        from aip.tracker.warp import WarpTrackerEnv

        return WarpTrackerEnv(cfg, model, lib, device)
    return TrackerEnv(cfg, model, lib)


class TrackerEnv:
    def __init__(self, cfg: TrainConfig, model: mujoco.MjModel, lib: ReferenceLibrary):
        self.cfg, self.model, self.lib = cfg, model, lib
        t = cfg.tracker
        self.tspec = TrackerSpec(tuple(t.ref_offsets_steps), t.residual_scale_rad)
        self.arena = self._make_arena(cfg, model, pool_of(lib))
        a = self.arena
        self.spec = a.spec
        self.num_envs, self.num_fighters, self.act_size = a.num_envs, a.num_fighters, a.act_size
        self.substeps = a.substeps
        self.dt = cfg.derived.policy_dt_s
        N, F = self.num_envs, self.num_fighters
        self.frame = np.zeros((N, F), dtype=np.int64)
        self.place = np.zeros((N, F, PLACE_SIZE))
        self.steps = np.zeros((N, F), dtype=np.int64)
        self.rng = np.random.default_rng(cfg.run.seed)
        ok = lib.remaining(np.arange(lib.num_frames)) >= min(t.min_frames_left, lib.clip_len.max() - 1)
        # "clip": each clip as likely as its weight says; "duration": each clip by its weight
        # times its length, so that every second of the data is as likely as every other
        per_frame = lib.weight * (lib.clip_len[lib.clip_of] if t.reset_weighting == "duration" else 1.0)
        self.starts = StartSampler(
            lib, np.where(ok, per_frame, 0.0), t.hard_start_frac, max(1, round(t.hard_start_lead_s * cfg.sim.policy_hz))
        )
        self._key_rows = a.spec.key_body_ids
        self._roots = a._body_idx[:, 0]
        self._push_bodies = np.array(
            [[a.layout.fighters[f].body_ids[names.BODIES.index(b)] for b in names.TORSO_BODIES] for f in range(F)]
        )
        self.cmd = None
        if t.command_frac > 0:
            self.cmd = CommandedReferences(
                model, a.layout, t.command_clips, t.command_players, model.opt.timestep, a.substeps,
                self.tspec.ref_offsets, N, F,
            )  # fmt: skip
        self.sim_failures = 0
        self.pushes = 0
        self.holds = 0  # fighter-steps in which hold_within moved a reference

    def _make_arena(self, cfg: TrainConfig, model: mujoco.MjModel, pool: ResetPool) -> ArenaEnv:
        """The arena the episodes' physics runs in: classic MuJoCo (the warp env overrides it)."""
        return ArenaEnv(cfg, model, pool, names)

    # --- the reference ---------------------------------------------------------------------

    def reference(self, ids: np.ndarray | None = None) -> torch.Tensor:
        """(n, F, R, 35) world reference frames at the offsets, for copies ids (default all)."""
        return torch.from_numpy(self._reference_np(ids)).float()

    def _reference_np(self, ids: np.ndarray | None = None) -> np.ndarray:
        """reference() on the host, float64 (the reference library's bookkeeping)."""
        rows = slice(None) if ids is None else ids
        fr, at = self.frame[rows], self.place[rows]
        idx = self.lib.ahead(fr.reshape(-1), self.tspec.ref_offsets).reshape(fr.shape + (-1,))
        at_r = np.broadcast_to(at[:, :, None, :], idx.shape + (PLACE_SIZE,))
        out = self.lib.placed_qpos(idx, at_r)
        if self.cmd is not None:
            on = self.cmd.active[rows]
            out[on] = self.cmd.frames[rows][on]
        return out

    def reference_now(self, ids: np.ndarray) -> rw.Sample:
        """The reference at the current frame of every fighter of copies ids, flattened (n*F)."""
        fr = self.frame[ids].reshape(-1)
        at = self.place[ids].reshape(-1, PLACE_SIZE)
        lib = self.lib
        out = rw.Sample(
            qpos=lib.placed_qpos(fr, at),
            qvel=lib.placed_qvel(fr, at),
            xpos=lib.placed_points(lib.xpos[fr], at),
            com=lib.placed_points(lib.com[fr][:, None], at)[:, 0],
        )
        if self.cmd is not None:
            on = self.cmd.active[ids].reshape(-1)
            if on.any():
                rows = np.stack(np.nonzero(self.cmd.active[ids]), -1)
                rows[:, 0] = np.asarray(ids)[rows[:, 0]]
                got = self.cmd.sample(rows)
                for k in ("qpos", "qvel", "xpos", "com"):
                    getattr(out, k)[on] = getattr(got, k)
        return out

    def simulated(self, ids: np.ndarray) -> rw.Sample:
        a = self.arena
        return rw.Sample(
            qpos=a.qpos[ids][:, a._qpos_idx].reshape(-1, a._qpos_idx.shape[1]),
            qvel=a.qvel[ids][:, a._qvel_idx].reshape(-1, a._qvel_idx.shape[1]),
            xpos=a.xpos[ids][:, a._body_idx].reshape(-1, a._body_idx.shape[1], 3),
            com=a.subtree_com[ids][:, self._roots].reshape(-1, 3),
        )

    # --- resets ----------------------------------------------------------------------------

    def reset_fighters(self, envs: np.ndarray, fighters: np.ndarray, frames: np.ndarray | None = None) -> None:
        """Fresh episodes for fighter fighters[i] of copy envs[i], placed at a drawn distance from
        the other boxer, facing it: at a drawn frame (or frames[i]) of the library, or, drawn with
        tracker.command_frac when frames is None, at the stand keyframe under a command player.
        Other fighters are untouched."""
        if not len(envs):
            return
        qpos, qvel, commanded = self._draw_starts(envs, fighters, frames)
        self._write_fighters(envs, fighters, qpos, qvel)
        self._start_commanded(envs, fighters, qpos, commanded)

    def _other_xy(self, envs: np.ndarray, other: np.ndarray) -> np.ndarray:
        """(n, 2) root xy of fighter other[i] of copy envs[i] now."""
        a = self.arena
        q_all = a.qpos[envs]
        other_q = q_all[np.arange(len(envs))[:, None], a._qpos_idx[other]]  # (n, 35)
        return other_q[:, 0:2]

    def _draw_starts(
        self, envs: np.ndarray, fighters: np.ndarray, frames: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The fresh episodes' draws (host, both backends): their states (n, 35), (n, 34) and
        which are commanded (n,); the episodes' frames, placements and clocks are set."""
        a, t, rng, lib = self.arena, self.cfg.tracker, self.rng, self.lib
        n = len(envs)
        commanded = np.zeros(n, dtype=bool)
        if self.cmd is not None and frames is None:
            commanded = rng.random(n) < t.command_frac
        frames = self.starts.draw(self.rng, n) if frames is None else np.asarray(frames)
        other_xy = self._other_xy(envs, 1 - fighters)
        dist = rng.uniform(*t.opponent_distance_m, n)
        bearing = rng.uniform(-np.pi, np.pi, n)
        xy = other_xy + dist[:, None] * np.stack([np.cos(bearing), np.sin(bearing)], -1)
        facing = bearing + np.pi  # toward the other boxer
        yaw = facing - heading_np(lib.qpos[frames, 3:7])
        at = np.concatenate([yaw[:, None], xy, lib.qpos[frames, 0:2]], -1)
        qpos = lib.placed_qpos(frames, at)
        qvel = lib.placed_qvel(frames, at)
        if commanded.any():
            key = self.model.key_qpos[0] if self.model.nkey else self.model.qpos0
            stand = key[a._qpos_idx[fighters[commanded]]]
            turn = facing[commanded] - heading_np(stand[:, 3:7])
            qpos[commanded], qvel[commanded] = place(
                stand, np.zeros((len(stand), qvel.shape[1])), turn, xy[commanded], stand[:, 0:2]
            )
        qvel = qvel + rng.normal(0.0, t.start_qvel_noise, qvel.shape)
        self.frame[envs, fighters] = frames
        self.place[envs, fighters] = at
        self.steps[envs, fighters] = 0
        return qpos, qvel, commanded

    def _write_fighters(self, envs: np.ndarray, fighters: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Fighter fighters[i] of copy envs[i] to state qpos[i], qvel[i], its PD targets on its pose."""
        a = self.arena
        # row by row: a copy may reset both of its fighters
        for f in range(self.num_fighters):
            sel = fighters == f
            if not sel.any():
                continue
            c = envs[sel]
            rq, rv, rc = a.qpos[c], a.qvel[c], a.ctrl[c]
            rq[:, a._qpos_idx[f]] = qpos[sel]
            rv[:, a._qvel_idx[f]] = qvel[sel]
            lo, hi = a.layout.fighters[f].ctrl_low, a.layout.fighters[f].ctrl_high
            rc[:, a._act_idx[f]] = np.clip(qpos[sel, feat.QPOS_JOINTS_START :], lo, hi)
            a.qpos[c], a.qvel[c], a.ctrl[c] = rq, rv, rc
        touched = np.unique(envs)
        a.batch.forward(touched, stage=mujoco.mjtStage.mjSTAGE_VEL)

    def _start_commanded(self, envs: np.ndarray, fighters: np.ndarray, qpos: np.ndarray, commanded: np.ndarray) -> None:
        """The clip players of the fresh episodes drawn commanded start where their bodies stand
        (their first tick and peek); the others stop (host, both backends)."""
        if self.cmd is None:
            return
        rng = self.rng
        started = []
        for i in range(len(envs)):
            e, f = int(envs[i]), int(fighters[i])
            if not commanded[i]:
                self.cmd.stop(e, f)
                continue
            self.cmd.start(e, f, qpos[i], int(rng.integers(1 << 30)))
            started.append((e, f))
        if started:  # the first tick of each, then one peek for all
            rows = np.array(started)
            me, opp = self._root_pairs(rows)
            for i, (e, f) in enumerate(started):
                self.cmd.tick(e, f, me[i], opp[i])
            self.cmd.peek(rows)

    def _root_pairs(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The root qpos (k, 7) of fighter f of copy e of (e, f) rows (k, 2) and of the other boxer."""
        a = self.arena
        e, f = rows[:, 0], rows[:, 1]
        q, at = a.qpos[e], np.arange(len(rows))[:, None]
        return q[at, a._qpos_idx[f][:, 0:7]], q[at, a._qpos_idx[1 - f][:, 0:7]]

    def _body_xy(self, ids: np.ndarray) -> np.ndarray:
        """(n, F, 2) every fighter's root xy of copies ids now."""
        a = self.arena
        return a.qpos[ids][:, a._qpos_idx[:, 0:2]]

    def hold_within(self, ids: np.ndarray) -> None:
        """Move the references along the floor so that each root stands at most
        tracker.hold_within_m from its body's (the runtime's clip player does the same for a
        pushed body: Puppet::hold_within); 0: off."""
        most = self.cfg.tracker.hold_within_m
        if most <= 0:
            return
        body = self._body_xy(ids)  # (n, F, 2)
        fr, at = self.frame[ids], self.place[ids]
        ref = self.lib.placed_xy(fr, at)
        gap = ref - body
        dist = np.linalg.norm(gap, axis=-1, keepdims=True)
        far = dist > most
        if self.cmd is not None:  # commanded references hold themselves (CommandedReferences.advance)
            far &= ~self.cmd.active[ids][..., None]
        shift = np.where(far, gap * (1 - most / np.maximum(dist, 1e-12)), 0.0)
        at = at.copy()
        at[..., 1:3] -= shift
        self.place[ids] = at
        self.holds += int(far.sum())

    def reset(self, seed: int | None = None) -> TrackState:
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        a, N, F = self.arena, self.num_envs, self.num_fighters
        ids = np.arange(N)
        a.batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)
        a.qpos[ids] = np.tile(self.model.key_qpos[0] if self.model.nkey else self.model.qpos0, (N, 1))
        a.xfrc[ids] = 0.0
        a.batch.forward(ids, stage=mujoco.mjtStage.mjSTAGE_VEL)
        # fighter 0 where the keyframe put it, then fighter 1 relative to it, then 0 relative to 1
        for f in (1, 0):
            self.reset_fighters(ids, np.full(N, f))
        raw, ref = a.gather(), self.reference()
        zeros = torch.zeros(N, F)
        no = zeros.bool()
        return TrackState(
            raw, ref, raw, ref, zeros, {}, no, no, no, zeros.long(), torch.zeros(N, F, self.spec.num_bodies), zeros, no,
            torch.zeros(N, dtype=torch.bool),
        )  # fmt: skip

    # --- step ------------------------------------------------------------------------------

    def _draw_pushes(self) -> tuple[np.ndarray, ...] | None:
        """The pushes of this step, drawn (host, both backends): copy, fighter, body and the
        horizontal force's x and y, (k,) each; None: no push."""
        t = self.cfg.tracker
        if t.push_prob <= 0:
            return None
        hit = self.rng.random((self.num_envs, self.num_fighters)) < t.push_prob
        if not hit.any():
            return None
        e, f = np.nonzero(hit)
        k = len(e)
        body = self._push_bodies[f, self.rng.integers(0, self._push_bodies.shape[1], k)]
        angle = self.rng.uniform(-np.pi, np.pi, k)
        impulse = self.rng.uniform(*t.push_impulse_ns, k)
        self.pushes += k
        return e, f, body, impulse / self.dt * np.cos(angle), impulse / self.dt * np.sin(angle)

    def _push(self) -> None:
        """Zero the applied forces, then push the fighters drawn for this step."""
        a = self.arena
        a.xfrc[:] = 0.0
        drawn = self._draw_pushes()
        if drawn is None:
            return
        e, f, body, fx, fy = drawn
        for fighter in range(self.num_fighters):  # a copy appears once per fighter
            sel = f == fighter
            if not sel.any():
                continue
            x = a.xfrc[e[sel]]
            rows = np.arange(int(sel.sum()))
            x[rows, body[sel], 0] = fx[sel]
            x[rows, body[sel], 1] = fy[sel]
            a.xfrc[e[sel]] = x

    def step(
        self, actions: torch.Tensor, ref: torch.Tensor | None = None, torso_force: np.ndarray | None = None
    ) -> TrackState:
        """Residual actions (N, F, A) on the reference frames `ref` (from the last state).
        torso_force (N, F, 3): a world force on each torso for this step instead of the random
        pushes (the evaluation's push trials)."""
        a, N, F = self.arena, self.num_envs, self.num_fighters
        ids = np.arange(N)
        ref = self.reference() if ref is None else ref
        ctrl = residual_to_ctrl(
            actions.detach().cpu().float(), ref[:, :, 0], self.tspec.residual_scale_rad,
            a.ctrl_low[None], a.ctrl_high[None],
        ).numpy()  # fmt: skip
        rows = a.ctrl[ids]
        for f in range(F):
            rows[:, a._act_idx[f]] = ctrl[:, f]
        a.ctrl[ids] = rows
        if torso_force is None:
            self._push()
        else:
            x = a.xfrc[ids]
            x[:] = 0.0
            for f in range(F):
                x[:, self._push_bodies[f, names.TORSO_BODIES.index("torso")], 0:3] = torso_force[:, f]
            a.xfrc[ids] = x
        warnings_before = a.batch.warning[:, :, 1].copy()
        raised = a._physics(ids)
        failed = np.isin(ids, raised)
        failed |= (a.batch.warning[:, :, 1] > warnings_before)[:, BAD_STATE_WARNINGS].any(-1)
        failed |= ~np.isfinite(a.qpos).all(-1)
        self.sim_failures += int(failed.sum())

        self._advance_references(ids)
        next_raw = a.gather()
        sim, refs = self.simulated(ids), self.reference_now(ids)
        fell = a.fallen(ids)
        terms, reward, body_err, root_drift, terminated = self._judge(
            sim, refs, fell, failed, None if self.cmd is None else self.cmd.active
        )
        self._record_starts(failed, terminated)
        truncated = ~terminated & self._over()
        done = terminated | truncated
        next_ref = self.reference()
        episode_steps = np.where(done, self.steps, 0)

        # a failed copy's state is not usable: both of its fighters start again
        done_rows = done | failed[:, None]
        if failed.any():
            c = ids[failed]
            a.batch.reset(c, stage=mujoco.mjtStage.mjSTAGE_NONE)
            a.qpos[c] = np.tile(self.model.key_qpos[0] if self.model.nkey else self.model.qpos0, (len(c), 1))
            a.batch.forward(c, stage=mujoco.mjtStage.mjSTAGE_VEL)
        e, f = np.nonzero(done_rows)
        self.reset_fighters(e, f)
        raw = a.gather() if len(e) else next_raw
        ref_out = next_ref
        if len(e):  # only the copies that reset have new references
            touched = np.unique(e)
            ref_out = next_ref.clone()
            ref_out[touched] = self.reference(touched)
        t = lambda x: torch.from_numpy(np.asarray(x))  # noqa: E731
        return TrackState(
            raw=raw, ref=ref_out, next_raw=next_raw, next_ref=next_ref,
            reward=t(reward).float(), terms={k: t(v.reshape(N, F)).float() for k, v in terms.items()},
            terminated=t(terminated), truncated=t(truncated), done=t(done_rows),
            episode_steps=t(episode_steps), body_error_m=t(body_err).float(),
            root_drift_m=t(root_drift).float(), fell=t(fell & ~failed[:, None]), sim_failed=t(failed),
        )  # fmt: skip

    # --- the parts of a step both backends share ----------------------------------------------

    def _advance_references(self, ids: np.ndarray) -> None:
        """After the physics (host): the references move on one frame (clips that ended hold
        their last frame), the episodes' clocks tick, the hold, the commanded clip players' step."""
        N, F = self.num_envs, self.num_fighters
        left = self.lib.remaining(self.frame.reshape(-1)).reshape(N, F)
        self.frame += (left > 0).astype(np.int64)
        self.steps += 1
        self.hold_within(ids)
        if self.cmd is not None and self.cmd.active.any():
            rows = np.stack(np.nonzero(self.cmd.active), -1)
            me, opp = self._root_pairs(rows)
            self.holds += int(self.cmd.advance(rows, me, opp, self.cfg.tracker.hold_within_m).sum())

    def _judge(self, sim: rw.Sample, refs: rw.Sample, fell, failed, commanded):
        """The tracker's rules on a step's samples (numpy, or tensors on the warp backend's
        device: the same code through aip.xp): the reward and its terms, the body errors (N, F, B),
        root drifts (N, F) and terminations (N, F: a fall, a lost track or a failed copy).
        commanded (N, F): the fighters on commanded episodes (None: no command players)."""
        t, N, F = self.cfg.tracker, self.num_envs, self.num_fighters
        terms = rw.reward_terms(sim, refs, self._key_rows, t)
        reward = rw.total_reward(terms, t).reshape(N, F)
        drift = xp.amax(rw.body_drift(sim.xpos, refs.xpos), -1).reshape(N, F)
        body_err = rw.body_pose_error(sim.xpos, refs.xpos).reshape(N, F, -1)
        root_drift = xp.norm(sim.qpos[:, 0:2] - refs.qpos[:, 0:2]).reshape(N, F)
        lost = drift > t.max_body_error_m
        if commanded is not None and t.command_loss == "pose":
            # commanded: the pose relative to the root (a lag behind the clip's heading and the
            # held root is the runtime's, to recover from, not an end)
            pose_lost = xp.amax(body_err, -1) > t.max_body_error_m
            lost = xp.ns(lost).where(commanded, pose_lost, lost)
        terminated = fell | lost | failed[:, None]
        return terms, reward, body_err, root_drift, terminated

    def _record_starts(self, failed: np.ndarray, terminated: np.ndarray) -> None:
        """The start sampler's visits and losses of the fighters on data clips (host)."""
        N, F = self.num_envs, self.num_fighters
        on_clip = np.broadcast_to(~failed[:, None], (N, F))
        if self.cmd is not None:
            on_clip = on_clip & ~self.cmd.active
        self.starts.record(self.frame[on_clip], terminated[on_clip])

    def _over(self) -> np.ndarray:
        """(N, F) episodes whose clip or clock has run out (truncated unless terminated; host)."""
        N, F = self.num_envs, self.num_fighters
        clip_over = self.lib.remaining(self.frame.reshape(-1)).reshape(N, F) == 0
        if self.cmd is not None:
            clip_over &= ~self.cmd.active  # a command player plays on until the clock ends it
        return clip_over | (self.steps >= self.cfg.derived.episode_steps)

    # --- resume ----------------------------------------------------------------------------

    def state_dict(self) -> dict:
        return {
            "arena": self.arena.state_dict(),
            "frame": self.frame.copy(),
            "place": self.place.copy(),
            "steps": self.steps.copy(),
            "rng": self.rng.bit_generator.state,
            "sim_failures": self.sim_failures,
            "pushes": self.pushes,
            "starts": self.starts.state_dict(),
            "commanded": None if self.cmd is None else self.cmd.state_dict(),
        }

    def load_state_dict(self, state: dict) -> None:
        self.arena.load_state_dict(state["arena"])
        self.frame[:] = state["frame"]
        self.place[:] = state["place"]
        self.steps[:] = state["steps"]
        self.rng.bit_generator.state = state["rng"]
        self.sim_failures = state["sim_failures"]
        self.pushes = state["pushes"]
        if "starts" in state:  # checkpoints before the start sampler draw plainly until they learn again
            self.starts.load_state_dict(state["starts"])
        if self.cmd is not None and state.get("commanded") is not None:
            self.cmd.load_state_dict(state["commanded"])

