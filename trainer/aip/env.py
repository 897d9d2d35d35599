"""The two-boxer arena, stepped as a batch of parallel copies on the CPU (mujoco.batch).

Environment contract (aip.warp_env.WarpArenaEnv implements it on MuJoCo Warp, sim.backend = "warp"):

    env = ArenaEnv(cfg, model, reset_pool)
    state = env.reset(seed)          # every copy, reference-state initialised
    state = env.step(actions)        # actions (N, F, A) torch, normalised to [-1, 1]

    state.raw        RawState with a fighter axis: qpos (N, F, 35), qvel (N, F, 34),
                     xpos (N, F, B, 3); the state the policy acts on next (after auto-reset)
    state.next_raw   the state each copy reached by this step, before any reset (for the
                     discriminators' transitions and for bootstrapping truncated episodes)
    state.task       (N, F) optional task reward terms, already weighted
    state.terminated (N, F) fighter f fell (or the copy's simulation failed): no bootstrap
    state.done       (N,) the episode ended for any reason (either fell, time, failure);
                     done copies were reset in this call
    state.truncated  (N,) the episode ran out of time
    state.episode_steps (N,) policy steps the episode had lasted when it ended (0 if not done)
    state.sim_failed (N,) MuJoCo raised in the copy (counted and reset, never fatal)

F = 2 fighters in `aip.names.FIGHTERS` order. Physics runs at 1 / sim_dt_s, the policy at
policy_hz, `substeps` physics steps per env step (derived once in TrainConfig.derived). The
episode ends when a geom of a body other than the feet touches the floor (its lowest point,
computed from its shape and pose, is below `fall_contact_margin_m` above the floor plane z = 0),
or when it has lasted `episode_s`. Both fighters are reset together (they share one world).

`state_dict()` / `load_state_dict()` hold the full MuJoCo integration state of every copy, the
episode counters and the reset RNG: a resumed run continues exactly.
"""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from types import ModuleType

import mujoco
import mujoco.batch
import numpy as np
import torch

from aip import assist, partner, strikes, xp
from aip import features as feat
from aip.config import TrainConfig
from aip.features import FeatureSpec, RawState
from aip.motion import rotations as rot

# forward stages computed after every step and reset: body poses (and velocities) at the new state
STAGE = mujoco.mjtStage.mjSTAGE_VEL
# warnings that mean MuJoCo found a diverged state and reset the copy
BAD_STATE_WARNINGS = [
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
    int(mujoco.mjtWarning.mjWARN_BADQACC),
]

# ---------------------------------------------------------------------------------------------
# Names -> ids, looked up once
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FighterIds:
    """Where one fighter lives in the arena model's arrays."""

    name: str
    qpos_idx: np.ndarray  # (35,) root pos, root quat, hinges
    qvel_idx: np.ndarray  # (34,)
    body_ids: np.ndarray  # (B,) in names.BODIES order
    actuator_ids: np.ndarray  # (A,) in names.ACTUATORS order
    ctrl_low: np.ndarray  # (A,)
    ctrl_high: np.ndarray  # (A,)
    fall_geom_ids: np.ndarray  # geoms of the non-foot bodies
    glove_geom_ids: np.ndarray  # geoms named in names.GLOVE_GEOMS (may be empty)
    target_geom_ids: np.ndarray  # every geom of the head body, then of the torso bodies (hits)
    target_body_ids: np.ndarray  # the body of each target geom


@dataclass(frozen=True)
class ArenaLayout:
    fighters: tuple[FighterIds, ...]
    spec: FeatureSpec
    hand_rows: tuple[int, ...]  # rows of RawState.xpos holding the hands

    @staticmethod
    def from_model(model: mujoco.MjModel, names: ModuleType) -> ArenaLayout:
        def lookup(kind: str, name: str) -> int:
            i = mujoco.mj_name2id(model, getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}"), name)
            if i < 0:
                raise KeyError(f"the arena model has no {kind} named {name!r}")
            return i

        fighters = []
        for f in names.FIGHTERS:
            root = lookup("body", names.prefixed(f, names.BODIES[0]))
            free = model.body_jntadr[root]
            if model.body_jntnum[root] < 1 or model.jnt_type[free] != mujoco.mjtJoint.mjJNT_FREE:
                raise ValueError(
                    f"body {names.prefixed(f, names.BODIES[0])!r} must carry a free joint first"
                )
            hinges = [lookup("joint", names.prefixed(f, j)) for j in names.JOINTS]
            qpos_idx = np.r_[model.jnt_qposadr[free] + np.arange(7), model.jnt_qposadr[hinges]]
            qvel_idx = np.r_[model.jnt_dofadr[free] + np.arange(6), model.jnt_dofadr[hinges]]
            body_ids = np.array([lookup("body", names.prefixed(f, b)) for b in names.BODIES])
            act_ids = np.array([lookup("actuator", names.prefixed(f, a)) for a in names.ACTUATORS])
            foot_ids = {lookup("body", names.prefixed(f, b)) for b in names.FOOT_BODIES}
            non_foot = set(body_ids.tolist()) - foot_ids
            fall_geoms = np.array(
                [g for g in range(model.ngeom) if model.geom_bodyid[g] in non_foot]
            )
            gloves = [names.prefixed(f, g) for g in getattr(names, "GLOVE_GEOMS", ())]
            glove_ids = np.array([lookup("geom", g) for g in gloves], dtype=int)
            # what a glove scores on (docs/rules.md): the head, then the torso bodies
            scored = [names.HEAD_BODY, *names.TORSO_BODIES] if hasattr(names, "HEAD_BODY") else []
            scored_ids = [lookup("body", names.prefixed(f, b)) for b in scored]
            target_ids = np.array(
                [g for b in scored_ids for g in range(model.ngeom) if model.geom_bodyid[g] == b], dtype=int
            )
            lo, hi = model.actuator_ctrlrange[act_ids].T
            fighters.append(
                FighterIds(
                    f,
                    qpos_idx,
                    qvel_idx,
                    body_ids,
                    act_ids,
                    lo.copy(),
                    hi.copy(),
                    fall_geoms,
                    glove_ids,
                    target_ids,
                    model.geom_bodyid[target_ids].copy(),
                )
            )
        spec = FeatureSpec(
            num_joints=len(names.JOINTS),
            num_bodies=len(names.BODIES),
            key_body_ids=tuple(names.BODIES.index(b) for b in names.KEY_BODIES),
        )
        hand_rows = tuple(names.BODIES.index(b) for b in names.HAND_BODIES)
        return ArenaLayout(tuple(fighters), spec, hand_rows)


