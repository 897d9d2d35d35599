"""Proposed fighters (`env.fighter_drive = "proposed"`): the kinematic-proposal route. Both boxers
of every copy follow their own clip player by the tracker (aip.tracked_drive), as commanded
fighters do, but the clip player only plays the looping guard; each policy step a fighter's
policy composes the reference the tracker follows on top of it.

Action of a fighter, A = H + 2 values in [-1, 1] (a Gaussian, as the PD-target fighters'):
    a[:H]      a residual on every hinge of the reference (env.proposal_hinge_rad at 1), the same
               on each peeked frame, the sum clipped to the model's joint ranges
    a[H:H+2]   the root's planar velocity in the clip player's heading frame (forward, left;
               env.proposal_root_mps at 1): the clips move on by it every policy step
               (BatchClipPlayer.shift, what hold_within does for a pushed body) and the peeked
               frame k policy steps ahead is k steps further on
A zero action is the guard followed by the tracker. Auto-face turns the clip players toward the
other boxer at every game tick, as for commanded fighters.

Order per policy step (aip.tracked_drive): the first tick turns, the clips move by the velocity,
the tracker's ctrl from the peeked reference with the residual, the physics with the clip players
stepped every physics step and held within reach of the body, the second tick halfway.
"""

from __future__ import annotations

import numpy as np

from aip.clip_batch import SlotPlayer
from aip.tracked_drive import TrackedDrive, sha256_of
from aip.tracker.reference import hinge_ranges

ROOT_XY, HINGES = slice(0, 2), 7  # reference qpos columns: the root's xy, the first hinge


class ProposedFighters:
    def __init__(self, env):
        e = env.cfg.env
        self.env = env
        self.drive: TrackedDrive = env.tracked_drive(e.fighter_tracker, e.fighter_clips, "the proposed fighters")
        self.num_hinges = self.drive.nq - HINGES
        self.act_size = self.num_hinges + 2
        self.hinge_rad = e.proposal_hinge_rad
        self.root_mps = e.proposal_root_mps
        ranges = hinge_ranges(env.model, env._qvel_idx[0])
        self.hinge_low, self.hinge_high = ranges[:, 0], ranges[:, 1]
        self.step_s = env.substeps * self.drive.dt  # one policy step
        self.offsets = np.asarray(self.drive.offsets, dtype=np.float64)  # policy steps ahead of each peeked frame
        self.tracker_sha256 = self.drive.tracker_sha256
        self.clips_sha256 = sha256_of(self.drive.clips_path)

    def describe(self) -> dict:
        """What a policy of these fighters was trained with (for its payload)."""
        return {
            "hinge_rad": self.hinge_rad,
            "root_mps": self.root_mps,
            "num_hinges": self.num_hinges,
            "tracker": str(self.drive.tracker_path),
            "tracker_sha256": self.tracker_sha256,
            "clips": str(self.drive.clips_path),
            "clips_sha256": self.clips_sha256,
        }

    def start(self, ids: np.ndarray) -> None:
        """Fresh clip players (the guard) for both fighters of copies ids, where their bodies stand."""
        for c in np.asarray(ids, dtype=np.int64).tolist():
            for f in range(self.env.num_fighters):
                self.drive.start(c, f)

    def _tick(self, c: int, f: int, player: SlotPlayer) -> None:
        self.drive.face(c, f, player)

    def propose(self, slots: np.ndarray, refs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """The references of slots (len, offsets, nq) with their proposals actions (len, A):
        the clips of the slots moved by the velocity, the peeked frames moved with them and the
        hinges added."""
        a = np.clip(actions, -1.0, 1.0)
        yaw = self.drive.batch.facings(slots)
        fwd, left = a[:, self.num_hinges] * self.root_mps, a[:, self.num_hinges + 1] * self.root_mps
        cy, sy = np.cos(yaw), np.sin(yaw)
        dxy = np.stack([cy * fwd - sy * left, sy * fwd + cy * left], 1) * self.step_s
        self.drive.batch.shift(slots, dxy)
        refs = refs.copy()
        refs[:, :, ROOT_XY] += dxy[:, None, :] * (1.0 + self.offsets)[None, :, None]
        hinges = refs[:, :, HINGES:] + self.hinge_rad * a[:, None, : self.num_hinges]
        refs[:, :, HINGES:] = np.clip(hinges, self.hinge_low, self.hinge_high)
        return refs

    def write_ctrl(self, ids: np.ndarray, actions: np.ndarray) -> None:
        """The first tick, the proposals of actions (n, F, A) and the tracker's ctrl of both
        fighters of copies ids."""
        a = np.asarray(actions, dtype=np.float64).reshape(-1, self.act_size)  # slot by slot, as every_slot
        self.drive.write_ctrl(*self.drive.every_slot(ids), self._tick, lambda slots, refs: self.propose(slots, refs, a))

    def physics(self, ids: np.ndarray, stage) -> None:
        self.drive.physics(ids, *self.drive.every_slot(ids), self._tick, stage)

    # --- resume ----------------------------------------------------------------------------

    def state_dict(self) -> dict:
        return self.drive.players_state()

    def load_state_dict(self, state: dict) -> None:
        self.drive.restore_players(state, "proposed fighters")
