"""Commanded references: tracker episodes whose reference is the runtime's clip player driven by
a command player, as the player's boxer of spar mode is (`aip.clip_player`, `aip.command_player`).

The data clips alone never show the tracker what the player's boxer asks of it: a start from the
stand keyframe blending into the guard, blends between any two clips, guard loops restarting,
one-shot moves handing back to the guard, and the auto-face turn. Episodes of this kind do:

    refs = CommandedReferences(model, layout, clips, players, physics_dt, substeps, offsets, N, F)
    refs.start(e, f, body_qpos, seed)     # the clip player starts where the body stands
    refs.tick(e, f, me, opp)               # a game tick: the command player plays, auto-face turns
    refs.advance(e, f, me, opp, hold_m)    # one policy step: physics-step clips, the mid tick, hold
    refs.frames[e, f]                      # (R, 35) poses at the offsets (peeked), what the tracker sees
    refs.sample(rows)                      # the reference now of (e, f) rows, for the reward

Per policy step the order is the runtime's (aip.tracked_partner): a tick, the peek, the tracker's
ctrl, the physics, the second tick halfway. Coarser than the runtime, for speed: the clip player
steps a game tick at a time (the runtime: a physics step), peeks in policy steps, and is held
within reach of the body once per policy step.
"""

from __future__ import annotations

import copy
from pathlib import Path

import mujoco
import numpy as np

from aip import command_player as cp
from aip.clip_player import ClipPlayer, load_library
from aip.tracker import reward as rw

TICK_SUBSTEPS = 2  # physics steps per game tick (120 Hz physics, 60 Hz ticks)
DEFAULT_CLIPS = Path(__file__).resolve().parents[3] / "demo_project" / "puppet" / "clips.txt"


class CommandedReferences:
    def __init__(self, model: mujoco.MjModel, layout, clips_path: str, players: list[str],
                 physics_dt: float, substeps: int, offsets, num_envs: int, num_fighters: int):
        path = Path(clips_path) if clips_path else DEFAULT_CLIPS
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no clip library for commanded references (run `make puppet`)")
        self.clips = load_library(path)
        self.players = list(players)
        if not self.players:
            raise ValueError("tracker.command_players: name at least one of script, random, pressing")
        self.model, self.dt, self.substeps = model, physics_dt, substeps
        self.policy_dt = physics_dt * substeps
        self.ahead = np.asarray(offsets, dtype=np.float64) * self.policy_dt
        N, F = num_envs, num_fighters
        self.active = np.zeros((N, F), dtype=bool)
        self.clip_player: list[list[ClipPlayer | None]] = [[None] * F for _ in range(N)]
        self.command_player: list[list] = [[None] * F for _ in range(N)]
        self.time = np.zeros((N, F))
        nq = layout.fighters[0].qpos_idx.shape[0]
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
        player = ClipPlayer(self.clips, len(body_qpos))
        player.reset(body_qpos)
        kind = self.players[seed % len(self.players)]
        self.clip_player[e][f] = player
        self.command_player[e][f] = cp.make_player(kind, player.commands(), seed // len(self.players))
        self.active[e, f] = True
        self.time[e, f] = 0.0
        self.pose[e, f] = self.prev_pose[e, f] = player.pose

    def stop(self, e: int, f: int) -> None:
        self.active[e, f] = False
        self.clip_player[e][f] = self.command_player[e][f] = None

    # --- one policy step -------------------------------------------------------------------

    def tick(self, e: int, f: int, me: np.ndarray, opp: np.ndarray) -> None:
        """A game tick: the command player plays at this slot's clock, auto-face turns toward
        the other boxer. me, opp: the two roots' qpos (7+)."""
        player = self.clip_player[e][f]
        distance = float(np.hypot(*(opp[0:2] - me[0:2])))
        self.command_player[e][f].play(player, self.time[e, f], TICK_SUBSTEPS * self.dt, distance)
        cp.face(player, opp[0:2])

    def peek(self, e: int, f: int) -> None:
        """The poses at the offsets, in policy steps (the runtime peeks in physics steps)."""
        self.frames[e, f] = self.clip_player[e][f].peek(self.ahead, self.policy_dt)

    def advance(self, e: int, f: int, me: np.ndarray, opp: np.ndarray, hold_m: float) -> bool:
        """The clip player's policy step after the physics (me, opp: the roots reached); then
        the next step's first tick and peek. True when the clip was held toward the body."""
        player = self.clip_player[e][f]
        self.prev_pose[e, f] = self.pose[e, f]
        for k in range(0, self.substeps, TICK_SUBSTEPS):  # game ticks; the first one was played
            if k:
                self.tick(e, f, me, opp)
            player.step(TICK_SUBSTEPS * self.dt)
            self.time[e, f] += TICK_SUBSTEPS * self.dt
        before = player.pose[0:2].copy()
        held = hold_m > 0 and player.hold_within(me[0:2], hold_m)
        if held:  # the pose before moves with it, so the shift is not a velocity
            self.prev_pose[e, f, 0:2] += player.pose[0:2] - before
        self.pose[e, f] = player.pose
        self.tick(e, f, me, opp)
        self.peek(e, f)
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
        slots = {}
        for e, f in zip(*np.nonzero(self.active)):
            state = self.clip_player[e][f].state_dict()
            slots[(int(e), int(f))] = (state, copy.deepcopy(self.command_player[e][f]))
        return {"slots": slots, "time": self.time.copy(), "frames": self.frames.copy(),
                "pose": self.pose.copy(), "prev_pose": self.prev_pose.copy()}

    def load_state_dict(self, state: dict) -> None:
        N, F = self.active.shape
        for e in range(N):
            for f in range(F):
                self.stop(e, f)
        for (e, f), (saved, command) in state["slots"].items():
            player = ClipPlayer.from_state(self.clips, self.pose.shape[-1], saved)
            self.clip_player[e][f], self.command_player[e][f] = player, copy.deepcopy(command)
            self.active[e, f] = True
        for k in ("time", "frames", "pose", "prev_pose"):
            getattr(self, k)[:] = state[k]
