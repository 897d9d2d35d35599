"""Commanded references: tracker episodes whose reference is the runtime's clip player driven by
a command player, as the player's boxer of spar mode is (`aip.clip_player`, `aip.command_player`).

The data clips alone never show the tracker what the player's boxer asks of it: a start from the
stand keyframe blending into the guard, blends between any two clips, guard loops restarting,
one-shot moves handing back to the guard, and the auto-face turn. Episodes of this kind do:

    refs = CommandedReferences(model, layout, clips, players, physics_dt, substeps, offsets, N, F)
    refs.start(e, f, body_qpos, seed)     # the clip player starts where the body stands
    refs.tick(e, f, me, opp)              # a game tick: the command player plays, auto-face turns
    refs.peek(rows)                       # the poses at the offsets of (e, f) rows (k, 2)
    refs.advance(rows, me, opp, hold_m)   # one policy step of rows: clips, the mid tick, hold, peek
    refs.frames[e, f]                     # (R, 35) poses at the offsets (peeked), what the tracker sees
    refs.sample(rows)                     # the reference now of (e, f) rows, for the reward

Per policy step the order is the runtime's (aip.tracked_partner): a tick, the peek, the tracker's
ctrl, the physics, the second tick halfway. Coarser than the runtime, for speed: the clip player
steps a game tick at a time (the runtime: a physics step), peeks in policy steps, and is held
within reach of the body once per policy step. The clip players of all N x F slots are one
`aip.clip_batch.BatchClipPlayer`, stepped and peeked for all rows at once (the slots are
independent: the command players read only their own slot and the bodies); the command players
tick per slot.
"""

from __future__ import annotations

import copy
from pathlib import Path

import mujoco
import numpy as np

from aip import command_player as cp
from aip.clip_batch import BatchClipPlayer, SlotPlayer
from aip.clip_player import load_library
from aip.tracker import reward as rw
from aip.tracker.reference import check_library, hinge_ranges

TICK_SUBSTEPS = 2  # physics steps per game tick (120 Hz physics, 60 Hz ticks)
DEFAULT_CLIPS = Path(__file__).resolve().parents[3] / "demo_project" / "puppet" / "clips.txt"