def make_env(cfg: TrainConfig, model: mujoco.MjModel, pool: ResetPool, names: ModuleType | None = None,
             device: str | torch.device = "cpu") -> ArenaEnv:
    """The arena of cfg.sim.backend: ArenaEnv (classic MuJoCo on the CPU) or, for 'warp',
    aip.warp_env.WarpArenaEnv on `device` (the run's torch device)."""
    if cfg.sim.backend == "warp":
        from aip.warp_env import WarpArenaEnv

        return WarpArenaEnv(cfg, model, pool, names, device)
    return ArenaEnv(cfg, model, pool, names)


def load_arena(cfg: TrainConfig) -> tuple[mujoco.MjModel, bytes]:
    """The arena model and the bytes of its MJCF file (hashed into checkpoints)."""
    if cfg.sim.arena_xml:
        path = cfg.sim.arena_xml
    else:
        from aip import character

        path = str(character.ASSET_DIR / "arena.xml")
    with open(path, "rb") as f:
        xml = f.read()
    model = mujoco.MjModel.from_xml_path(path)
    if abs(model.opt.timestep - cfg.sim.sim_dt_s) > 1e-9:
        raise ValueError(
            f"sim.sim_dt_s is {cfg.sim.sim_dt_s} but the arena {path} has timestep {model.opt.timestep}"
        )
    return model, xml


# ---------------------------------------------------------------------------------------------
# Reference states to reset from
# ---------------------------------------------------------------------------------------------


@dataclass
class ResetPool:
    """Frames to initialise episodes from (reference state initialisation).

    single_qpos (M, 35), single_qvel (M, 34), single_w (M,) sampling weights;
    pair_qpos (P, F, 35), pair_qvel (P, F, 34), pair_w (P,): both fighters from one frame.
    single_next (M,): the index of the next frame of the same clip, -1 at a clip's end (partners
    play the single-actor clips on from a frame, aip.partner); None: no frame has a next one.
    """

    single_qpos: np.ndarray
    single_qvel: np.ndarray
    single_w: np.ndarray
    pair_qpos: np.ndarray
    pair_qvel: np.ndarray
    pair_w: np.ndarray
    single_next: np.ndarray | None = None


def yaw_quat(yaw: np.ndarray) -> np.ndarray:
    """(n,) yaw angles -> (n, 4) wxyz quaternions about +z."""
    return np.stack([np.cos(yaw / 2), np.zeros_like(yaw), np.zeros_like(yaw), np.sin(yaw / 2)], -1)


def heading_np(quat: np.ndarray) -> np.ndarray:
    c, s = feat.heading_cos_sin(torch.from_numpy(quat))
    return np.arctan2(s.numpy(), c.numpy())


def rotate_z(v: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1], v[..., 2]], -1)


def place(
    qpos: np.ndarray, qvel: np.ndarray, yaw: np.ndarray, xy: np.ndarray, pivot_xy: np.ndarray
):
    """Turn a fighter state by yaw about pivot_xy, then move the pivot to xy. (n, 35), (n, 34)."""
    qpos, qvel = qpos.copy(), qvel.copy()
    rel = qpos[:, 0:3].copy()
    rel[:, 0:2] -= pivot_xy
    pos = rotate_z(rel, yaw)
    pos[:, 0:2] += xy
    qpos[:, 0:3] = pos
    quat = rot.quat_mul(yaw_quat(yaw), qpos[:, 3:7])
    qpos[:, 3:7] = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
    qvel[:, 0:3] = rotate_z(qvel[:, 0:3], yaw)  # world linear velocity; angular is local
    return qpos, qvel


# ---------------------------------------------------------------------------------------------
# The environment
# ---------------------------------------------------------------------------------------------


@dataclass
class EnvState:
    raw: RawState
    next_raw: RawState
    task: torch.Tensor
    terminated: torch.Tensor
    done: torch.Tensor
    truncated: torch.Tensor
    episode_steps: torch.Tensor
    sim_failed: torch.Tensor
    hits: torch.Tensor | None = None  # (n, F) bool: fighter f landed a hit (aip.strikes' rule) this step
    acting: torch.Tensor | None = None  # (n, F) bool: fighter f acted (False: a partner, aip.partner)
    hits_by_body: np.ndarray | None = None  # (n, F, G, Tb) bool: which glove of f hit which target body
    decided: torch.Tensor | None = None  # (n, F) bool: commanded fighters: f's action of this step was issued


