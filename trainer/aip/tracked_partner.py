"""Tracked partners: the player's boxer of spar mode in the trainer (`env.partner_drive =
"tracked"`): a command player (aip.command_player) drives the clip player (aip.clip_player), and
a trained tracker (aip.tracker.policy) drives the boxer's actuators to follow it. No gravity is
cancelled and no spring holds the root: the partner is a boxer of its own mass that staggers and
falls, as the runtime's `PuppetDrive::kTracked` (godot_plugin/src/core/arena.cpp).

Order per policy step of a copy with a tracked partner, as the runtime runs it at 120 Hz physics
and 60 Hz game ticks (two physics steps a tick, two ticks a policy step):

    tick:       the command player plays (a command, or nothing); auto-face sets the turn rate
    policy:     the tracker reads the partner's raw state and the clip player's poses 1, 2, 8
                policy steps ahead (peeked in physics steps) and writes ctrl
    physics x4: the clip player advances one physics step; it is held within 0.25 m of the
                body's root; MuJoCo steps once (the second tick plays before the third step)
"""

from __future__ import annotations

import copy
from pathlib import Path

import mujoco
import numpy as np
import torch

from aip import command_player as cp
from aip.clip_player import ClipPlayer, load_library
from aip.partner import MAX_LAG_M
from aip.tracker.policy import load_tracker

TICK_SUBSTEPS = 2  # physics steps per game tick (120 Hz physics, 60 Hz ticks)
DEFAULT_CLIPS = Path(__file__).resolve().parents[2] / "demo_project" / "puppet" / "clips.txt"


class TrackedPartners:
    def __init__(self, env, tracker_path: str, clips_path: str, players: list[str]):
        self.env = env
        self.tracker, payload = load_tracker(tracker_path)
        self.offsets = list(payload["tracker_spec"]["ref_offsets"])
        path = Path(clips_path) if clips_path else DEFAULT_CLIPS
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no clip library for the tracked partners (run `make puppet`)")
        self.clips = load_library(path)
        self.players = players
        n = env.num_envs
        self.clip_player: list[ClipPlayer | None] = [None] * n
        self.command_player: list = [None] * n
        self.time = np.zeros(n)
        self.dt = env.model.opt.timestep

    def start(self, ids: np.ndarray, rng: np.random.Generator) -> None:
        """Fresh players for the partners of copies ids (env.partner already drawn)."""
        env = self.env
        for c in ids:
            f = env.partner[c]
            if f < 0:
                self.clip_player[c] = self.command_player[c] = None
                continue
            player = ClipPlayer(self.clips, env._qpos_idx.shape[1])
            player.reset(env.qpos[c, env._qpos_idx[f]])
            kind = self.players[int(rng.integers(len(self.players)))]
            self.clip_player[c] = player
            self.command_player[c] = cp.make_player(kind, player.commands(), int(rng.integers(1 << 30)))
            self.time[c] = 0.0

    def _tick(self, c: int) -> None:
        """One game tick of copy c's command player and auto-face."""
        env, f = self.env, self.env.partner[c]
        me = env.qpos[c, env._qpos_idx[f]]
        opp = env.qpos[c, env._qpos_idx[1 - f]]
        player = self.clip_player[c]
        distance = float(np.hypot(*(opp[0:2] - me[0:2])))
        self.command_player[c].play(player, self.time[c], TICK_SUBSTEPS * self.dt, distance)
        cp.face(player, opp[0:2])

    def write_ctrl(self, ids: np.ndarray) -> None:
        """The first tick of the policy step, then the tracker's ctrl for the partners of ids."""
        env = self.env
        rows = [c for c in ids if self.clip_player[c] is not None]
        if not rows:
            return
        ahead = np.array(self.offsets, dtype=np.float64) * env.substeps * self.dt
        refs, fighters = [], []
        for c in rows:
            self._tick(c)
            refs.append(self.clip_player[c].peek(ahead, self.dt))
            fighters.append(env.partner[c])
        rows, fighters = np.array(rows), np.array(fighters)
        q = env.qpos[rows[:, None], env._qpos_idx[fighters]]
        v = env.qvel[rows[:, None], env._qvel_idx[fighters]]
        x = env.xpos[rows[:, None], env._body_idx[fighters]]
        with torch.no_grad():
            ctrl = self.tracker(*(torch.from_numpy(np.asarray(a)).float() for a in (q, v, x, np.stack(refs)))).numpy()
        c_rows = env.ctrl[rows]
        c_rows[np.arange(len(rows))[:, None], env._act_idx[fighters]] = ctrl
        env.ctrl[rows] = c_rows
        x_rows = env.xfrc[rows]
        x_rows[:] = 0.0  # no help of any kind
        env.xfrc[rows] = x_rows

    def physics(self, ids: np.ndarray, stage) -> None:
        """The policy step's physics of copies ids, one physics step at a time for the clips."""
        env = self.env
        tracked = [c for c in ids if self.clip_player[c] is not None]
        for k in range(env.substeps):
            if k and k % TICK_SUBSTEPS == 0:
                for c in tracked:
                    self._tick(c)
            for c in tracked:
                f = env.partner[c]
                self.clip_player[c].step(self.dt)
                self.clip_player[c].hold_within(env.qpos[c, env._qpos_idx[f][0:2]], MAX_LAG_M)
            last = k == env.substeps - 1
            env.batch.step(ids=ids if len(ids) < env.num_envs else None, nstep=1,
                           stage=stage if last else mujoco.mjtStage.mjSTAGE_NONE)
            for c in tracked:
                self.time[c] += self.dt

    # --- resume ----------------------------------------------------------------------------

    def state_dict(self) -> dict:
        players = []
        for c, player in enumerate(self.clip_player):
            if player is None:
                players.append(None)
                continue
            state = copy.deepcopy({k: v for k, v in vars(player).items() if k != "clips"})
            players.append((state, copy.deepcopy(self.command_player[c])))
        return {"players": players, "time": self.time.copy()}

    def load_state_dict(self, state: dict) -> None:
        self.time[:] = state["time"]
        for c, saved in enumerate(state["players"]):
            if saved is None:
                self.clip_player[c] = self.command_player[c] = None
                continue
            player = ClipPlayer(self.clips, self.env._qpos_idx.shape[1])
            vars(player).update(copy.deepcopy(saved[0]))
            self.clip_player[c], self.command_player[c] = player, copy.deepcopy(saved[1])