class CommandedReferences:
    def __init__(self, model: mujoco.MjModel, layout, clips_path: str, players: list[str],
                 physics_dt: float, substeps: int, offsets, num_envs: int, num_fighters: int):
        path = Path(clips_path) if clips_path else DEFAULT_CLIPS
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no clip library for commanded references (run `make puppet`)")
        self.clips = load_library(path)
        check_library(path, self.clips, hinge_ranges(model, layout.fighters[0].qvel_idx))
        self.players = list(players)
        if not self.players:
            raise ValueError("tracker.command_players: name at least one of script, random, pressing")
        self.model, self.dt, self.substeps = model, physics_dt, substeps
        self.policy_dt = physics_dt * substeps
        self.ahead = np.asarray(offsets, dtype=np.float64) * self.policy_dt
        N, F = num_envs, num_fighters
        self.num_fighters = F
        self.active = np.zeros((N, F), dtype=bool)
        nq = layout.fighters[0].qpos_idx.shape[0]
        # one clip player slot per fighter of every copy (slot e * F + f); the views play it
        self.batch = BatchClipPlayer(self.clips, nq, N * F)
        self.clip_player: list[list[SlotPlayer]] = [[self.batch.slot(e * F + f) for f in range(F)] for e in range(N)]
        self.command_player: list[list] = [[None] * F for _ in range(N)]
        self.time = np.zeros((N, F))
        self.frames = np.zeros((N, F, len(self.ahead), nq))
        self.pose = np.zeros((N, F, nq))
        self.prev_pose = np.zeros((N, F, nq))
        # reference kinematics on fighter 0's slot of the arena (the library's convention)
        self._ids = layout.fighters[0]
        self._data = mujoco.MjData(model)
        self._base = model.key_qpos[0].copy() if model.nkey else model.qpos0.copy()
        self._root = int(self._ids.body_ids[0])

    # --- episodes --------------------------------------------------------------------------

    def start(self, e: int, f: int, body_qpos: np.ndarray, seed: int) -> None:
        k = e * self.num_fighters + f
        self.batch.clear(k)  # as a new clip player
        self.batch.reset(k, body_qpos)
        kind = self.players[seed % len(self.players)]
        self.command_player[e][f] = cp.make_player(kind, self.batch.commands(), seed // len(self.players))
        self.active[e, f] = True
        self.time[e, f] = 0.0
        self.pose[e, f] = self.prev_pose[e, f] = self.batch.pose[k]

    def stop(self, e: int, f: int) -> None:
        self.active[e, f] = False
        self.command_player[e][f] = None

    # --- one policy step -------------------------------------------------------------------

    def tick(self, e: int, f: int, me: np.ndarray, opp: np.ndarray) -> None:
        """A game tick: the command player plays at this slot's clock, auto-face turns toward
        the other boxer. me, opp: the two roots' qpos (7+)."""
        player = self.clip_player[e][f]
        distance = float(np.hypot(*(opp[0:2] - me[0:2])))
        self.command_player[e][f].play(player, self.time[e, f], TICK_SUBSTEPS * self.dt, distance)
        cp.face(player, opp[0:2])

    def _slots(self, rows: np.ndarray) -> np.ndarray:
        rows = np.asarray(rows, dtype=np.int64).reshape(-1, 2)
        return rows[:, 0] * self.num_fighters + rows[:, 1]

    def peek(self, rows: np.ndarray) -> None:
        """The poses at the offsets of (e, f) rows (k, 2), in policy steps (the runtime peeks in
        physics steps)."""
        rows = np.asarray(rows, dtype=np.int64).reshape(-1, 2)
        self.frames[rows[:, 0], rows[:, 1]] = self.batch.peek(self.ahead, self.policy_dt, self._slots(rows))

    def advance(self, rows: np.ndarray, me: np.ndarray, opp: np.ndarray, hold_m: float) -> np.ndarray:
        """The clip players' policy step of (e, f) rows (k, 2) after the physics (me, opp: (k, 7+)
        the roots reached); then the next step's first tick and peek. True where the clip was
        held toward the body."""
        rows = np.asarray(rows, dtype=np.int64).reshape(-1, 2)
        e, f, slots = rows[:, 0], rows[:, 1], self._slots(rows)
        tick_s = TICK_SUBSTEPS * self.dt
        self.prev_pose[e, f] = self.pose[e, f]
        for k in range(0, self.substeps, TICK_SUBSTEPS):  # game ticks; the first one was played
            if k:
                for i in range(len(rows)):
                    self.tick(e[i], f[i], me[i], opp[i])
            self.batch.step(tick_s, slots)
            self.time[e, f] += tick_s
        held = np.zeros(len(rows), dtype=bool)
        if hold_m > 0:
            before = self.batch.pose[slots, 0:2]
            held = self.batch.hold_within(slots, me[:, 0:2], hold_m)
            # the pose before moves with it, so the shift is not a velocity
            self.prev_pose[e[held], f[held], 0:2] += self.batch.pose[slots[held], 0:2] - before[held]
        self.pose[e, f] = self.batch.pose[slots]
        for i in range(len(rows)):
            self.tick(e[i], f[i], me[i], opp[i])
        self.peek(rows)
        return held

    # --- the reward's side -----------------------------------------------------------------

    def sample(self, rows: np.ndarray) -> rw.Sample:
        """The reference now of (e, f) rows (k, 2): pose, finite-difference velocity over the
        policy step (hinges and root position; the root's angular velocity is not rewarded and
        is left 0), body positions and centre of mass by kinematics."""
        e, f = rows[:, 0], rows[:, 1]
        qpos = self.pose[e, f]
        prev = self.prev_pose[e, f]
        nv = qpos.shape[1] - 1
        qvel = np.zeros((len(rows), nv))
        qvel[:, 0:3] = (qpos[:, 0:3] - prev[:, 0:3]) / self.policy_dt
        qvel[:, 6:] = (qpos[:, 7:] - prev[:, 7:]) / self.policy_dt
        xpos, com = self.kinematics(qpos)
        return rw.Sample(qpos=qpos, qvel=qvel, xpos=xpos, com=com)

    def kinematics(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(n, B, 3) world body positions and (n, 3) centres of mass of poses (n, 35)."""
        d, ids = self._data, self._ids
        xpos = np.zeros((len(qpos), len(ids.body_ids), 3))
        com = np.zeros((len(qpos), 3))
        for i, q in enumerate(qpos):
            d.qpos[:] = self._base
            d.qpos[ids.qpos_idx] = q
            mujoco.mj_kinematics(self.model, d)
            mujoco.mj_comPos(self.model, d)
            xpos[i] = d.xpos[ids.body_ids]
            com[i] = d.subtree_com[self._root]
        return xpos, com

    # --- resume ----------------------------------------------------------------------------

    def state_dict(self) -> dict:
        """Per active slot its clip player's state (ClipPlayer.state_dict's layout) and its
        command player, and the arrays."""
        slots = {}
        for e, f in zip(*np.nonzero(self.active)):
            state = self.batch.slot_state(int(e) * self.num_fighters + int(f))
            slots[(int(e), int(f))] = (state, copy.deepcopy(self.command_player[e][f]))
        return {"slots": slots, "time": self.time.copy(), "frames": self.frames.copy(),
                "pose": self.pose.copy(), "prev_pose": self.prev_pose.copy()}

    def load_state_dict(self, state: dict) -> None:
        N, F = self.active.shape
        for e in range(N):
            for f in range(F):
                self.stop(e, f)
        for (e, f), (saved, command) in state["slots"].items():
            self.batch.load_slot_state(e * F + f, saved)
            self.command_player[e][f] = copy.deepcopy(command)
            self.active[e, f] = True
        for k in ("time", "frames", "pose", "prev_pose"):
            getattr(self, k)[:] = state[k]
