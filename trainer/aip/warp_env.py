"""The arena on MuJoCo Warp (`sim.backend = "warp"`): every copy stepped at once on the device of
`run.device` (a GPU; Warp's CPU device for tests), the rules run on torch tensors there.

The contract is `aip.env.ArenaEnv`'s (reset, step, raw state with the fighter axis, auto-reset,
state_dict); `WarpArenaEnv` is an ArenaEnv whose arrays are torch views of MuJoCo Warp's data:

- physics: `substeps` x `mujoco_warp.step`, then the kinematics and subtree centres of mass at the
  new state (what the CPU backend's forward stage gives); one CUDA graph on a GPU.
- rules: falls (`aip.env.lowest_point`), hits and strikes (`aip.strikes`) and the task terms are
  the CPU backend's functions, run on torch tensors (`aip.xp`).
- resets are drawn with the CPU backend's sampler and generator (identical resets on the same
  seeds) and written on the device; the step reads back one small array per policy step (which
  copies ended, and whether a capacity overflowed).
- contact and constraint capacities per copy from the arena (`capacities`), or from
  `sim.warp_nconmax` / `sim.warp_njmax`; an overflow ends the run with the key to raise.
- a copy whose state is not finite (or beyond MuJoCo's 1e10) is a failed simulation, as on the
  CPU backend: counted, terminated and reset.
- partners on the physical drive (`env.partner_frac`, aip.partner) and the acting fighter's
  balance assist (`env.partner_assist`, aip.assist): the partners' clip bookkeeping (which frame
  each plays, placement, hold-within and auto-face) stays on the host with numpy (aip.env,
  `_move_partner_targets`), from the roots read back with the step's flags; their targets go to
  the device in one copy per policy step. The help (gravity cancelled on the partner's bodies, the
  root spring, the assist) is computed by `partner.root_wrench` and `assist.balance_torque` on
  the device's tensors, written into xfrc_applied and recomputed before every physics step, as
  the CPU backend does for copies with a partner; copies without one get zero help.
- the tracked drive (aip.warp_drive): commanded and proposed fighters and tracked partners, their
  clip and command players on the host with the CPU backend's code, the tracker on the device;
  each physics step of theirs is its own launch, every root kept after it for the host's replay of
  the clip players' holds and ticks (read back with the step's flags).

Tracker runs are aip.tracker.warp's; `sim.pipeline_groups` above 1 is refused (aip.config.validate).
Warp's kernels are compiled once into `~/.cache/aip/warp` (`$AIP_CACHE/warp`).
"""

from __future__ import annotations

import os
from pathlib import Path

import mujoco
import numpy as np
import torch

from aip import assist, partner, strikes
from aip import features as feat
from aip.config import ConfigError
from aip.env import ArenaEnv, EnvState, StrikeStep, _StepHandle, lowest_point
from aip.features import RawState

# MuJoCo's bound on qpos, qvel and qacc (mjMAXVAL): beyond it a CPU copy warns and is reset
MAX_VALUE = 1e10
# overflows that drop contacts or constraint rows (solver iteration limits are not capacities)
CAPACITY_BITS = ("NEFC", "NJMAX_NNZ", "BROADPHASE", "NARROWPHASE", "CCD")
# contacts MuJoCo makes at most between a plane and each primitive shape
PLANE_CONTACTS = {
    mujoco.mjtGeom.mjGEOM_SPHERE: 1,
    mujoco.mjtGeom.mjGEOM_CAPSULE: 2,
    mujoco.mjtGeom.mjGEOM_ELLIPSOID: 1,
    mujoco.mjtGeom.mjGEOM_CYLINDER: 4,
    mujoco.mjtGeom.mjGEOM_BOX: 4,
}
DEFAULT_PLANE_CONTACTS = 4  # meshes and other shapes

_warp_ready = False


def kernel_cache_dir() -> Path:
    return Path(os.environ.get("AIP_CACHE", Path.home() / ".cache" / "aip")) / "warp"


def import_warp():
    """warp and mujoco_warp, with Warp's kernel cache under ~/.cache/aip/warp (set before init)."""
    global _warp_ready
    import warp as wp

    if not _warp_ready:
        wp.config.kernel_cache_dir = str(kernel_cache_dir())
        wp.config.log_level = wp.LOG_WARNING  # no greeting, no line per compiled module
        wp.init()
        _warp_ready = True
    import mujoco_warp as mjw

    return wp, mjw


def capacities(model: mujoco.MjModel) -> tuple[int, int]:
    """(nconmax, njmax) per arena copy sized from the arena: every colliding geom on the floor plane
    at once with its shape's most plane contacts, plus one contact per such geom for touches
    between bodies; rows: each contact's friction pyramid (or cone) rows, one per limited joint
    and tendon, six per equality constraint, one per dof with friction loss."""
    plane = model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE
    collides = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
    bodies = np.flatnonzero(collides & ~plane)
    floor = sum(PLANE_CONTACTS.get(int(model.geom_type[g]), DEFAULT_PLANE_CONTACTS) for g in bodies)
    nconmax = int(floor + len(bodies))
    condim = int(model.geom_condim[bodies].max()) if len(bodies) else 1
    elliptic = model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    rows = condim if elliptic or condim == 1 else 2 * (condim - 1)
    others = int(model.jnt_limited.sum() + model.tendon_limited.sum() + 6 * model.neq + (model.dof_frictionloss > 0).sum())
    return nconmax, nconmax * rows + others


