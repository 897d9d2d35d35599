"""The runtime's tracked drive in the trainer: a boxer of an ArenaEnv copy follows its own clip
player (aip.clip_player) by a trained tracker (aip.tracker.policy), with no help of any kind. The
tracked partners (aip.tracked_partner: a command player chooses the commands) and the commanded
fighters (aip.commanded_fighters: the AIP policy chooses them) are both this drive.

Order per policy step of a copy, as the runtime runs it at 120 Hz physics and 60 Hz game ticks
(two physics steps a tick, two ticks a policy step); a slot is a boxer (copy c, fighter f) and its
clip player:

    write_ctrl  the first tick of each slot (its commands, auto-face); the tracker reads the
                boxer's raw state and the clip player's poses at the tracker's offsets (policy
                steps ahead, peeked in physics steps) and writes ctrl
    physics     per physics step: the tick of each slot at every tick boundary but the first,
                the clip player advances one physics step and is held within MAX_LAG_M of the
                body's root, MuJoCo steps once

The clip players of all N x F boxers are one `aip.clip_batch.BatchClipPlayer` (slot c * F + f),
stepped, held and peeked for all slots at once; the ticks (commands, auto-face) run per slot on
its view. The slots are independent (a tick reads its own clip player and the bodies), so this
gives the numbers of one ClipPlayer per boxer played slot by slot.

The drive reads the bodies through root_xy and body_qpos and writes the tracker's ctrl in
_write_tracker_ctrl; the warp backend's drive (aip.warp_drive) overrides those with the roots
the host holds and the tracker on the device. An env builds its drive with env.tracked_drive.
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
from aip.clip_batch import BatchClipPlayer, SlotPlayer
from aip.clip_player import Clip, load_library
from aip.partner import MAX_LAG_M
from aip.tracker.policy import load_tracker
from aip.tracker.reference import check_library, hinge_ranges

TICK_SUBSTEPS = int(rules.GAME_TICK_SUBSTEPS)  # physics steps per game tick (120 Hz physics, 60 Hz ticks)
REPO = Path(__file__).resolve().parents[2]
DEFAULT_CLIPS = REPO / "demo_project" / "puppet" / "clips.txt"
DEFAULT_TRACKER = REPO / "trainer" / "weights" / "tracker" / "policy.pt"
Tick = Callable[[int, int, SlotPlayer], None]  # a game tick of (copy, fighter, its clip player)
Propose = Callable[[np.ndarray, np.ndarray], np.ndarray]  # (slots, peeked refs) -> the refs followed


def sha256_of(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


class TrackedDrive:
    """The tracker and the clip library of an env's tracked boxers; `who` names them in errors."""

    def __init__(self, env, tracker_path: str, clips_path: str, who: str):
        self.env = env
        self.tracker_path = Path(tracker_path) if tracker_path else DEFAULT_TRACKER
        self.tracker, payload = load_tracker(self.tracker_path)
        self.tracker_sha256 = sha256_of(self.tracker_path)
        self.offsets = list(payload["tracker_spec"]["ref_offsets"])
        self.clips_path = Path(clips_path) if clips_path else DEFAULT_CLIPS
        if not self.clips_path.is_file():
            raise FileNotFoundError(f"{self.clips_path}: no clip library for {who} (run `make puppet`)")
        self.clips: list[Clip] = load_library(self.clips_path)
        check_library(self.clips_path, self.clips, hinge_ranges(env.model, env._qvel_idx[0]))
        self.dt = env.model.opt.timestep
        self.nq = env._qpos_idx.shape[1]
        self.num_fighters = env.num_fighters
        self.batch = BatchClipPlayer(self.clips, self.nq, env.num_envs * env.num_fighters)

    def every_slot(self, ids) -> tuple[np.ndarray, np.ndarray]:
        """(copies, fighters) of every boxer of copies ids, copy by copy."""
        ids = np.asarray(ids, dtype=np.int64)
        return np.repeat(ids, self.num_fighters), np.tile(np.arange(self.num_fighters), len(ids))

    def player(self, c: int, f: int) -> SlotPlayer:
        """The clip player of fighter f in copy c (a view of its slot)."""
        return self.batch.slot(c * self.num_fighters + f)

    def root_xy(self, c: int, f: int) -> np.ndarray:
        """(2,) fighter f's root xy in copy c now."""
        env = self.env
        return env.qpos[c, env._qpos_idx[f][0:2]]

    def body_qpos(self, c: int, f: int) -> np.ndarray:
        """(nq,) fighter f's qpos in copy c now (where a fresh clip player starts)."""
        return self.env.qpos[c, self.env._qpos_idx[f]]

    def start(self, c: int, f: int) -> SlotPlayer:
        """Fighter f of copy c's clip player afresh, where its body stands (blending into the guard)."""
        k = c * self.num_fighters + f
        self.batch.clear(k)  # as a new ClipPlayer
        self.batch.reset(k, self.body_qpos(c, f))
        return self.batch.slot(k)

    def face(self, c: int, f: int, player: SlotPlayer) -> None:
        """Auto-face: the clip player of fighter f in copy c turns toward the other's root."""
        cp.face(player, self.root_xy(c, 1 - f))

    def play_partner(self, c: int, f: int, player: SlotPlayer, command_player, t: float) -> None:
        """A game tick of the player's boxer f in copy c: its command player plays (given the
        boxers' root distance), then auto-face; the runtime's tracked puppet's order."""
        me, opp = self.root_xy(c, f), self.root_xy(c, 1 - f)
        command_player.play(player, t, TICK_SUBSTEPS * self.dt, float(np.hypot(*(opp - me))))
        self.face(c, f, player)

    def _tick_all(self, rows: np.ndarray, fighters: np.ndarray, tick: Tick) -> None:
        for c, f in zip(rows.tolist(), fighters.tolist()):
            tick(c, f, self.player(c, f))

    def write_ctrl(self, rows: np.ndarray, fighters: np.ndarray, tick: Tick, propose: Propose | None = None) -> None:
        """The first tick of every slot (rows[i], fighters[i]), then the tracker's ctrl for their
        boxers (no help); propose (optional) turns the peeked references into those followed."""
        if not len(rows):
            return
        env = self.env
        ahead = np.array(self.offsets, dtype=np.float64) * env.substeps * self.dt
        self._tick_all(rows, fighters, tick)
        slots = rows * self.num_fighters + fighters
        refs = self.batch.peek(ahead, self.dt, slots)
        if propose is not None:
            refs = propose(slots, refs)
        self._write_tracker_ctrl(rows, fighters, refs)

    def _write_tracker_ctrl(self, rows: np.ndarray, fighters: np.ndarray, refs: np.ndarray) -> None:
        """The tracker's ctrl of the slots' boxers toward refs (n, R, nq), their copies unhelped."""
        env = self.env
        q = env.qpos[rows[:, None], env._qpos_idx[fighters]]
        v = env.qvel[rows[:, None], env._qvel_idx[fighters]]
        x = env.xpos[rows[:, None], env._body_idx[fighters]]
        with torch.no_grad():
            ctrl = self.tracker(*(torch.from_numpy(np.asarray(a)).float() for a in (q, v, x, refs))).numpy()
        # a copy may hold several slots: gather its row once, write every slot into it
        copies, at = np.unique(rows, return_inverse=True)
        c_rows = env.ctrl[copies]
        c_rows[at[:, None], env._act_idx[fighters]] = ctrl
        env.ctrl[copies] = c_rows
        x_rows = env.xfrc[copies]
        x_rows[:] = 0.0  # no help of any kind
        env.xfrc[copies] = x_rows

    def physics(self, ids: np.ndarray, rows: np.ndarray, fighters: np.ndarray, tick: Tick, stage,
                clock: np.ndarray | None = None) -> None:
        """The policy step's physics of copies ids, one physics step at a time for the clips of
        the slots (rows[i], fighters[i]); clock (per copy, optional) advances by a physics step
        for the copies of the slots."""
        env = self.env
        slots = rows * self.num_fighters + fighters
        root_xy = env._qpos_idx[fighters][:, 0:2]  # (n, 2) qpos columns of each slot's root xy
        copies = np.unique(rows)
        for k in range(env.substeps):
            if k and k % TICK_SUBSTEPS == 0:
                self._tick_all(rows, fighters, tick)
            if len(slots):
                self.batch.step(self.dt, slots)
                self.batch.hold_within(slots, env.qpos[rows[:, None], root_xy], MAX_LAG_M)
            last = k == env.substeps - 1
            env.batch.step(ids=ids if len(ids) < env.num_envs else None, nstep=1,
                           stage=stage if last else mujoco.mjtStage.mjSTAGE_NONE)
            if clock is not None:
                clock[copies] += self.dt

    # --- resume: a slot's state in ClipPlayer.state_dict's layout ---------------------------

    def player_state(self, c: int, f: int) -> dict:
        return self.batch.slot_state(c * self.num_fighters + f)

    def restore_player(self, c: int, f: int, state: dict) -> SlotPlayer:
        self.batch.load_slot_state(c * self.num_fighters + f, state)
        return self.player(c, f)

    def players_state(self) -> dict:
        """Every boxer's clip player, [copy][fighter], and the tracker they followed."""
        N, F = self.env.num_envs, self.num_fighters
        return {"players": [[self.player_state(c, f) for f in range(F)] for c in range(N)],
                "tracker_sha256": self.tracker_sha256}  # fmt: skip

    def restore_players(self, state: dict, who: str) -> list[list[SlotPlayer]]:
        """players_state's clip players back, refused if they followed another tracker."""
        if state["tracker_sha256"] != self.tracker_sha256:
            raise ValueError(
                f"the checkpoint's {who} followed tracker {state['tracker_sha256'][:12]}, "
                f"env.fighter_tracker {self.tracker_path} is {self.tracker_sha256[:12]}"
            )
        return [[self.restore_player(c, f, saved) for f, saved in enumerate(row)] for c, row in enumerate(state["players"])]