class ArenaEnv:
    device = torch.device("cpu")  # where the state's tensors live (a device backend sets its own)

    def __init__(
        self,
        cfg: TrainConfig,
        model: mujoco.MjModel,
        pool: ResetPool,
        names: ModuleType | None = None,
    ):
        if names is None:
            from aip import names
        self.cfg = cfg
        self.model = model
        self.pool = pool
        self.layout = ArenaLayout.from_model(model, names)
        self.spec = self.layout.spec
        self.num_envs = cfg.env.num_envs
        self.num_fighters = len(self.layout.fighters)
        self.act_size = len(self.layout.fighters[0].actuator_ids)
        d = cfg.derived
        self.substeps = d.substeps
        self.episode_steps_max = d.episode_steps

        self._init_sim(model)

        # gathered index arrays, fighter axis first
        L = self.layout.fighters
        self._qpos_idx = np.stack([f.qpos_idx for f in L])  # (F, 35)
        self._qvel_idx = np.stack([f.qvel_idx for f in L])
        self._body_idx = np.stack([f.body_ids for f in L])  # (F, B)
        self._act_idx = np.stack([f.actuator_ids for f in L])  # (F, A)
        self.ctrl_low = torch.from_numpy(np.stack([f.ctrl_low for f in L])).float()  # (F, A)
        self.ctrl_high = torch.from_numpy(np.stack([f.ctrl_high for f in L])).float()
        self._fall_geoms = [f.fall_geom_ids for f in L]
        # every fighter's fall geoms in one gather, split back per fighter after
        self._fall_geoms_all = np.concatenate(self._fall_geoms)
        self._fall_split = np.cumsum([len(g) for g in self._fall_geoms])[:-1]
        self._geom_type = model.geom_type
        self._geom_size = model.geom_size
        self._geom_rbound = model.geom_rbound

        self._init_strikes(model)
        # partners (aip.partner): the fighter of each copy that is held up instead of acting
        # (-1: none), and the pose it is held in (its root target turns to face the opponent)
        self.partner = np.full(self.num_envs, -1, dtype=np.int64)
        self.partner_pose = np.zeros((self.num_envs, self._qpos_idx.shape[1]))
        # the single-actor frame each partner plays (-1: it holds partner_pose) and where the
        # clip is placed: turned by yaw about the clip's pivot xy, the pivot moved to anchor xy
        self.partner_frame = np.full(self.num_envs, -1, dtype=np.int64)
        self.partner_place = np.zeros((self.num_envs, 5))  # yaw, anchor x y, pivot x y
        nxt = pool.single_next
        self._single_next = nxt if nxt is not None else np.full(len(pool.single_w), -1)
        self._partners_play_clips = bool((self._single_next >= 0).any())
        order = [f.name for f in self.layout.fighters]
        self._partner_choices = np.array([order.index(f) for f in cfg.env.partner_fighters])
        roots = self._body_idx[:, 0]
        self._subtree = [np.flatnonzero(model.body_rootid == r) for r in roots]
        self._fighter_mass = [float(model.body_subtreemass[r]) for r in roots]
        body = mujoco.mjtObj.mjOBJ_BODY
        self._foot_idx = np.array(  # (F, feet)
            [[mujoco.mj_name2id(model, body, names.prefixed(f.name, b)) for b in names.FOOT_BODIES] for f in L]
        )
        self._gravity = float(-model.opt.gravity[2])
        self._stand_key = (
            max(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, names.STAND_KEY), 0)
            if model.nkey
            else -1
        )
        self._single_cdf = _cdf(pool.single_w)
        self._pair_cdf = _cdf(pool.pair_w)
        self.rng = np.random.default_rng(cfg.run.seed)
        self.steps = np.zeros(self.num_envs, dtype=np.int64)
        self.sim_failures = 0
        # partners on the runtime's tracked drive (aip.tracked_partner), if asked for
        self.tracked = None
        if cfg.env.partner_drive == "tracked" and cfg.env.partner_frac > 0 and cfg.env.fighter_drive != "commanded":
            from aip.tracked_partner import TrackedPartners

            e = cfg.env
            self.tracked = TrackedPartners(self, e.partner_tracker, e.partner_clips, e.partner_players)
        # both fighters choosing clip-player commands, moved by the tracker (aip.commanded_fighters)
        self.commanded = None
        if cfg.env.fighter_drive == "commanded":
            from aip.commanded_fighters import CommandedFighters

            if self._stand_key < 0:
                raise ValueError("env.fighter_drive = 'commanded' starts from the arena's stand keyframe: the arena has none")
            self.commanded = CommandedFighters(self)
        # both fighters composing the reference their tracker follows (aip.proposed_fighters)
        self.proposed = None
        if cfg.env.fighter_drive == "proposed":
            from aip.proposed_fighters import ProposedFighters

            if self._stand_key < 0:
                raise ValueError("env.fighter_drive = 'proposed' starts from the arena's stand keyframe: the arena has none")
            self.proposed = ProposedFighters(self)
            self.act_size = self.proposed.act_size
        # the fighters that follow their own clip players by a tracker, either kind
        self.clip_fighters = self.commanded if self.commanded is not None else self.proposed
        # which glove touched which target body of the opponent at the copy's last step (a touch
        # scores once, aip.strikes)
        G, Tb = self._glove_geoms.shape[1], len(np.unique(L[0].target_body_ids))
        self.touching = np.zeros((self.num_envs, self.num_fighters, G, Tb), dtype=bool)

    def tracked_drive(self, tracker_path: str, clips_path: str, who: str):
        """The tracked drive (aip.tracked_drive) of this env's clip-player boxers; the warp
        backend's keeps their roots on the host and runs the tracker on its device."""
        from aip.tracked_drive import TrackedDrive

        return TrackedDrive(self, tracker_path, clips_path, who)

    def host_steps(self) -> np.ndarray:
        """(N,) policy steps of each copy's episode so far, on the host (the commanded fighters'
        decisions count them)."""
        return self.steps

    def _init_sim(self, model: mujoco.MjModel) -> None:
        """The batch of arena copies and the arrays bound to it (the warp backend's override puts
        them on its device)."""
        # persistent: one MjData per copy, so that the position and velocity stages computed at
        # the end of a step (to read body poses at the new state) are reused by the next step
        self.batch = mujoco.batch.Batch(model, self.num_envs, self.cfg.sim.num_threads, persistent=True)
        self.qpos = self.batch.bind("qpos")
        self.qvel = self.batch.bind("qvel")
        self.ctrl = self.batch.bind("ctrl")
        self.xpos = self.batch.bind("xpos")
        self.geom_xpos = self.batch.bind("geom_xpos")
        self.geom_xmat = self.batch.bind("geom_xmat")
        self.xfrc = self.batch.bind("xfrc_applied")  # (N, nbody, 6)
        self.subtree_com = self.batch.bind("subtree_com")  # (N, nbody, 3), of the last forward pass

    # --- raw state ------------------------------------------------------------------------

    def gather(self, ids: np.ndarray | None = None) -> RawState:
        """RawState (n, F, ...) of copies ids (default all) as they are now, float32 torch."""
        rows = slice(None) if ids is None else ids
        qpos = self.qpos[rows][:, self._qpos_idx]
        qvel = self.qvel[rows][:, self._qvel_idx]
        xpos = self.xpos[rows][:, self._body_idx]
        return RawState(
            torch.from_numpy(qpos).float(),
            torch.from_numpy(qvel).float(),
            torch.from_numpy(xpos).float(),
        )

    # --- falls ----------------------------------------------------------------------------

    def lowest_point(self, geom_ids: np.ndarray, ids: np.ndarray | None = None) -> np.ndarray:
        """(n, G) height of the lowest point of each geom, from its shape and pose."""
        rows = slice(None) if ids is None else ids
        return lowest_point(
            self.geom_xpos[rows][:, geom_ids, 2], self.geom_xmat[rows][:, geom_ids],
            self._geom_size[geom_ids], self._geom_type[geom_ids], self._geom_rbound[geom_ids],
        )  # fmt: skip

    def fallen(self, ids: np.ndarray | None = None) -> np.ndarray:
        """(n, F) bool: a non-foot geom of fighter f touches the floor."""
        margin = self.cfg.env.fall_contact_margin_m
        low = np.split(self.lowest_point(self._fall_geoms_all, ids) < margin, self._fall_split, axis=-1)
        return np.stack([g.any(-1) for g in low], -1)

    # --- resets ---------------------------------------------------------------------------

    def _draw(self, cdf: np.ndarray, n: int) -> np.ndarray:
        """n indices drawn with the probabilities whose cumulative sums are cdf."""
        return np.minimum(
            np.searchsorted(cdf, self.rng.random(n) * cdf[-1], side="right"), len(cdf) - 1
        )

    def _sample_reset(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """(n, F, 35) qpos and (n, F, 34) qvel of fresh episodes."""
        if self.clip_fighters is not None:
            return self._sample_stand_reset(n)
        pool, rng, F = self.pool, self.rng, self.num_fighters
        qpos = np.zeros((n, F, self._qpos_idx.shape[1]))
        qvel = np.zeros((n, F, self._qvel_idx.shape[1]))
        has_pairs = len(pool.pair_w) > 0
        use_pair = rng.random(n) < (self.cfg.env.rsi_interaction_frac if has_pairs else 0.0)
        yaw = rng.uniform(-np.pi, np.pi, n)

        k = int(use_pair.sum())
        if k:
            frame = self._draw(self._pair_cdf, k)
            pq, pv = pool.pair_qpos[frame], pool.pair_qvel[frame]
            mid = pq[:, :, 0:2].mean(1)
            for f in range(F):
                qpos[use_pair, f], qvel[use_pair, f] = place(
                    pq[:, f], pv[:, f], yaw[use_pair], np.zeros((k, 2)), mid
                )

        k = n - k
        if k:
            lo, hi = self.cfg.env.rsi_distance_m
            dist = rng.uniform(lo, hi, k)
            base_yaw = yaw[~use_pair]
            for f in range(F):
                frame = self._draw(self._single_cdf, k)
                sq, sv = pool.single_qpos[frame], pool.single_qvel[frame]
                # fighter 0 at -d/2 facing +x, fighter 1 at +d/2 facing -x, then turned by base_yaw
                facing = base_yaw + (0.0 if f == 0 else np.pi)
                turn = facing - heading_np(sq[:, 3:7])
                side = -0.5 if f == 0 else 0.5
                xy = np.stack([np.cos(base_yaw), np.sin(base_yaw)], -1) * (side * dist)[:, None]
                qpos[~use_pair, f], qvel[~use_pair, f] = place(sq, sv, turn, xy, sq[:, 0:2])
        if self.cfg.env.rsi_keyframe_frac > 0 and self.model.nkey:
            # some episodes start where the demo starts its bouts: the stand keyframe
            use_key = rng.random(n) < self.cfg.env.rsi_keyframe_frac
            k = int(use_key.sum())
            key_qpos = self.model.key_qpos[self._stand_key]
            noise = self.cfg.env.rsi_keyframe_qvel_noise
            for f in range(F):
                qpos[use_key, f] = key_qpos[self._qpos_idx[f]]
                qvel[use_key, f] = rng.normal(0.0, noise, (k, qvel.shape[2]))
        qpos[:, :, 2] += self.cfg.env.rsi_root_height_offset_m
        return qpos, qvel

    def _sample_stand_reset(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Fresh episodes of commanded fighters: both in the stand keyframe's pose (where the clip
        players and the tracker's commanded episodes start), face to face at a distance drawn from
        env.rsi_distance_m, turned as a pair by a random yaw; joint-velocity noise of
        env.rsi_keyframe_qvel_noise."""
        rng, F, e = self.rng, self.num_fighters, self.cfg.env
        qpos = np.zeros((n, F, self._qpos_idx.shape[1]))
        qvel = np.zeros((n, F, self._qvel_idx.shape[1]))
        base_yaw = rng.uniform(-np.pi, np.pi, n)
        dist = rng.uniform(*e.rsi_distance_m, n)
        key_qpos = self.model.key_qpos[self._stand_key]
        for f in range(F):
            q = np.tile(key_qpos[self._qpos_idx[f]], (n, 1))
            facing = base_yaw + (0.0 if f == 0 else np.pi)
            side = -0.5 if f == 0 else 0.5
            xy = np.stack([np.cos(base_yaw), np.sin(base_yaw)], -1) * (side * dist)[:, None]
            turn = facing - heading_np(q[:, feat.QPOS_ROOT_QUAT])
            qpos[:, f], _ = place(q, qvel[:, f], turn, xy, q[:, 0:2])
            hinges = qvel.shape[2] - feat.QVEL_JOINTS_START
            qvel[:, f, feat.QVEL_JOINTS_START :] = rng.normal(0.0, e.rsi_keyframe_qvel_noise, (n, hinges))
        qpos[:, :, 2] += e.rsi_root_height_offset_m
        return qpos, qvel

    def _reset_ids(self, ids: np.ndarray) -> None:
        if len(ids) == 0:
            return
        qpos, qvel = self._sample_reset(len(ids))
        self._draw_partners(ids, qpos)
        self.batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)
        self.xfrc[ids] = 0.0
        rows_q = self.qpos[ids]
        rows_v = self.qvel[ids]
        rows_c = self.ctrl[ids]
        for f in range(self.num_fighters):
            rows_q[:, self._qpos_idx[f]] = qpos[:, f]
            rows_v[:, self._qvel_idx[f]] = qvel[:, f]
            # PD targets start at the pose itself
            hinge = qpos[:, f, feat.QPOS_JOINTS_START :]
            lo, hi = self.layout.fighters[f].ctrl_low, self.layout.fighters[f].ctrl_high
            rows_c[:, self._act_idx[f]] = np.clip(hinge, lo, hi)
        self.qpos[ids] = rows_q
        self.qvel[ids] = rows_v
        self.ctrl[ids] = rows_c
        self.batch.forward(ids, stage=STAGE)
        self.steps[ids] = 0
        self.touching[ids] = False
        if self.tracked is not None:
            self.tracked.start(ids, self.rng)
        if self.clip_fighters is not None:
            self.clip_fighters.start(ids)

    def _draw_partners(self, ids: np.ndarray, qpos: np.ndarray) -> None:
        """Whether each fresh episode of copies ids has a partner, and which fighter it is."""
        frac = self.cfg.env.partner_frac
        if frac <= 0:
            self.partner[ids] = -1
            return
        n = len(ids)
        may = self._partner_choices
        who = np.where(self.rng.random(n) < frac, may[self.rng.integers(0, len(may), n)], -1)
        self.partner[ids] = who
        held = who >= 0
        self.partner_pose[ids[held]] = qpos[held, who[held]]
        self.partner_frame[ids] = -1
        if self._partners_play_clips and self.tracked is None and self.commanded is None:
            self._start_partner_clips(ids[held])

    def _start_partner_clips(self, c: np.ndarray) -> None:
        """Partners of copies c start a single-actor clip at a drawn frame, placed where their
        pose target stands and facing where it faces (as the runtime's puppet starts a clip)."""
        if not len(c):
            return
        frame = self._draw(self._single_cdf, len(c))
        clip = self.pool.single_qpos[frame]
        pose = self.partner_pose[c]
        self.partner_frame[c] = frame
        self.partner_place[c, 0] = heading_np(pose[:, 3:7]) - heading_np(clip[:, 3:7])
        self.partner_place[c, 1:3] = pose[:, 0:2]
        self.partner_place[c, 3:5] = clip[:, 0:2]

    def _advance_partner_clips(self, c: np.ndarray) -> None:
        """One policy step of the partners' clips of copies c: their pose targets move on."""
        playing = c[self.partner_frame[c] >= 0]
        if not len(playing):
            return
        nxt = self._single_next[self.partner_frame[playing]]
        self._start_partner_clips(playing[nxt < 0])  # at a clip's end, the next one
        self.partner_frame[playing[nxt >= 0]] = nxt[nxt >= 0]
        at = self.partner_place[playing]
        still = np.zeros((len(playing), self._qvel_idx.shape[1]))
        frames = self.pool.single_qpos[self.partner_frame[playing]]
        target, _ = place(frames, still, at[:, 0], at[:, 1:3], at[:, 3:5])
        self.partner_pose[playing] = target

    def hold_as_partner(self, fighter: int) -> None:
        """Make fighter a partner in every copy, starting from the pose it has now (for
        evaluation; the episodes after the next resets draw partners as configured)."""
        self.partner[:] = fighter
        self.partner_pose[:] = self.qpos[:, self._qpos_idx[fighter]]
        self.partner_frame[:] = -1
        if self.tracked is not None:
            self.tracked.start(np.arange(self.num_envs), self.rng)
        elif self.commanded is not None:
            self.commanded.start_partners(np.arange(self.num_envs))
        elif self._partners_play_clips:
            self._start_partner_clips(np.arange(self.num_envs))

    def _drive_partners(self, ids: np.ndarray) -> None:
        """Move the partners' targets on by a policy step and write their actuator targets (the
        physical drive's forces follow every physics step: _apply_help)."""
        who = self.partner[ids]
        if (who < 0).all():
            return
        if self.tracked is not None:
            self.tracked.write_ctrl(ids)
            return
        for f in range(self.num_fighters):
            c = ids[who == f]
            if not len(c):
                continue
            q = self.qpos[c]
            me, opp = q[:, self._qpos_idx[f]], q[:, self._qpos_idx[1 - f]]
            pose = self._move_partner_targets(c, me[:, 0:3], opp[:, 0:3])
            lo, hi = self.layout.fighters[f].ctrl_low, self.layout.fighters[f].ctrl_high
            rows = self.ctrl[c]
            rows[:, self._act_idx[f]] = np.clip(pose[:, feat.QPOS_JOINTS_START :], lo, hi)
            self.ctrl[c] = rows

    def _move_partner_targets(self, c: np.ndarray, me: np.ndarray, opp: np.ndarray) -> np.ndarray:
        """One policy step of the targets of the partners of copies c, on the host (both backends):
        their clips move on, the target is held within reach of the body and turned toward the
        opponent; me, opp (k, 3) the partner's and its opponent's root positions now. Returns the
        new targets (k, 35), also in partner_pose."""
        dt = self.cfg.derived.policy_dt_s
        self._advance_partner_clips(c)
        pose = self.partner_pose[c]
        held = partner.hold_within(pose[:, 0:2], me[:, 0:2])
        turned = partner.face(pose[:, 3:7], me, opp, dt)
        # the clip's placement follows: shifted with the target, turned about it
        turn = heading_np(turned) - heading_np(pose[:, 3:7])
        at = self.partner_place[c]
        at[:, 1:3] += held - pose[:, 0:2]
        offset = np.concatenate([at[:, 1:3] - held, np.zeros((len(c), 1))], -1)
        at[:, 1:3] = held + rotate_z(offset, turn)[:, 0:2]
        at[:, 0] += turn
        self.partner_place[c] = at
        pose[:, 0:2], pose[:, 3:7] = held, turned
        self.partner_pose[c] = pose
        return pose

    def partner_wrench(self, c: np.ndarray, f: int, target_qpos: np.ndarray,
                       target_qvel: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(k, 3) world force and torque of the physical drive (aip.partner.root_wrench) on
        fighter f's root in copies c, toward target_qpos (k, 35) moving at target_qvel (k, 34;
        None: at rest, as the partners' held targets), for the state the copies are in now."""
        me, vel = self.qpos[c][:, self._qpos_idx[f]], self.qvel[c][:, self._qvel_idx[f]]
        tv = np.zeros((len(c), self._qvel_idx.shape[1])) if target_qvel is None else target_qvel
        return partner.root_wrench(
            me[:, 0:3], me[:, 3:7], vel[:, 0:3], vel[:, 3:6], target_qpos[:, 0:3], target_qpos[:, 3:7],
            self._fighter_mass[f], self._gravity, tv[:, 0:3], tv[:, 3:6],
        )  # fmt: skip

    def assist_torque(self, c: np.ndarray, f: int, strength: float) -> np.ndarray:
        """(k, 3) the balance assist's world torque (aip.assist) on fighter f's root in copies c,
        for the state the copies are in now."""
        q, v = self.qpos[c][:, self._qpos_idx[f]], self.qvel[c][:, self._qvel_idx[f]]
        feet = self.xpos[c][:, self._foot_idx[f]].mean(1)
        root = self._body_idx[f, 0]
        return assist.balance_torque(
            self.subtree_com[c, root], feet, q[:, 3:7], v[:, 3:6], self._fighter_mass[f], self._gravity, strength
        )

    def _apply_help(self, ids: np.ndarray, partners: bool = True) -> None:
        """The applied forces of the coming physics step of copies ids, from their state now: the
        physical drive of partners (gravity cancelled on their bodies, the root spring toward the
        held target) and the balance assist of the fighter acting against a partner, as the
        runtime applies them before every physics step (core Arena::tick)."""
        who = self.partner[ids]
        if partners and self.tracked is None:
            for f in range(self.num_fighters):
                c = ids[who == f]
                if not len(c):
                    continue
                force, torque = self.partner_wrench(c, f, self.partner_pose[c])
                x = self.xfrc[c]
                x[:] = 0.0
                x[:, self._subtree[f], 2] = self._gravity * self.model.body_mass[self._subtree[f]]
                root = self._body_idx[f, 0]
                x[:, root, 0:3] += force
                x[:, root, 3:6] += torque
                self.xfrc[c] = x
        strength = self.cfg.env.partner_assist
        if strength <= 0:
            return
        for f in range(self.num_fighters):
            c = ids[(who >= 0) & (who != f)]
            if not len(c):
                continue
            torque = self.assist_torque(c, f, strength)
            root = self._body_idx[f, 0]
            x = self.xfrc[c]
            x[:, root] = 0.0
            x[:, root, 3:6] = torque
            self.xfrc[c] = x

    def reset_to_keyframe(
        self, key: str, qvel_noise: float = 0.0, seed: int | None = None
    ) -> RawState:
        """Put every copy at the model's keyframe `key` (both fighters, and its ctrl), with
        Gaussian joint-velocity noise of std `qvel_noise` so that deterministic policies still
        see different bouts; the demo starts its bouts from the `stand` keyframe this way.
        Later auto-resets draw from the reset pool as usual. Returns the raw state."""
        model, n = self.model, self.num_envs
        k = model.key(key).id
        rng = np.random.default_rng(seed)
        ids = np.arange(n)
        self.batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)
        self.qpos[ids] = np.tile(model.key_qpos[k], (n, 1))
        self.qvel[ids] = rng.normal(0.0, qvel_noise, (n, model.nv)) if qvel_noise else 0.0
        self.ctrl[ids] = np.tile(model.key_ctrl[k], (n, 1))
        self.xfrc[ids] = 0.0
        self.partner[ids] = -1
        self.partner_frame[ids] = -1
        self.batch.forward(ids, stage=STAGE)
        self.steps[ids] = 0
        self.touching[ids] = False
        if self.clip_fighters is not None:
            self.clip_fighters.start(ids)
        return self.gather()

    def reset(self, seed: int | None = None) -> EnvState:
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self._reset_ids(np.arange(self.num_envs))
        raw = self.gather()
        N, F, dev = self.num_envs, self.num_fighters, self.device
        zeros = torch.zeros(N, F, device=dev)
        no = torch.zeros(N, dtype=torch.bool, device=dev)
        return EnvState(
            raw, raw, zeros, zeros.bool(), no, no, torch.zeros(N, dtype=torch.long, device=dev), no, zeros.bool()
        )

    # --- strikes and hits (aip.strikes) ----------------------------------------------------

    def _init_strikes(self, model: mujoco.MjModel) -> None:
        L = self.layout.fighters
        self._glove_geoms = np.stack([f.glove_geom_ids for f in L])  # (F, G)
        self._target_geoms = np.stack([f.target_geom_ids for f in L])  # (F, T)
        self._root_rows = np.array([f.body_ids[0] for f in L])
        self.strikes_known = self._glove_geoms.size > 0 and self._target_geoms.size > 0
        if not self.strikes_known:
            return
        G = mujoco.mjtGeom
        t = self._target_geoms[0]
        kind = model.geom_type[t]
        sphere, capsule = kind == G.mjGEOM_SPHERE, kind == G.mjGEOM_CAPSULE
        bodies = L[0].target_body_ids
        self.strike_geometry = strikes.StrikeGeometry(
            glove_radius=model.geom_size[self._glove_geoms[0], 0].copy(),
            # other shapes than spheres and capsules: the sphere of their bounding radius
            target_radius=np.where(sphere | capsule, model.geom_size[t, 0], model.geom_rbound[t]),
            target_half_length=np.where(capsule, model.geom_size[t, 1], 0.0),
            target_body=np.array([list(dict.fromkeys(bodies.tolist())).index(b) for b in bodies]),
        )
        self._poses_before: strikes.GeomPoses | None = None

    def target_body_ids(self, fighter: int) -> list[int]:
        """The MuJoCo ids of fighter's target bodies, in the order of the touches' last axis."""
        return list(dict.fromkeys(self.layout.fighters[fighter].target_body_ids.tolist()))

    def geom_poses(self, ids: np.ndarray) -> strikes.GeomPoses:
        """Glove and target poses of copies ids as they are now."""
        gx = self.geom_xpos[ids]
        return strikes.GeomPoses(
            root=self.xpos[ids][:, self._root_rows],
            glove=gx[:, self._glove_geoms],
            target=gx[:, self._target_geoms],
            # row-major geom_xmat: the local z axis in world is column 2 (entries 2, 5, 8)
            target_axis=self.geom_xmat[ids][:, self._target_geoms][..., 2::3],
        )

    def _remember_poses(self, ids: np.ndarray) -> None:
        if not self.strikes_known:
            return
        if self._poses_before is None:
            self._poses_before = self.geom_poses(np.arange(self.num_envs))
        now = self.geom_poses(ids)
        for k in ("root", "glove", "target", "target_axis"):
            getattr(self._poses_before, k)[ids] = getattr(now, k)

    def _strike_terms(self, ids: np.ndarray) -> StrikeStep:
        """The strike term, the rule's hits and the touches of copies ids after their step."""
        n, F = len(ids), self.num_fighters
        if not self.strikes_known:
            no = np.zeros((n, F), dtype=bool)
            return StrikeStep(np.zeros((n, F)), no, no.copy(), self.touching[ids])
        e, dt = self.cfg.env, self.cfg.derived.policy_dt_s
        b = self._poses_before
        before = strikes.GeomPoses(b.root[ids], b.glove[ids], b.target[ids], b.target_axis[ids])
        after = self.geom_poses(ids)
        strike = (
            strikes.strike_speed(before, after, dt, e.task_strike_speed_m_s, e.task_strike_reach_m)
            if e.task_w_strike
            else np.zeros((n, F))
        )
        touching, closing = strikes.touches(before, after, self.strike_geometry, dt)
        landed = strikes.new_hits(touching, closing, self.touching[ids], e.hit_speed_m_s)
        return StrikeStep(
            strike, landed.any(axis=(-1, -2)), strikes.pressing(touching, closing, e.hit_speed_m_s), touching, landed
        )

    # --- task terms (default weight 0) ------------------------------------------------------

    def task_reward(
        self, raw: RawState, strike=None, landed=None, taken=None
    ) -> torch.Tensor:
        """(n, F) the weighted task terms; strike, landed, taken: (n, F) from _strike_terms."""
        e = self.cfg.env
        opp = swap_fighters(raw)
        dev = raw.qpos.device
        r = torch.zeros(raw.qpos.shape[:2], device=dev)
        if e.task_w_facing:
            r = r + e.task_w_facing * feat.facing_cos(raw, opp)
        if e.task_w_distance:
            d = feat.root_distance(raw, opp)
            r = r + e.task_w_distance * torch.exp(-((d - e.task_distance_m) ** 2) / 0.25)
        if e.task_w_strike and strike is not None:
            r = r + e.task_w_strike * torch.as_tensor(strike, device=dev).float()
        if e.task_w_hit and landed is not None:
            r = r + e.task_w_hit * torch.as_tensor(landed, device=dev).float()
        if e.task_w_hit_taken and taken is not None:
            r = r - e.task_w_hit_taken * torch.as_tensor(taken, device=dev).float()
        return r

    # --- step -----------------------------------------------------------------------------

    def step(self, actions: torch.Tensor) -> EnvState:
        """Apply normalised actions (N, F, A) (commanded fighters: (N, F) action indices), step
        substeps physics steps, auto-reset."""
        return self.step_wait(self.step_async(actions, inline=True))

    # The CPU backend can also step a group of copies on a worker thread while the caller
    # computes the next actions of another group (the training loop's pipeline):
    #   handle = env.step_async(actions_g, ids_g); ...; state_g = env.step_wait(handle)
    # state_g then holds the rows of ids_g only. Groups must not overlap while in flight.

    def step_ctrl(self, ctrl: np.ndarray) -> EnvState:
        """step() with actuator targets (N, F, A) instead of normalised actions: what an exported
        policy gives (its graph ends in action_to_ctrl), written as the runtime writes it."""
        return self.step_wait(self.step_async(None, inline=True, ctrl=ctrl))

    def step_async(
        self, actions: torch.Tensor | None, ids: np.ndarray | None = None, inline: bool = False,
        ctrl: np.ndarray | None = None,
    ) -> _StepHandle:
        """Write the actions (or the actuator targets ctrl, (n, F, A)) of copies ids and start
        their physics (on the worker thread, or here and now if inline)."""
        ids = np.arange(self.num_envs) if ids is None else np.asarray(ids)
        if self.commanded is not None:
            return self._step_commanded_async(actions, ids, inline, ctrl)
        if self.proposed is not None:
            return self._step_proposed_async(actions, ids, inline, ctrl)
        if ctrl is None:
            ctrl = feat.action_to_ctrl(actions.detach().cpu().float(), self.ctrl_low, self.ctrl_high).numpy()
        rows = self.ctrl[ids]
        for f in range(self.num_fighters):
            rows[:, self._act_idx[f]] = ctrl[:, f]
        self.ctrl[ids] = rows
        self._drive_partners(ids)
        if self.tracked is not None:
            # aip.tracked_partner steps these copies itself: their assist is held over the step
            self._apply_help(ids[self.partner[ids] >= 0], partners=False)
        return self._launch_physics(ids, inline)

    def _step_commanded_async(self, actions, ids: np.ndarray, inline: bool, ctrl) -> _StepHandle:
        """step_async of commanded fighters: actions (n, F) are command indices
        (aip.commanded_fighters); the tracker writes the ctrl."""
        if actions is None or ctrl is not None:
            raise ValueError("env.fighter_drive = 'commanded' steps on action indices (n, F), not on ctrl")
        actions = np.asarray(actions.detach().cpu() if isinstance(actions, torch.Tensor) else actions, dtype=np.int64)
        if actions.shape != (len(ids), self.num_fighters):
            raise ValueError(f"commanded actions have shape {actions.shape}, expected {(len(ids), self.num_fighters)}")
        K = self.commanded.num_actions
        if ((actions < 0) | (actions >= K)).any():
            raise ValueError(f"commanded actions {actions[(actions < 0) | (actions >= K)].tolist()}: must be in [0, {K})")
        decided = self.commanded.decides(ids)
        self.commanded.write_ctrl(ids, actions, decided)
        return self._launch_physics(ids, inline, decided)

    def _step_proposed_async(self, actions, ids: np.ndarray, inline: bool, ctrl) -> _StepHandle:
        """step_async of proposed fighters: actions (n, F, A) are proposals
        (aip.proposed_fighters); the tracker writes the ctrl."""
        if actions is None or ctrl is not None:
            raise ValueError("env.fighter_drive = 'proposed' steps on proposals (n, F, A), not on ctrl")
        actions = np.asarray(actions.detach().cpu() if isinstance(actions, torch.Tensor) else actions, dtype=np.float64)
        if actions.shape != (len(ids), self.num_fighters, self.act_size):
            raise ValueError(f"proposals have shape {actions.shape}, expected {(len(ids), self.num_fighters, self.act_size)}")
        self.proposed.write_ctrl(ids, actions)
        return self._launch_physics(ids, inline)

    def _launch_physics(self, ids: np.ndarray, inline: bool, decided=None) -> _StepHandle:
        """The policy step's physics of copies ids, here (inline) or on the worker thread."""
        warnings_before = self.batch.warning[ids][:, BAD_STATE_WARNINGS, 1].copy()
        self._remember_poses(ids)
        if inline:
            future = Future()
            future.set_result(self._physics(ids))
        else:
            future = self._worker().submit(self._physics, ids)
        return _StepHandle(ids, future, warnings_before, decided)

    def _worker(self):
        if getattr(self, "_pool", None) is None:
            self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="arena")
        return self._pool

    def _physics(self, ids: np.ndarray) -> np.ndarray:
        """Step copies ids (runs on the worker thread); the ids whose simulation raised. Copies
        with a partner step one physics step at a time, their help recomputed before each."""
        if self.clip_fighters is not None:
            try:
                self.clip_fighters.physics(ids, STAGE)
            except mujoco.batch.SimulationError as err:
                return np.asarray(err.ids)
            return np.zeros(0, dtype=int)
        if self.tracked is not None and (self.partner[ids] >= 0).any():
            try:
                self.tracked.physics(ids, STAGE)
            except mujoco.batch.SimulationError as err:
                return np.asarray(err.ids)
            return np.zeros(0, dtype=int)
        helped = ids[self.partner[ids] >= 0]
        plain = ids[self.partner[ids] < 0]
        raised: list[np.ndarray] = []

        def step(rows: np.ndarray, nstep: int) -> None:
            try:
                self.batch.step(ids=rows if len(rows) < self.num_envs else None, nstep=nstep, stage=STAGE)
            except mujoco.batch.SimulationError as err:
                raised.append(np.asarray(err.ids))

        if len(plain):
            step(plain, self.substeps)
        for _ in range(self.substeps if len(helped) else 0):
            self._apply_help(helped)
            step(helped, 1)
        return np.unique(np.concatenate(raised)) if raised else np.zeros(0, dtype=int)

    def step_wait(self, handle: _StepHandle, then=None) -> EnvState:
        """Finish a step_async; `then()` (if given) runs as soon as the physics has finished,
        before the post-processing, to launch the next group's physics."""
        ids = handle.ids
        raised = handle.future.result()
        if then is not None:
            then()
        failed = np.isin(ids, raised)
        # MuJoCo resets a copy whose state blew up (and counts a warning): treat it as a failure
        failed |= (self.batch.warning[ids][:, BAD_STATE_WARNINGS, 1] > handle.warnings_before).any(
            -1
        )
        failed |= ~np.isfinite(self.qpos[ids]).all(-1)
        self.sim_failures += int(failed.sum())

        self.steps[ids] += 1
        steps = self.steps[ids]
        next_raw = self.gather(ids)
        fell = self.fallen(ids) | failed[:, None]
        truncated = (steps >= self.episode_steps_max) & ~fell.any(-1)
        done = fell.any(-1) | truncated
        terms = self._strike_terms(ids)
        strike = terms.strike
        landed = terms.landed & ~failed[:, None]
        # the hit terms pay the rule's hits (env.task_hit_onset_only) or every pressing step
        paid_landed = landed if self.cfg.env.task_hit_onset_only else terms.pressing & ~failed[:, None]
        paid_taken = strikes.opponent(paid_landed).copy()
        # a copy that ends here starts its next episode untouched
        self.touching[ids] = terms.touching & ~done[:, None, None, None]
        acting = self.partner[ids][:, None] != np.arange(self.num_fighters)[None]
        scale = self.cfg.env.partner_task_scale
        if scale != 1.0:
            # punching a partner pays more: the twin's exchange does not start against it
            facing_partner = acting & (self.partner[ids] >= 0)[:, None]
            strike = np.where(facing_partner, scale * strike, strike)
            paid_landed = np.where(facing_partner, scale * paid_landed, paid_landed)
        task = self.task_reward(next_raw, strike, paid_landed, paid_taken)
        episode_steps = np.where(done, steps, 0)

        ended = ids[done]
        self._reset_ids(ended)
        raw = self.gather(ids) if len(ended) else next_raw
        if failed.any():  # the failed copies' pre-reset state is not usable data
            next_raw = RawState(
                *(
                    torch.where(_rows(torch.from_numpy(failed), t), r, t)
                    for t, r in zip(next_raw, raw)
                )
            )
        return EnvState(
            raw=raw,
            next_raw=next_raw,
            task=task.float(),
            terminated=torch.from_numpy(fell),
            done=torch.from_numpy(done),
            truncated=torch.from_numpy(truncated),
            episode_steps=torch.from_numpy(episode_steps),
            sim_failed=torch.from_numpy(failed),
            hits=torch.from_numpy(landed),
            acting=torch.from_numpy(acting),
            hits_by_body=None if terms.hits is None else terms.hits & ~failed[:, None, None, None],
            decided=None if handle.decided is None else torch.from_numpy(handle.decided),
        )

    # --- resume ---------------------------------------------------------------------------

    def state_dict(self) -> dict:
        return {
            "sim_state": self.batch.state.copy(),
            "steps": self.steps.copy(),
            "touching": self.touching.copy(),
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
        if state["sim_state"].shape != self.batch.state.shape:
            raise ValueError(
                f"saved simulator state has shape {state['sim_state'].shape}, "
                f"this arena batch {self.batch.state.shape} (num_envs or model changed?)"
            )
        self.batch.state[:] = state["sim_state"]
        self.batch.forward(stage=STAGE)
        self.steps[:] = state["steps"]
        # absent in checkpoints written before they existed
        self.touching[:] = state.get("touching", False)
        self.partner[:] = state.get("partner", -1)
        self.partner_pose[:] = state.get("partner_pose", 0.0)
        self.partner_frame[:] = state.get("partner_frame", -1)
        self.partner_place[:] = state.get("partner_place", 0.0)
        self.rng.bit_generator.state = state["rng"]
        self.sim_failures = state["sim_failures"]
        if self.tracked is not None and state.get("tracked") is not None:
            self.tracked.load_state_dict(state["tracked"])
        if self.commanded is not None:
            if state.get("commanded") is None:
                raise ValueError("the checkpoint has no commanded fighters' state: it was not a run of env.fighter_drive = 'commanded'")
            self.commanded.load_state_dict(state["commanded"])
        if self.proposed is not None:
            if state.get("proposed") is None:
                raise ValueError("the checkpoint has no proposed fighters' state: it was not a run of env.fighter_drive = 'proposed'")
            self.proposed.load_state_dict(state["proposed"])


@dataclass
class StrikeStep:
    """What the strike and hit rules found in a step, for n copies (aip.strikes)."""

    strike: np.ndarray  # (n, F) the strike term
    landed: np.ndarray  # (n, F) bool: fighter f landed a hit (the rule's)
    pressing: np.ndarray  # (n, F) bool: some touch of f closed at the hit speed (the every-step term)
    touching: np.ndarray  # (n, F, G, Tb) bool: the touches now
    hits: np.ndarray | None = None  # (n, F, G, Tb) bool: the hits, glove by glove and body by body


@dataclass
class _StepHandle:
    ids: np.ndarray
    future: object
    warnings_before: np.ndarray
    decided: np.ndarray | None = None  # commanded fighters: whose actions were issued


def lowest_point(z: np.ndarray, xmat: np.ndarray, size: np.ndarray, gtype: np.ndarray, rbound: np.ndarray) -> np.ndarray:
    """(n, G) height of the lowest point of G geoms in n copies, numpy or torch (the fall rule, docs/rules.md; the
    runtime's geom_lowest_point): their centres' heights z (n, G), row-major rotations xmat
    (n, G, 9), sizes (G, 3), MuJoCo types (G,) and bounding radii (G,). Spheres, capsules, boxes,
    cylinders and ellipsoids exactly, other shapes by their bounding radius."""
    X = xp.ns(z)
    rz = abs(xmat[..., 6:9])  # |world z . local axis j|: row 2 of R
    size, rbound = xp.like(size, z), xp.like(rbound, z)
    G = mujoco.mjtGeom
    sphere, capsule, box = (gtype == G.mjGEOM_SPHERE), (gtype == G.mjGEOM_CAPSULE), (gtype == G.mjGEOM_BOX)
    # spheres, capsules and boxes: extent below the centre = const + sum_j |R_zj| w_j
    const = X.where(xp.like(sphere | capsule, z), size[:, 0], 0.0)
    w = X.where(xp.like(box[:, None], z), size, 0.0)
    w[:, 2] += X.where(xp.like(capsule, z), size[:, 1], 0.0)
    ext = const + (rz * w).sum(-1)
    other = ~(sphere | capsule | box)
    if other.any():
        o = np.flatnonzero(other).tolist()  # host indices: no device sync in the torch case
        ro, so, to = rz[:, o], size[o], gtype[o]
        cylinder = so[:, 0] * X.sqrt(xp.clip(1 - ro[..., 2] ** 2, 0, 1)) + so[:, 1] * ro[..., 2]
        ellipsoid = X.sqrt(((ro * so) ** 2).sum(-1))
        bound = rbound[o].expand(cylinder.shape) if X is torch else np.broadcast_to(rbound[o], cylinder.shape)
        ext[:, o] = X.where(
            xp.like(to == G.mjGEOM_CYLINDER, z), cylinder, X.where(xp.like(to == G.mjGEOM_ELLIPSOID, z), ellipsoid, bound)
        )
    return z - ext


def _cdf(weights: np.ndarray) -> np.ndarray:
    w = np.asarray(weights, dtype=np.float64)
    if len(w) and (w < 0).any():
        raise ValueError("reset frame weights must be >= 0")
    return np.cumsum(w) if len(w) else np.zeros(1)


def _rows(mask: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
    return mask.reshape(mask.shape + (1,) * (like.dim() - 1))


def swap_fighters(raw: RawState) -> RawState:
    """The same state seen from the other fighter: fighter axis (dim 1) reversed (F = 2)."""
    return RawState(*(t.flip(1) for t in raw))


def observations(spec: FeatureSpec, raw: RawState) -> torch.Tensor:
    """(N, F, obs) observation of every fighter, each against its opponent."""
    return feat.observation_both(spec, raw)