class WarpArenaEnv(ArenaEnv):
    def __init__(self, cfg, model: mujoco.MjModel, pool, names=None, device: str | torch.device = "cpu"):
        self.device = torch.device(device)
        super().__init__(cfg, model, pool, names)
        dev = self.device
        self.ctrl_low, self.ctrl_high = self.ctrl_low.to(dev), self.ctrl_high.to(dev)
        self.touching = torch.as_tensor(self.touching, device=dev)
        self.steps = torch.zeros(self.num_envs, dtype=torch.long, device=dev)
        idx = {k: torch.as_tensor(v, device=dev) for k, v in dict(
            qpos=self._qpos_idx, qvel=self._qvel_idx, body=self._body_idx, act=self._act_idx,
            glove=self._glove_geoms, target=self._target_geoms, root=self._root_rows,
            root_pos=self._qpos_idx[:, 0:3], foot=self._foot_idx,
        ).items()}  # fmt: skip
        self._idx = idx
        # the partners' drive: each fighter's bodies and their weights (gravity cancelled on them)
        self._subtree_dev = [torch.as_tensor(b, device=dev) for b in self._subtree]
        self._weight_dev = [
            torch.as_tensor(self._gravity * model.body_mass[b], device=dev, dtype=self.xfrc.dtype) for b in self._subtree
        ]
        # set by each step_async with a partner in some copy (None: none): every copy's partner
        # (-1: none) and its target pose, on the device
        self._who_dev: torch.Tensor | None = None
        self._target_dev: torch.Tensor | None = None
        # (N, F, 3) root positions read back with the last step's flags (fresh resets written in),
        # for the partners' targets of the next step; None: read them from the device
        self._roots_host: np.ndarray | None = None
        # the tracked drive of commanded or proposed fighters or tracked partners (aip.warp_drive)
        drivers = [d for d in (self.clip_fighters, self.tracked) if d is not None]
        self._drive = drivers[0].drive if drivers else None
        self._trail: torch.Tensor | None = None  # (substeps, N, F, 2) its roots after each physics step
        # the episodes' step counts on the host as well (the commanded fighters' decisions read them)
        self._steps_host = np.zeros(self.num_envs, dtype=np.int64)
        self._poses_before = self.geom_poses() if self.strikes_known else None
        self._reset_warp_state(torch.ones(self.num_envs, dtype=torch.bool, device=dev))

    def tracked_drive(self, tracker_path: str, clips_path: str, who: str):
        from aip.warp_drive import WarpTrackedDrive

        return WarpTrackedDrive(self, tracker_path, clips_path, who)

    def host_steps(self) -> np.ndarray:
        return self._steps_host

    # --- the simulator on the device --------------------------------------------------------

    def _init_sim(self, model: mujoco.MjModel) -> None:
        wp, mjw = import_warp()
        self._wp, self._mjw = wp, mjw
        self._wp_device = wp.device_from_torch(self.device)
        auto_con, auto_j = capacities(model)
        self.nconmax = self.cfg.sim.warp_nconmax or auto_con
        self.njmax = self.cfg.sim.warp_njmax or auto_j
        with wp.ScopedDevice(self._wp_device):
            self.wmodel = mjw.put_model(model)
            self.wdata = mjw.make_data(model, nworld=self.num_envs, nconmax=self.nconmax, njmax=self.njmax)
        d, t, N = self.wdata, wp.to_torch, self.num_envs
        self.batch = None  # no mujoco.batch: the state lives in self.wdata
        self.qpos, self.qvel, self.ctrl = t(d.qpos), t(d.qvel), t(d.ctrl)
        self.xpos, self.geom_xpos = t(d.xpos), t(d.geom_xpos)
        self.geom_xmat = t(d.geom_xmat).view(N, model.ngeom, 9)  # row-major, as MuJoCo's
        self.xfrc, self.subtree_com = t(d.xfrc_applied), t(d.subtree_com)
        self.qacc, self.qacc_warmstart, self.time = t(d.qacc), t(d.qacc_warmstart), t(d.time)
        self.act, self.qfrc_applied = t(d.act), t(d.qfrc_applied)
        bits = mjw.OverflowType
        self._capacity_mask = int(sum(int(getattr(bits, b)) for b in CAPACITY_BITS))
        self._overflow = torch.zeros(N, dtype=torch.int32, device=self.device)
        self._failures = torch.zeros((), dtype=torch.long, device=self.device)
        self._graphs: dict[str, object] = {}  # CUDA graphs by name, captured at first use

    @property
    def sim_failures(self) -> int:
        return int(self._failures) if hasattr(self, "_failures") else 0

    @sim_failures.setter
    def sim_failures(self, value: int) -> None:
        if hasattr(self, "_failures"):
            self._failures.fill_(int(value))

    def _on_warp(self, fn) -> None:
        """Run fn's Warp launches after the torch work queued so far, and torch's after them."""
        if not self._wp_device.is_cuda:
            fn()
            return
        wp = self._wp
        torch_stream = wp.stream_from_torch(torch.cuda.current_stream(self.device))
        warp_stream = wp.get_stream(self._wp_device)
        warp_stream.wait_stream(torch_stream)
        with wp.ScopedDevice(self._wp_device):
            fn()
        torch_stream.wait_stream(warp_stream)

    def _poses_now(self) -> None:
        """Body and geom poses and subtree centres of mass at the current qpos (every copy)."""
        self._mjw.kinematics(self.wmodel, self.wdata)
        self._mjw.com_pos(self.wmodel, self.wdata)

    def _substeps(self) -> None:
        for _ in range(self.substeps):
            self._mjw.step(self.wmodel, self.wdata)
        self._poses_now()

    def _helped_substep(self) -> None:
        """One physics step, then the poses and centres of mass the next step's help reads."""
        self._mjw.step(self.wmodel, self.wdata)
        self._poses_now()

    def _one_substep(self) -> None:
        self._mjw.step(self.wmodel, self.wdata)

    def _launch(self, name: str, fn) -> None:
        """fn's Warp launches (inside _on_warp): a CUDA graph captured at the first call on a GPU,
        plain launches on Warp's CPU device."""
        wp = self._wp
        if not self._wp_device.is_cuda:
            fn()
            return
        if name not in self._graphs:
            with wp.ScopedCapture(device=self._wp_device) as capture:
                fn()
            self._graphs[name] = capture.graph
        wp.capture_launch(self._graphs[name])

    def _physics_all(self) -> None:
        """One policy step of every copy. With a partner in some copy: one physics step at a time,
        the help recomputed on the device (torch) before each, as the CPU backend steps them."""
        if self._drive is not None:
            self._drive_physics()
            return
        if self._who_dev is None:
            self._on_warp(lambda: self._launch("policy_step", self._substeps))
            return
        for _ in range(self.substeps):
            self._apply_help()
            self._on_warp(lambda: self._launch("helped_substep", self._helped_substep))

    def _drive_physics(self) -> None:
        """One policy step of every copy on the tracked drive: one physics step at a time, every
        root's xy kept after each (the host replays the clip players' holds and ticks from them,
        aip.warp_drive); the poses and centres of mass at the end."""
        cols, trail = self._idx["root_pos"][:, 0:2], []
        for k in range(self.substeps):
            if k < self.substeps - 1:
                self._on_warp(lambda: self._launch("drive_substep", self._one_substep))
            else:
                self._on_warp(lambda: self._launch("helped_substep", self._helped_substep))
            trail.append(self.qpos[:, cols])
        self._trail = torch.stack(trail)

    # --- raw state, falls, strikes (the CPU backend's rules on torch tensors) -----------------

    def gather(self, ids=None) -> RawState:
        i = self._idx
        rows = slice(None) if ids is None else torch.as_tensor(ids, device=self.device)
        return RawState(self.qpos[rows][:, i["qpos"]], self.qvel[rows][:, i["qvel"]], self.xpos[rows][:, i["body"]])

    def fallen(self, ids=None) -> torch.Tensor:
        if ids is not None:
            raise ValueError("sim.backend = 'warp' checks the falls of every copy at once (ids must be None)")
        margin = self.cfg.env.fall_contact_margin_m
        return torch.stack([(self.lowest_point(g) < margin).any(-1) for g in self._fall_geoms], -1)

    def lowest_point(self, geom_ids: np.ndarray, ids=None) -> torch.Tensor:
        g = torch.as_tensor(geom_ids, device=self.device)
        return lowest_point(
            self.geom_xpos[:, g, 2], self.geom_xmat[:, g],
            self._geom_size[geom_ids], self._geom_type[geom_ids], self._geom_rbound[geom_ids],
        )  # fmt: skip

    def geom_poses(self, ids=None) -> strikes.GeomPoses:
        i, gx = self._idx, self.geom_xpos
        return strikes.GeomPoses(
            root=self.xpos[:, i["root"]],
            glove=gx[:, i["glove"]],
            target=gx[:, i["target"]],
            target_axis=self.geom_xmat[:, i["target"]][..., 2::3],
        )

    def _remember_poses(self, ids=None) -> None:
        if self.strikes_known:
            self._poses_before = self.geom_poses()

    def _strike_terms(self, ids=None) -> StrikeStep:
        N, F, dev = self.num_envs, self.num_fighters, self.device
        if not self.strikes_known:
            no = torch.zeros(N, F, dtype=torch.bool, device=dev)
            return StrikeStep(torch.zeros(N, F, device=dev), no, no.clone(), self.touching)
        e, dt = self.cfg.env, self.cfg.derived.policy_dt_s
        before, after = self._poses_before, self.geom_poses()
        strike = (
            strikes.strike_speed(before, after, dt, e.task_strike_speed_m_s, e.task_strike_reach_m)
            if e.task_w_strike
            else torch.zeros(N, F, device=dev)
        )
        touching, closing = strikes.touches(before, after, self.strike_geometry, dt)
        landed = strikes.new_hits(touching, closing, self.touching, e.hit_speed_m_s)
        return StrikeStep(
            strike, landed.any(-1).any(-1), strikes.pressing(touching, closing, e.hit_speed_m_s), touching, landed
        )

    # --- partners (aip.partner): targets on the host, the help on the device -------------------

    def _to_device(self, a: np.ndarray) -> torch.Tensor:
        """Host array a as a float tensor on the device, without the host waiting for it on a GPU."""
        t = torch.from_numpy(np.ascontiguousarray(a, dtype=np.float32))
        return t.pin_memory().to(self.device, non_blocking=True) if self.device.type == "cuda" else t.to(self.device)

    def send(self, *arrays) -> list[torch.Tensor]:
        """Host arrays as float32 tensors on the device, shapes kept, in one copy (integer
        indices and flags below 2**24 come through exactly)."""
        shapes = [np.shape(a) for a in arrays]
        flat = np.concatenate([np.asarray(a, dtype=np.float32).reshape(-1) for a in arrays])
        sent = self._to_device(flat)
        out, at = [], 0
        for shape in shapes:
            size = int(np.prod(shape))
            out.append(sent[at : at + size].view(shape))
            at += size
        return out

    def read_back(self, *tensors: torch.Tensor) -> list[np.ndarray]:
        """Device tensors on the host as float64 arrays, shapes kept, in one copy (the host waits)."""
        flat = torch.cat([t.reshape(-1).float() for t in tensors]).cpu().numpy().astype(np.float64)
        out, at = [], 0
        for t in tensors:
            out.append(flat[at : at + t.numel()].reshape(tuple(t.shape)))
            at += t.numel()
        return out

    def _read_roots(self) -> np.ndarray:
        """(N, F, 3) every fighter's root position now, read from the device."""
        (roots,) = self.read_back(self.qpos[:, self._idx["root_pos"]])
        return roots

    def _drive_partners(self, ids=None) -> None:
        """Move the partners' targets on by a policy step on the host (the CPU backend's
        bookkeeping) and send them to the device (the drive's forces follow every physics step);
        tracked partners: their ticks and the tracker's ctrl (aip.warp_drive)."""
        if self.tracked is not None:
            self.tracked.write_ctrl(np.arange(self.num_envs))
            return
        who = self.partner
        if (who < 0).all():
            self._who_dev = self._target_dev = None
            return
        roots = self._roots_host if self._roots_host is not None else self._read_roots()
        self._roots_host = None  # good for this step only: the physics moves them
        for f in range(self.num_fighters):
            c = np.flatnonzero(who == f)
            if len(c):
                self._move_partner_targets(c, roots[c, f], roots[c, 1 - f])
        self._send_partners()

    def _send_partners(self) -> None:
        """Every copy's partner (-1: none) and target pose to the device (the step's one copy), and
        the partners' actuator targets there: the clip's hinge angles within ctrlrange."""
        self._target_dev, who = self.send(self.partner_pose, self.partner)
        self._who_dev = who.long()
        hinges = self._target_dev[:, feat.QPOS_JOINTS_START :]
        for f in range(self.num_fighters):
            cols, mine = self._idx["act"][f], (self._who_dev == f)[:, None]
            pd = torch.clamp(hinges, self.ctrl_low[f], self.ctrl_high[f])
            self.ctrl[:, cols] = torch.where(mine, pd, self.ctrl[:, cols])

    def _apply_help(self, ids=None, partners: bool = True) -> None:
        """The applied forces of the coming physics step of every copy, from its state now (the CPU
        backend's _apply_help, on the device): on a partner its physical drive (gravity cancelled
        on its bodies, the root spring toward its held target), on the fighter acting against it
        the balance assist (env.partner_assist); zero in copies without a partner. partners=False:
        the assist alone (tracked partners get no help)."""
        if ids is not None and len(ids) != self.num_envs:
            raise ValueError("sim.backend = 'warp' applies the physical drive's help to every copy at once")
        who, target, i = self._who_dev, self._target_dev, self._idx
        x = self.xfrc
        x.zero_()
        if who is None:
            return
        strength = self.cfg.env.partner_assist
        for f in range(self.num_fighters if partners else 0):
            q, v = self.qpos[:, i["qpos"][f]], self.qvel[:, i["qvel"][f]]
            root, mass = int(self._body_idx[f, 0]), self._fighter_mass[f]
            mine = (who == f)[:, None]
            still = torch.zeros_like(v[:, 0:3])  # the held targets are at rest
            force, torque = partner.root_wrench(
                q[:, 0:3], q[:, 3:7], v[:, 0:3], v[:, 3:6], target[:, 0:3], target[:, 3:7],
                mass, self._gravity, still, still,
            )  # fmt: skip
            x[:, self._subtree_dev[f], 2] = torch.where(mine, self._weight_dev[f], 0.0)
            x[:, root, 0:3] += torch.where(mine, force, 0.0)
            x[:, root, 3:6] += torch.where(mine, torque, 0.0)
        if strength <= 0:
            return
        for f in range(self.num_fighters):
            q, v = self.qpos[:, i["qpos"][f]], self.qvel[:, i["qvel"][f]]
            root, mass = int(self._body_idx[f, 0]), self._fighter_mass[f]
            feet = self.xpos[:, i["foot"][f]].mean(1)
            torque = assist.balance_torque(self.subtree_com[:, root], feet, q[:, 3:7], v[:, 3:6], mass, self._gravity, strength)
            against = ((who >= 0) & (who != f))[:, None]
            x[:, root] = torch.where(against, torch.cat([torch.zeros_like(torque), torque], -1), x[:, root])

    def hold_as_partner(self, fighter: int) -> None:
        """ArenaEnv.hold_as_partner, its pose read from the device."""
        self.partner[:] = fighter
        self.partner_pose[:] = self.qpos[:, self._idx["qpos"][fighter]].detach().cpu().numpy()
        self.partner_frame[:] = -1
        if self.tracked is not None:
            self._drive.refresh()
            self.tracked.start(np.arange(self.num_envs), self.rng)
        elif self.commanded is not None:
            self.commanded.start_partners(np.arange(self.num_envs))
        elif self._partners_play_clips:
            self._start_partner_clips(np.arange(self.num_envs))

    # --- step -------------------------------------------------------------------------------

    def step_async(self, actions, ids=None, inline: bool = False, ctrl=None) -> _StepHandle:
        if ids is not None and len(ids) != self.num_envs:
            raise ValueError("sim.backend = 'warp' steps every copy at once: sim.pipeline_groups must be 1")
        ids = np.arange(self.num_envs)
        if self._drive is not None:
            self._who_dev = None  # the drive's ctrl sends the partners of this step, if any
        # the clip-player fighters: the CPU backend's checks and decisions, the drive's ctrl
        if self.commanded is not None:
            return self._step_commanded_async(actions, ids, inline, ctrl)
        if self.proposed is not None:
            return self._step_proposed_async(actions, ids, inline, ctrl)
        if ctrl is None:
            ctrl = feat.action_to_ctrl(actions.detach().to(self.device).float(), self.ctrl_low, self.ctrl_high)
        self.ctrl[:, self._idx["act"]] = torch.as_tensor(ctrl, device=self.device, dtype=torch.float32)
        self._drive_partners()
        return self._launch_physics(ids, inline)

    def _launch_physics(self, ids: np.ndarray, inline: bool, decided=None) -> _StepHandle:
        """The policy step's physics of every copy, queued on the device."""
        if self._drive is not None:
            # no help on the tracked drive; an acting fighter's assist against a tracked partner
            # is held over the step, as on the CPU backend
            if self.tracked is not None and self.cfg.env.partner_assist > 0:
                self._apply_help(partners=False)
            else:
                self.xfrc.zero_()
        self._remember_poses()
        self._physics_all()
        return _StepHandle(ids, None, None, decided)

    def step_wait(self, handle: _StepHandle, then=None) -> EnvState:
        if then is not None:
            then()
        dev, F = self.device, self.num_fighters
        self._overflow |= self.wdata_overflow()
        q, v, a = self.qpos, self.qvel, self.qacc
        failed = ~(
            (q.abs() <= MAX_VALUE).all(-1) & (v.abs() <= MAX_VALUE).all(-1) & (a.abs() <= MAX_VALUE).all(-1)
        )  # NaN compares false: not finite is failed too
        self._failures += failed.sum()

        self.steps += 1
        steps = self.steps.clone()
        next_raw = self.gather()
        fell = self.fallen() | failed[:, None]
        truncated = (steps >= self.episode_steps_max) & ~fell.any(-1)
        done = fell.any(-1) | truncated
        terms = self._strike_terms()
        strike = terms.strike
        landed = terms.landed & ~failed[:, None]
        paid_landed = landed if self.cfg.env.task_hit_onset_only else terms.pressing & ~failed[:, None]
        paid_taken = strikes.opponent(paid_landed)
        self.touching = terms.touching & ~done[:, None, None, None]
        who = self._who_dev  # the partners of this step (None: none)
        if who is None:
            acting = torch.ones(self.num_envs, F, dtype=torch.bool, device=dev)
        else:
            acting = who[:, None] != torch.arange(F, device=dev)
            scale = self.cfg.env.partner_task_scale
            if scale != 1.0:
                # punching a partner pays more (as on the CPU backend)
                facing_partner = acting & (who >= 0)[:, None]
                strike = torch.where(facing_partner, scale * strike, strike)
                paid = paid_landed.to(strike.dtype)
                paid_landed = torch.where(facing_partner, scale * paid, paid)
        task = self.task_reward(next_raw, strike, paid_landed, paid_taken)
        episode_steps = torch.where(done, steps, 0)

        # the one read-back of the step: which copies reset (drawn on the host), overflows and,
        # with physical partners, the roots their next targets are moved from; on the tracked
        # drive, every root after each physics step (the clip players' side of the physics)
        N = self.num_envs
        overflow = (self._overflow & self._capacity_mask).any()[None]
        with_roots = self._drive is None and (self.cfg.env.partner_frac > 0 or bool((self.partner >= 0).any()))
        if with_roots:
            back = torch.cat([done.float(), overflow.float(), self.qpos[:, self._idx["root_pos"]].reshape(-1)])
        elif self._drive is not None:
            back = torch.cat([done.float(), overflow.float(), self._trail.reshape(-1)])
        else:
            back = torch.cat([done, overflow])
        flags = back.cpu().numpy()
        if flags[N]:
            raise ConfigError(self._overflow_message())
        ended = np.flatnonzero(flags[:N])
        self._roots_host = flags[N + 1 :].reshape(N, F, 3).astype(np.float64) if with_roots else None
        if self._drive is not None:
            self._replay_clips(flags[N + 1 :].reshape(self.substeps, N, F, 2).astype(np.float64))
        self._steps_host += 1
        self._reset_ids(ended)
        raw = self.gather() if len(ended) else next_raw
        rows = failed[:, None, None]
        next_raw = RawState(
            torch.where(rows, raw.qpos, next_raw.qpos),
            torch.where(rows, raw.qvel, next_raw.qvel),
            torch.where(rows[..., None], raw.xpos, next_raw.xpos),
        )  # the failed copies' pre-reset state is not usable data
        return EnvState(
            raw=raw,
            next_raw=next_raw,
            task=task.float(),
            terminated=fell,
            done=done,
            truncated=truncated,
            episode_steps=episode_steps,
            sim_failed=failed,
            hits=landed,
            acting=acting,
            hits_by_body=None if terms.hits is None else terms.hits & ~failed[:, None, None, None],
            decided=None if handle.decided is None else torch.from_numpy(handle.decided),
        )

    def _replay_clips(self, trail: np.ndarray) -> None:
        """The clip players' side of the policy step's physics on the host (aip.warp_drive), from
        the roots after each physics step, before the resets (the CPU backend's order)."""
        drive, ids = self._drive, np.arange(self.num_envs)
        drive.trail = trail
        if self.clip_fighters is not None:
            self.clip_fighters.physics(ids, None)
        elif (self.partner >= 0).any():
            self.tracked.physics(ids, None)
        else:
            drive.roots[:] = trail[-1]

    def wdata_overflow(self) -> torch.Tensor:
        return self._wp.to_torch(self.wdata.overflow)

    def _overflow_message(self) -> str:
        """One line naming the capacity that overflowed, its config key and the size in use."""
        bits = self._mjw.OverflowType
        seen = int(np.bitwise_or.reduce(self._overflow.cpu().numpy()))
        rows = seen & (int(bits.NEFC) | int(bits.NJMAX_NNZ))
        key, what, size = ("sim.warp_njmax", "constraint rows", self.njmax) if rows else ("sim.warp_nconmax", "contacts", self.nconmax)
        value = getattr(self.cfg.sim, key.split(".")[1])
        return (
            f"{key} = {value}: MuJoCo Warp ran out of {what} ({size} per arena copy{', sized from the arena' if not value else ''}); "
            f"raise {key} above {size}"
        )

    # --- resets -----------------------------------------------------------------------------

    def _reset_warp_state(self, rows: torch.Tensor) -> None:
        """Clear what mj_resetData clears in copies rows (bool (N,)) besides qpos, qvel, ctrl."""
        r = rows
        self.qacc_warmstart[r] = 0.0
        self.time[r] = 0.0
        self.xfrc[r] = 0.0
        self.qfrc_applied[r] = 0.0
        if self.act.numel():
            self.act[r] = 0.0

    def _reset_ids(self, ids: np.ndarray) -> None:
        if len(ids) == 0:
            return
        qpos, qvel = self._sample_reset(len(ids))
        self._draw_partners(ids, qpos)
        dev, F = self.device, self.num_fighters
        rows = torch.as_tensor(ids, device=dev)
        mask = torch.zeros(self.num_envs, dtype=torch.bool, device=dev)
        mask[rows] = True
        self._reset_warp_state(mask)
        qpos_t = torch.as_tensor(qpos, device=dev, dtype=torch.float32)
        qvel_t = torch.as_tensor(qvel, device=dev, dtype=torch.float32)
        for f in range(F):
            self.qpos[rows[:, None], self._idx["qpos"][f]] = qpos_t[:, f]
            self.qvel[rows[:, None], self._idx["qvel"][f]] = qvel_t[:, f]
            # PD targets start at the pose itself
            hinge = qpos_t[:, f, feat.QPOS_JOINTS_START :]
            self.ctrl[rows[:, None], self._idx["act"][f]] = torch.clamp(hinge, self.ctrl_low[f], self.ctrl_high[f])
        self._on_warp(self._poses_now)
        self.steps[rows] = 0
        self._steps_host[ids] = 0
        self.touching[rows] = False
        if self._roots_host is not None:  # the fresh roots, as the device holds them (float32)
            self._roots_host[ids] = qpos[:, :, 0:3].astype(np.float32)
        if self._drive is not None:  # the clip players start from the poses drawn, as on the CPU
            self._drive.place(ids, qpos)
        if self.tracked is not None:
            self.tracked.start(ids, self.rng)
        if self.clip_fighters is not None:
            self.clip_fighters.start(ids)

    def reset_to_keyframe(self, key: str, qvel_noise: float = 0.0, seed: int | None = None) -> RawState:
        model, n, dev = self.model, self.num_envs, self.device
        k = model.key(key).id
        rng = np.random.default_rng(seed)
        everything = torch.ones(n, dtype=torch.bool, device=dev)
        self._reset_warp_state(everything)
        self.qpos[:] = torch.as_tensor(model.key_qpos[k], device=dev, dtype=torch.float32)
        qvel = rng.normal(0.0, qvel_noise, (n, model.nv)) if qvel_noise else np.zeros((n, model.nv))
        self.qvel[:] = torch.as_tensor(qvel, device=dev, dtype=torch.float32)
        self.ctrl[:] = torch.as_tensor(model.key_ctrl[k], device=dev, dtype=torch.float32)
        self.partner[:] = -1
        self.partner_frame[:] = -1
        self._roots_host = None
        self._on_warp(self._poses_now)
        self.steps.zero_()
        self._steps_host[:] = 0
        self.touching.zero_()
        if self._drive is not None:
            self._drive.place(np.arange(n), np.tile(model.key_qpos[k][self._qpos_idx], (n, 1, 1)))
        if self.clip_fighters is not None:
            self.clip_fighters.start(np.arange(n))
        return self.gather()

    # --- resume: the CPU backend's layout (mjSTATE_INTEGRATION rows), so either resumes the other

    def _host_rows(self) -> dict[str, np.ndarray]:
        return {
            "time": self.time, "qpos": self.qpos, "qvel": self.qvel, "act": self.act, "ctrl": self.ctrl,
            "qacc_warmstart": self.qacc_warmstart, "qfrc_applied": self.qfrc_applied, "xfrc_applied": self.xfrc,
        }  # fmt: skip

    def sim_state(self) -> np.ndarray:
        """(N, mj_stateSize(INTEGRATION)) the integration state of every copy, float64."""
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        host = {k: v.detach().cpu().numpy().astype(np.float64) for k, v in self._host_rows().items()}
        data = mujoco.MjData(self.model)
        out = np.zeros((self.num_envs, mujoco.mj_stateSize(self.model, spec)))
        for i in range(self.num_envs):
            data.time = float(host["time"][i])
            for k, v in host.items():
                if k != "time":
                    getattr(data, k)[...] = v[i].reshape(getattr(data, k).shape)
            mujoco.mj_getState(self.model, data, out[i], spec)
        return out

    def set_sim_state(self, state: np.ndarray) -> None:
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        size = mujoco.mj_stateSize(self.model, spec)
        if state.shape != (self.num_envs, size):
            raise ValueError(
                f"saved simulator state has shape {state.shape}, this arena batch {(self.num_envs, size)} "
                "(num_envs or model changed?)"
            )
        data = mujoco.MjData(self.model)
        rows = {k: [] for k in self._host_rows()}
        for i in range(self.num_envs):
            mujoco.mj_setState(self.model, data, state[i], spec)
            for k in rows:
                rows[k].append(np.array(getattr(data, k)))
        for k, dst in self._host_rows().items():
            dst[...] = torch.as_tensor(np.stack(rows[k]).reshape(dst.shape), device=self.device, dtype=dst.dtype)
        self._roots_host = None
        self._on_warp(self._poses_now)

    def state_dict(self) -> dict:
        return {
            "sim_state": self.sim_state(),
            "steps": self.steps.cpu().numpy(),
            "touching": self.touching.cpu().numpy(),
            "partner": self.partner.copy(),
            "partner_pose": self.partner_pose.copy(),
            "partner_frame": self.partner_frame.copy(),
            "partner_place": self.partner_place.copy(),
            "rng": self.rng.bit_generator.state,
            "sim_failures": self.sim_failures,
            "tracked": self.tracked.state_dict() if self.tracked is not None else None,
            "commanded": self.commanded.state_dict() if self.commanded is not None else None,
            "proposed": self.proposed.state_dict() if self.proposed is not None else None,
        }

    def load_state_dict(self, state: dict) -> None:
        self.set_sim_state(state["sim_state"])
        self.steps[:] = torch.as_tensor(state["steps"], device=self.device)
        self.touching[:] = torch.as_tensor(np.asarray(state.get("touching", False)), device=self.device)
        self.partner[:] = state.get("partner", -1)
        self.partner_pose[:] = state.get("partner_pose", 0.0)
        self.partner_frame[:] = state.get("partner_frame", -1)
        self.partner_place[:] = state.get("partner_place", 0.0)
        self.rng.bit_generator.state = state["rng"]
        self.sim_failures = state["sim_failures"]
        self._steps_host[:] = state["steps"]
        if self.strikes_known:
            self._poses_before = self.geom_poses()
        if self._drive is not None:
            self._load_drive_state(state)

    def _load_drive_state(self, state: dict) -> None:
        """The clip players of the tracked drive as ArenaEnv.load_state_dict restores them, the
        roots the host ticks from read from the device."""
        self._drive.refresh()
        if self.tracked is not None and state.get("tracked") is not None:
            self.tracked.load_state_dict(state["tracked"])
        for kind in ("commanded", "proposed"):
            fighters = getattr(self, kind)
            if fighters is None:
                continue
            if state.get(kind) is None:
                raise ValueError(f"the checkpoint has no {kind} fighters' state: it was not a run of env.fighter_drive = '{kind}'")
            fighters.load_state_dict(state[kind])


