"""The runtime's tracked drive in the trainer: a boxer of an ArenaEnv copy follows its own clip
player (aip.clip_player) by a trained tracker (aip.tracker.policy), with no help of any kind. The
tracked partners (aip.tracked_partner: a command player chooses the commands) and the commanded
fighters (aip.commanded_fighters: the AIP policy chooses them) are both this drive.

Order per policy step of a copy, as the runtime runs it at 120 Hz physics and 60 Hz game ticks
(two physics steps a tick, two ticks a policy step); a slot is a (copy, fighter, clip player):

    write_ctrl  the first tick of each slot (its commands, auto-face); the tracker reads the
                boxer's raw state and the clip player's poses at the tracker's offsets (policy
                steps ahead, peeked in physics steps) and writes ctrl
    physics     per physics step: the tick of each slot at every tick boundary but the first,
                the clip player advances one physics step and is held within MAX_LAG_M of the
                body's root, MuJoCo steps once
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
import torch

from aip import command_player as cp
from aip import rules
from aip.clip_player import Clip, ClipPlayer, load_library
from aip.partner import MAX_LAG_M
from aip.tracker.policy import load_tracker

TICK_SUBSTEPS = int(rules.GAME_TICK_SUBSTEPS)  # physics steps per game tick (120 Hz physics, 60 Hz ticks)
REPO = Path(__file__).resolve().parents[2]
DEFAULT_CLIPS = REPO / "demo_project" / "puppet" / "clips.txt"
DEFAULT_TRACKER = REPO / "trainer" / "weights" / "tracker" / "policy.pt"
# what a clip player's state is made of that its library rebuilds (not saved)
Slot = tuple[int, int, ClipPlayer]  # copy, fighter, its clip player
Tick = Callable[[int, int, ClipPlayer], None]


def sha256_of(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


class TrackedDrive:
    """The tracker and the clip library of an env's tracked boxers; `who` names them in errors."""

    def __init__(self, env, tracker_path: str, clips_path: str, who: str):
        self.env = env
        self.tracker_path = Path(tracker_path) if tracker_path else DEFAULT_TRACKER
        self.tracker, payload = load_tracker(self.tracker_path)
        self.offsets = list(payload["tracker_spec"]["ref_offsets"])
        self.clips_path = Path(clips_path) if clips_path else DEFAULT_CLIPS
        if not self.clips_path.is_file():
            raise FileNotFoundError(f"{self.clips_path}: no clip library for {who} (run `make puppet`)")
        self.clips: list[Clip] = load_library(self.clips_path)
        self.dt = env.model.opt.timestep
        self.nq = env._qpos_idx.shape[1]

    def new_player(self, qpos: np.ndarray) -> ClipPlayer:
        """A clip player that starts where the body stands (blending into the guard)."""
        player = ClipPlayer(self.clips, self.nq)
        player.reset(qpos)
        return player

    def face(self, c: int, f: int, player: ClipPlayer) -> None:
        """Auto-face: the clip player of fighter f in copy c turns toward the other's root."""
        env = self.env
        cp.face(player, env.qpos[c, env._qpos_idx[1 - f][0:2]])

    def write_ctrl(self, slots: list[Slot], tick: Tick) -> None:
        """The first tick of every slot, then the tracker's ctrl for their boxers (no help)."""
        if not slots:
            return
        env = self.env
        ahead = np.array(self.offsets, dtype=np.float64) * env.substeps * self.dt
        refs = []
        for c, f, player in slots:
            tick(c, f, player)
            refs.append(player.peek(ahead, self.dt))
        rows = np.array([c for c, _, _ in slots])
        fighters = np.array([f for _, f, _ in slots])
        q = env.qpos[rows[:, None], env._qpos_idx[fighters]]
        v = env.qvel[rows[:, None], env._qvel_idx[fighters]]
        x = env.xpos[rows[:, None], env._body_idx[fighters]]
        with torch.no_grad():
            ctrl = self.tracker(*(torch.from_numpy(np.asarray(a)).float() for a in (q, v, x, np.stack(refs)))).numpy()
        # a copy may hold several slots: gather its row once, write every slot into it
        copies, at = np.unique(rows, return_inverse=True)
        c_rows = env.ctrl[copies]
        c_rows[at[:, None], env._act_idx[fighters]] = ctrl
        env.ctrl[copies] = c_rows
        x_rows = env.xfrc[copies]
        x_rows[:] = 0.0  # no help of any kind
        env.xfrc[copies] = x_rows

    def physics(self, ids: np.ndarray, slots: list[Slot], tick: Tick, stage, clock: np.ndarray | None = None) -> None:
        """The policy step's physics of copies ids, one physics step at a time for the clips
        of slots; clock (per copy, optional) advances by a physics step for the copies of slots."""
        env = self.env
        copies = list(dict.fromkeys(c for c, _, _ in slots))
        for k in range(env.substeps):
            if k and k % TICK_SUBSTEPS == 0:
                for c, f, player in slots:
                    tick(c, f, player)
            for c, f, player in slots:
                player.step(self.dt)
                player.hold_within(env.qpos[c, env._qpos_idx[f][0:2]], MAX_LAG_M)
            last = k == env.substeps - 1
            env.batch.step(ids=ids if len(ids) < env.num_envs else None, nstep=1,
                           stage=stage if last else mujoco.mjtStage.mjSTAGE_NONE)
            if clock is not None:
                for c in copies:
                    clock[c] += self.dt

    # --- resume ----------------------------------------------------------------------------

    @staticmethod
    def player_state(player: ClipPlayer) -> dict:
        return player.state_dict()

    def restore_player(self, state: dict) -> ClipPlayer:
        return ClipPlayer.from_state(self.clips, self.nq, state)
