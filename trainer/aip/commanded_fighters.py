"""Commanded fighters (`env.fighter_drive = "commanded"`): both boxers of every copy follow their
own clip player (aip.clip_player) by the tracker (aip.tracked_drive), and each fighter's policy
acts by choosing the clip player's commands, motion-matching style: every reference is capture.

Action of a fighter: an index in [0, K), K = 1 + len(commands); 0 issues nothing (the clip player
plays on), k issues commands[k - 1] (the clip player's own rules decide what a repeated command
does: the guard loops on, a move restarts). A fighter decides every `env.decision_steps` policy
steps of its episode (its action at the other steps is not issued). Auto-face turns both clip
players toward the other boxer, from the clip player's own pose (aip.command_player.face).

Order per policy step (aip.tracked_drive, the runtime's): the first tick issues the decision and
turns, the tracker's ctrl from the peeked reference, the physics with the clip players stepped
every physics step and held within reach of the body, the second tick (turning only) halfway.
The clip players of all copies are slots of the drive's batch; `clip_player[c][f]` are their views.

Partner episodes (`env.partner_frac`, `env.partner_drive = "tracked"`): the partner fighter of a
copy (env.partner) is the player's boxer of spar mode on the same drive: a command player
(aip.command_player: `env.partner_players`) chooses its commands at every game tick, as
aip.tracked_partner does, and its policy's actions are not issued.
"""

from __future__ import annotations

import copy

import numpy as np

from aip import command_player as cp
from aip.clip_batch import SlotPlayer
from aip.tracked_drive import TrackedDrive, sha256_of

KEEP = 0  # the action that issues no new command


class CommandedFighters:
    def __init__(self, env):
        e = env.cfg.env
        self.env = env
        self.drive: TrackedDrive = env.tracked_drive(e.fighter_tracker, e.fighter_clips, "the commanded fighters")
        self.commands = self.drive.batch.commands()
        self.num_actions = 1 + len(self.commands)
        self.decision_steps = e.decision_steps
        self.commit_moves = e.commit_moves
        N, F = env.num_envs, env.num_fighters
        self.clip_player: list[list[SlotPlayer | None]] = [[None] * F for _ in range(N)]
        self.pending = np.zeros((N, F), dtype=np.int64)  # the action issued at the coming first tick
        self.players = list(e.partner_players)
        self.command_player: list = [None] * N  # the partner's command player of each copy (None: none)
        self.time = np.zeros(N)  # seconds since the partner's command player started
        self.tracker_sha256 = self.drive.tracker_sha256
        self.clips_sha256 = sha256_of(self.drive.clips_path)

    def describe(self) -> dict:
        """What a policy of these fighters was trained with (for its payload)."""
        return {
            "commands": list(self.commands),
            "keep_index": KEEP,
            "decision_steps": self.decision_steps,
            "commit_moves": self.commit_moves,
            "tracker": str(self.drive.tracker_path),
            "tracker_sha256": self.tracker_sha256,
            "clips": str(self.drive.clips_path),
            "clips_sha256": self.clips_sha256,
        }

    def start(self, ids: np.ndarray) -> None:
        """Fresh clip players for both fighters of copies ids, where their bodies stand, and a
        command player for the partner of each copy that has one (env.partner, already drawn)."""
        env = self.env
        for c in ids:
            for f in range(env.num_fighters):
                self.clip_player[c][f] = self.drive.start(int(c), f)
        self.pending[ids] = KEEP
        self.start_partners(ids)

    def start_partners(self, ids: np.ndarray) -> None:
        """A fresh command player for the partner of each of copies ids (none where it has none);
        the partner's clip player plays on from where it is."""
        env = self.env
        for c in np.asarray(ids, dtype=np.int64).tolist():
            if env.partner[c] < 0:
                self.command_player[c] = None
                continue
            kind = self.players[int(env.rng.integers(len(self.players)))]
            self.command_player[c] = cp.make_player(kind, list(self.commands), int(env.rng.integers(1 << 30)))
            self.time[c] = 0.0

    def decides(self, ids: np.ndarray) -> np.ndarray:
        """(n, F) bool: whether the fighters of copies ids decide at their coming step (a partner
        never does: its command player chooses)."""
        d = (self.env.host_steps()[ids] % self.decision_steps) == 0
        F = self.env.num_fighters
        out = np.repeat(d[:, None], F, 1) & (self.env.partner[ids][:, None] != np.arange(F)[None])
        if self.commit_moves:
            copies, fighters = self.drive.every_slot(ids)
            out &= ~self.drive.batch.moving(copies * F + fighters).reshape(len(ids), F)
        return out

    def issue(self, player: SlotPlayer, action: int) -> None:
        """Action index -> the clip player's command (0: nothing)."""
        if action != KEEP:
            player.command(self.commands[action - 1])

    def _partner_tick(self, c: int, f: int, player: SlotPlayer) -> None:
        """One game tick of copy c's partner f (aip.tracked_drive.play_partner)."""
        self.drive.play_partner(c, f, player, self.command_player[c], self.time[c])

    def _first_tick(self, c: int, f: int, player: SlotPlayer) -> None:
        if self.env.partner[c] == f:
            self._partner_tick(c, f, player)
            return
        self.issue(player, int(self.pending[c, f]))
        self.pending[c, f] = KEEP
        self.drive.face(c, f, player)

    def _tick(self, c: int, f: int, player: SlotPlayer) -> None:
        """A game tick after the first: a partner's command player plays; every boxer turns."""
        if self.env.partner[c] == f:
            self._partner_tick(c, f, player)
        else:
            self.drive.face(c, f, player)

    def write_ctrl(self, ids: np.ndarray, actions: np.ndarray, decided: np.ndarray) -> None:
        """Issue the decisions (actions (n, F) ints where decided (n, F)) at the first tick, then
        the tracker's ctrl of both fighters of copies ids."""
        self.pending[ids] = np.where(decided, actions, KEEP)
        self.drive.write_ctrl(*self.drive.every_slot(ids), self._first_tick)

    def physics(self, ids: np.ndarray, stage) -> None:
        self.drive.physics(ids, *self.drive.every_slot(ids), self._tick, stage, self.time)

    # --- resume ----------------------------------------------------------------------------

    def state_dict(self) -> dict:
        """Per fighter its clip player's state (ClipPlayer.state_dict's layout)."""
        return {**self.drive.players_state(), "command_players": copy.deepcopy(self.command_player),
                "time": self.time.copy()}  # fmt: skip

    def load_state_dict(self, state: dict) -> None:
        self.clip_player = self.drive.restore_players(state, "commanded fighters")
        # checkpoints of runs without partners before these keys: no partner command players
        self.command_player = copy.deepcopy(state.get("command_players", [None] * self.env.num_envs))
        self.time[:] = state.get("time", 0.0)
