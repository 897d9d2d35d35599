"""Tracked partners: the player's boxer of spar mode in the trainer (`env.partner_drive =
"tracked"`): a command player (aip.command_player) drives the clip player (aip.clip_player), and
a trained tracker (aip.tracker.policy) drives the boxer's actuators to follow it. No gravity is
cancelled and no spring holds the root: the partner is a boxer of its own mass that staggers and
falls, as the runtime's `PuppetDrive::kTracked` (godot_plugin/src/core/arena.cpp).

Order per policy step of a copy with a tracked partner, as the runtime runs it at 120 Hz physics
and 60 Hz game ticks (two physics steps a tick, two ticks a policy step; aip.tracked_drive):

    tick:       the command player plays (a command, or nothing); auto-face sets the turn rate
    policy:     the tracker reads the partner's raw state and the clip player's poses 1, 2, 8
                policy steps ahead (peeked in physics steps) and writes ctrl
    physics x4: the clip player advances one physics step; it is held within 0.25 m of the
                body's root; MuJoCo steps once (the second tick plays before the third step)

The partners' clip players are slots of the drive's batch; `clip_player[c]` is copy c's view
(None without a partner).
"""

from __future__ import annotations

import copy

import numpy as np

from aip import command_player as cp
from aip.clip_batch import SlotPlayer
from aip.tracked_drive import DEFAULT_CLIPS, TICK_SUBSTEPS, TrackedDrive

__all__ = ["DEFAULT_CLIPS", "TICK_SUBSTEPS", "TrackedPartners"]


class TrackedPartners:
    def __init__(self, env, tracker_path: str, clips_path: str, players: list[str]):
        self.env = env
        self.drive: TrackedDrive = env.tracked_drive(tracker_path, clips_path, "the tracked partners")
        self.tracker, self.offsets, self.clips, self.dt = (
            self.drive.tracker, self.drive.offsets, self.drive.clips, self.drive.dt
        )
        self.players = players
        n = env.num_envs
        self.clip_player: list[SlotPlayer | None] = [None] * n
        self.command_player: list = [None] * n
        self.time = np.zeros(n)

    def start(self, ids: np.ndarray, rng: np.random.Generator) -> None:
        """Fresh players for the partners of copies ids (env.partner already drawn)."""
        env = self.env
        for c in ids:
            f = env.partner[c]
            if f < 0:
                self.clip_player[c] = self.command_player[c] = None
                continue
            player = self.drive.start(int(c), int(f))
            kind = self.players[int(rng.integers(len(self.players)))]
            self.clip_player[c] = player
            self.command_player[c] = cp.make_player(kind, player.commands(), int(rng.integers(1 << 30)))
            self.time[c] = 0.0

    def _tick(self, c: int) -> None:
        """One game tick of copy c's command player and auto-face."""
        self.drive.play_partner(c, int(self.env.partner[c]), self.clip_player[c], self.command_player[c], self.time[c])

    def _slots(self, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(copies, fighters) of the partners of copies ids."""
        rows = np.array([c for c in ids if self.clip_player[c] is not None], dtype=np.int64)
        return rows, np.asarray(self.env.partner[rows], dtype=np.int64)

    def write_ctrl(self, ids: np.ndarray) -> None:
        """The first tick of the policy step, then the tracker's ctrl for the partners of ids."""
        self.drive.write_ctrl(*self._slots(ids), lambda c, f, player: self._tick(c))

    def physics(self, ids: np.ndarray, stage) -> None:
        """The policy step's physics of copies ids, one physics step at a time for the clips."""
        self.drive.physics(ids, *self._slots(ids), lambda c, f, player: self._tick(c), stage, self.time)

    # --- resume ----------------------------------------------------------------------------

    def state_dict(self) -> dict:
        players = []
        for c, player in enumerate(self.clip_player):
            if player is None:
                players.append(None)
                continue
            state = self.drive.player_state(c, int(self.env.partner[c]))
            players.append((state, copy.deepcopy(self.command_player[c])))
        return {"players": players, "time": self.time.copy()}

    def load_state_dict(self, state: dict) -> None:
        self.time[:] = state["time"]
        for c, saved in enumerate(state["players"]):
            if saved is None:
                self.clip_player[c] = self.command_player[c] = None
                continue
            self.clip_player[c] = self.drive.restore_player(c, int(self.env.partner[c]), saved[0])
            self.command_player[c] = copy.deepcopy(saved[1])
