"""The tracked drive (aip.tracked_drive) on the MuJoCo Warp backend (aip.warp_env): commanded and
proposed fighters (`env.fighter_drive`) and tracked partners (`env.partner_drive = "tracked"`).
The clip players, the command players, the decisions and every draw are the CPU backend's code
and generator on the host (the same episodes on the same seeds); the tracker, the physics and
the rules run on the device.

Per policy step, in aip.tracked_drive's order:

    host    the first game tick of every slot (decisions issued, command players, auto-face) and
            the clip players' peek at the tracker's offsets (and the proposals), from the roots
            the host holds
    device  the tracker's ctrl from the boxers' state there and the peeked references, then the
            physics one physics step at a time, every boxer's root xy kept after each
    host    after the step's read-back, the clip players' side of the physics replayed: per
            physics step the tick at every tick boundary but the first, the advance and the
            hold within MAX_LAG_M of the root as it was then

Within a policy step the physics does not read the clip players (the tracker writes ctrl once, at
the first tick), so replaying their physics steps after the device's gives the CPU backend's
numbers in the CPU backend's order. (Where a CPU copy's simulation raises, the CPU backend stops
every slot's clip steps at that physics step; here the other copies' clips play the step out.)

Round trips per policy step: the commanded or proposed fighters' actions come to the host, which
issues them (one wait; tracked partners of policy fighters need none); the step's one read-back
(WarpArenaEnv.step_wait) carries, with which copies ended and the overflow flag, the roots kept
(substeps x N x F x 2 floats). One host->device copy, not waited for: the slots' copies and
fighters, their references (n x R x nq floats) and every copy's partner. The fresh episodes'
states go to the device as the policy fighters' do; the host keeps their drawn poses (float64)
for the clip players' starts and ticks, as the CPU backend reads them.
"""

from __future__ import annotations

import numpy as np
import torch

from aip.partner import MAX_LAG_M
from aip.tracked_drive import TICK_SUBSTEPS, Tick, TrackedDrive


class WarpTrackedDrive(TrackedDrive):
    def __init__(self, env, tracker_path: str, clips_path: str, who: str):
        super().__init__(env, tracker_path, clips_path, who)
        self.tracker = self.tracker.to(env.device)
        N, F = env.num_envs, env.num_fighters
        # every boxer as the host knows it: its root xy now (kept by the device after each
        # physics step, drawn at resets) and its pose at its episode's start (its clip's start)
        self.roots = np.zeros((N, F, 2))
        self.poses = np.zeros((N, F, self.nq))
        self.trail: np.ndarray | None = None  # (substeps, N, F, 2) the roots after each physics step

    def root_xy(self, c: int, f: int) -> np.ndarray:
        return self.roots[c, f]

    def body_qpos(self, c: int, f: int) -> np.ndarray:
        return self.poses[c, f]

    def place(self, ids: np.ndarray, qpos: np.ndarray) -> None:
        """The fresh states qpos (n, F, nq) of copies ids, as drawn on the host."""
        self.poses[ids] = qpos
        self.roots[ids] = qpos[:, :, 0:2]

    def refresh(self) -> None:
        """Roots and poses read from the device, after a state written from outside (a resume)."""
        env = self.env
        (q,) = env.read_back(env.qpos[:, env._idx["qpos"]])
        self.poses[:] = q
        self.roots[:] = q[:, :, 0:2]

    def _write_tracker_ctrl(self, rows: np.ndarray, fighters: np.ndarray, refs: np.ndarray) -> None:
        """The tracker's ctrl on the device, from the boxers' state there and refs sent with the
        slots and every copy's partner in one copy (the env zeroes the applied forces)."""
        env, i = self.env, self.env._idx
        e, f, refs_d, who = env.send(rows, fighters, refs, env.partner)
        e, f = e.long()[:, None], f.long()
        q, v, x = env.qpos[e, i["qpos"][f]], env.qvel[e, i["qvel"][f]], env.xpos[e, i["body"][f]]
        with torch.no_grad():
            env.ctrl[e, i["act"][f]] = self.tracker(q, v, x, refs_d)
        env._who_dev = who.long() if (env.partner >= 0).any() else None

    def physics(self, ids: np.ndarray, rows: np.ndarray, fighters: np.ndarray, tick: Tick, stage,
                clock: np.ndarray | None = None) -> None:
        """The clip players' side of the policy step's physics (TrackedDrive.physics without
        MuJoCo's steps), from the roots the device kept (self.trail), after the device's."""
        env = self.env
        slots = rows * self.num_fighters + fighters
        copies = np.unique(rows)
        for k in range(env.substeps):
            if k:
                self.roots[:] = self.trail[k - 1]  # the bodies after physics step k - 1
            if k and k % TICK_SUBSTEPS == 0:
                self._tick_all(rows, fighters, tick)
            if len(slots):
                self.batch.step(self.dt, slots)
                self.batch.hold_within(slots, self.roots[rows, fighters], MAX_LAG_M)
            if clock is not None:
                clock[copies] += self.dt
        self.roots[:] = self.trail[-1]