# ---------------------------------------------------------------------------------------------
# Parity with the CPU backend (tests/python/test_warp_backend.py, trainer/bench.py --backend warp)
# ---------------------------------------------------------------------------------------------


def toppling_actions(n: int, fighters: int, act: int, steps: int, seed: int = 0) -> torch.Tensor:
    """(steps, n, F, A) normalised actions that swing every joint and topple the boxers within
    a second or two: falls, resets and hits to compare."""
    g = torch.Generator().manual_seed(seed)
    t = torch.arange(steps, dtype=torch.float32)[:, None, None, None]
    wave = 0.3 * torch.sin(torch.arange(act) * 0.3 + t * 0.2)
    return (wave + 0.05 * torch.randn(steps, n, fighters, act, generator=g)).float()


KEYS = ("terminated", "done", "truncated", "sim_failed", "hits", "acting")
# the partners' host bookkeeping (aip.env)
PARTNER_KEYS = ("partner", "partner_pose", "partner_frame", "partner_place")


def compare(cpu: ArenaEnv, warp: WarpArenaEnv, actions: torch.Tensor, resync: bool) -> dict:
    """Step both backends on the same actions (T, N, F, A) from their current states: the largest
    qpos and task-term differences over the steps, the first step where done, terminated,
    truncated, failed, hits or acting differ (-1: none), the resets, falls and hits counted; with
    partners, the first step where who is a partner or the frame it plays differ (-1: none), the
    largest difference of their targets and the copy-steps with one. resync: each step starts the
    warp copies from the CPU copies' state and partners' bookkeeping (one policy step's error, not
    the divergence of a chaotic trajectory)."""
    worst, at_resets, first_diff, resets, dtask, hits, falls = 0.0, 0.0, -1, 0, 0.0, 0, 0
    first_partner_diff, dtarget, partnered = -1, 0.0, 0
    for t, a in enumerate(actions):
        if resync:
            warp.set_sim_state(cpu.batch.state.copy())
            warp.steps[:] = torch.as_tensor(cpu.steps, device=warp.device)
            for k in PARTNER_KEYS:
                getattr(warp, k)[:] = getattr(cpu, k)
        sc, sw = cpu.step(a), warp.step(a)
        dq = np.abs(warp.qpos.detach().cpu().numpy().astype(np.float64) - cpu.qpos).max(-1)
        worst = max(worst, float(dq.max()))
        ended = sc.done.numpy()
        resets += int(ended.sum())
        falls += int(sc.terminated.any(-1).sum())
        hits += int(sc.hits.sum())
        dtask = max(dtask, float((sw.task.cpu() - sc.task).abs().max()))
        if ended.any():  # the fresh episodes' states, drawn by both from the same generator
            at_resets = max(at_resets, float((sw.raw.qpos.cpu() - sc.raw.qpos)[ended].abs().max()))
        if first_diff < 0 and any(not torch.equal(getattr(sc, k), getattr(sw, k).cpu()) for k in KEYS):
            first_diff = t
        # the partners: who, which frame they play (drawn by both), and their targets
        partnered += int((cpu.partner >= 0).sum())
        same = np.array_equal(cpu.partner, warp.partner) and np.array_equal(cpu.partner_frame, warp.partner_frame)
        if first_partner_diff < 0 and not same:
            first_partner_diff = t
        held = cpu.partner >= 0
        if held.any():
            dtarget = max(dtarget, float(np.abs(cpu.partner_pose[held] - warp.partner_pose[held]).max()))
    return {
        "max_dqpos": worst, "first_flag_diff": first_diff, "resets": resets, "reset_max_dqpos": at_resets,
        "max_dtask": dtask, "hits": hits, "falls": falls, "first_partner_diff": first_partner_diff, "max_dtarget": dtarget,
        "partnered_copy_steps": partnered,
    }  # fmt: skip
