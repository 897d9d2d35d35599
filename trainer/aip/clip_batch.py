"""Many clip players at once: K slots of `aip.clip_player.ClipPlayer` sharing one clip library,
their state in arrays, stepped and peeked together (the trainer's commanded references run one
per commanded fighter of every arena copy).

    batch = BatchClipPlayer(clips, nq, K)
    batch.reset(k, qpos)                  # slot k starts where the body stands (ClipPlayer.reset)
    batch.slot(k).command("jab")          # a per-slot view with ClipPlayer's command interface
    batch.step(dt, slots)                 # every slot of slots steps dt
    batch.peek(ahead_s, step_s, slots)    # (len(slots), len(ahead_s), nq), state unchanged
    batch.pose[k]                         # the pose of slot k

The numbers are ClipPlayer's, operation for operation (tests/python/test_clip_batch.py holds each
slot equal to a ClipPlayer fed the same calls): the sampling, turns, blends and holds are
vectorised over slots; the rare discrete events (a clip ending and the next one starting, a
command, a reset) run per slot with ClipPlayer's rules.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from aip.clip_player import BLEND_S, Clip, ClipPlayer, _heading, _Playing

NOW, BEFORE = 0, 1  # the two playing clips of a slot: the one playing and the one blended from


@dataclass
class _Slots:
    """The playing state of K slots, one row each; [:, NOW] and [:, BEFORE] are the clip playing
    and the clip blended from (ClipPlayer.now and .before)."""

    clip: np.ndarray  # (K, 2) int, -1: none
    time: np.ndarray  # (K, 2)
    anchor_xy: np.ndarray  # (K, 2, 2)
    anchor_yaw: np.ndarray  # (K, 2)
    blend_left: np.ndarray  # (K,)
    start_pose: np.ndarray  # (K, nq), valid where has_start
    has_start: np.ndarray  # (K,) bool
    pose: np.ndarray  # (K, nq)
    last_pose: np.ndarray  # (K, nq)
    turn_rate: np.ndarray  # (K,)
    command: np.ndarray  # (K,) int, into BatchClipPlayer.names
    counter: np.ndarray  # (K,) int

    @classmethod
    def fresh(cls, k: int, nq: int, guard: int) -> _Slots:
        """k slots as a new ClipPlayer is: no clip, the identity pose, commanded guard."""
        pose = np.zeros((k, nq))
        pose[:, 3] = 1.0
        return cls(
            clip=np.full((k, 2), -1, dtype=np.int64), time=np.zeros((k, 2)), anchor_xy=np.zeros((k, 2, 2)),
            anchor_yaw=np.zeros((k, 2)), blend_left=np.zeros(k), start_pose=np.zeros((k, nq)),
            has_start=np.zeros(k, dtype=bool), pose=pose, last_pose=pose.copy(), turn_rate=np.zeros(k),
            command=np.full(k, guard, dtype=np.int64), counter=np.zeros(k, dtype=np.int64),
        )  # fmt: skip

    def take(self, rows) -> _Slots:
        """A copy of rows (their own arrays)."""
        return _Slots(**{f.name: getattr(self, f.name)[rows].copy() for f in fields(self)})

    def put(self, rows, other: _Slots) -> None:
        for f in fields(self):
            getattr(self, f.name)[rows] = getattr(other, f.name)


class BatchClipPlayer:
    def __init__(self, clips: list[Clip], nq: int, num_slots: int):
        if num_slots < 1:
            raise ValueError(f"num_slots={num_slots}: needs at least 1 slot")
        self.clips = [c for c in clips if c.frames.shape[1] == nq and len(c.frames)]
        self.nq, self.num_slots = nq, num_slots
        self.blend_s = BLEND_S
        # the library, padded to the longest clip: frames (C, T, nq) and per-clip constants
        C, T = len(self.clips), max((len(c.frames) for c in self.clips), default=1)
        self.frames = np.zeros((C, T, nq))
        for i, c in enumerate(self.clips):
            self.frames[i, : len(c.frames)] = c.frames
        self.length = np.array([len(c.frames) for c in self.clips], dtype=np.int64)
        self.fps = np.array([c.fps for c in self.clips], dtype=np.float64)
        self.loop = [c.loop for c in self.clips]
        self.first_xy = self.frames[:, 0, 0:2].copy()
        self.first_heading = [_heading(c.frames[0, 3:7]) for c in self.clips]
        # command names (the library's, then guard if it has none) and the clips of each
        self.names = list(dict.fromkeys(c.command for c in self.clips))
        if "guard" not in self.names:
            self.names.append("guard")
        self._index = {n: i for i, n in enumerate(self.names)}
        self._of = [[i for i, c in enumerate(self.clips) if c.command == n] for n in self.names]
        self.guard = self._index["guard"]
        self.s = _Slots.fresh(num_slots, nq, self.guard)
        self._views = [SlotPlayer(self, k) for k in range(num_slots)]

    # --- per slot --------------------------------------------------------------------------

    @property
    def pose(self) -> np.ndarray:
        """(K, nq) the slots' poses (the arrays themselves: copy to keep)."""
        return self.s.pose

    def slot(self, k: int) -> SlotPlayer:
        return self._views[k]

    def commands(self) -> list[str]:
        return [n for n, of in zip(self.names, self._of) if of]

    def _find(self, s: _Slots, k: int, command: int) -> int:
        of = self._of[command]
        return of[int(s.counter[k]) % len(of)] if of else -1

    def moving(self, slots) -> np.ndarray:
        """(len(slots),) bool: ClipPlayer.moving of each slot."""
        clip = self.s.clip[np.asarray(slots, dtype=np.int64), NOW]
        return (clip >= 0) & ~np.asarray(self.loop, dtype=bool)[np.maximum(clip, 0)]

    def current_commands(self, slots) -> np.ndarray:
        """(len(slots),) ClipPlayer.current_command of each slot, as an index into names."""
        return self.s.command[np.asarray(slots, dtype=np.int64)].copy()

    def clear(self, k: int) -> None:
        """Slot k as a new ClipPlayer is."""
        self.s.put(k, _Slots.fresh(1, self.nq, self.guard).take(0))

    def command(self, k: int, command: str) -> None:
        s = self.s
        index = self._index.get(command, -1)
        clip = self._find(s, k, index) if index >= 0 else -1
        if clip < 0:
            raise ValueError(f"unknown clip command {command!r}; known: {', '.join(self.commands())}")
        if index == s.command[k] and s.clip[k, NOW] >= 0 and self.loop[s.clip[k, NOW]]:
            return
        s.counter[k] += 1
        s.command[k] = index
        self._start(s, k, clip, s.pose[k])

    def reset(self, k: int, qpos: np.ndarray) -> None:
        """ClipPlayer.reset of slot k (its counter and turn rate stay)."""
        if np.shape(qpos) != (self.nq,):
            raise ValueError(f"qpos of shape {np.shape(qpos)} for slot {k}: the clips play poses of ({self.nq},)")
        s = self.s
        s.has_start[k] = False
        s.pose[k] = s.last_pose[k] = qpos
        s.clip[k], s.time[k], s.anchor_xy[k], s.anchor_yaw[k] = -1, 0.0, 0.0, 0.0
        s.blend_left[k] = 0.0
        s.command[k] = self.guard
        guard = self._find(s, k, self.guard)
        if guard >= 0:
            self._start(s, k, guard, np.asarray(qpos))  # as given, as ClipPlayer.reset starts it
            s.start_pose[k], s.has_start[k] = s.pose[k], True
            s.blend_left[k] = self.blend_s

    def _start(self, s: _Slots, k: int, clip: int, from_qpos: np.ndarray) -> None:
        # ClipPlayer._start: mid-blend the pose reached is the blend's source (held); else the
        # clip playing becomes the one blended from and plays on
        now = s.clip[k, NOW]
        mid_blend = s.blend_left[k] > 0 and now >= 0
        if mid_blend:
            s.clip[k, BEFORE], s.time[k, BEFORE], s.anchor_xy[k, BEFORE], s.anchor_yaw[k, BEFORE] = -1, 0.0, 0.0, 0.0
            s.start_pose[k], s.has_start[k] = s.pose[k], True
        else:
            s.clip[k, BEFORE], s.time[k, BEFORE] = now, s.time[k, NOW]
            s.anchor_xy[k, BEFORE], s.anchor_yaw[k, BEFORE] = s.anchor_xy[k, NOW], s.anchor_yaw[k, NOW]
            if now >= 0:
                s.has_start[k] = False
        s.blend_left[k] = self.blend_s if (s.clip[k, BEFORE] >= 0 or s.has_start[k]) else 0.0
        yaw = _heading(from_qpos[3:7]) - self.first_heading[clip]
        s.clip[k, NOW], s.time[k, NOW], s.anchor_xy[k, NOW], s.anchor_yaw[k, NOW] = clip, 0.0, from_qpos[0:2], yaw

    def facing(self, k: int) -> float:
        """ClipPlayer.facing of slot k."""
        s = self.s
        clip = s.clip[k, NOW]
        if clip < 0:
            return _heading(s.pose[k, 3:7])
        return math.remainder(float(s.anchor_yaw[k, NOW]) + self.first_heading[clip], 2 * math.pi)

    # --- vectorised ------------------------------------------------------------------------

    def _sample(self, clip: np.ndarray, time: np.ndarray, anchor_xy: np.ndarray, anchor_yaw: np.ndarray) -> np.ndarray:
        """(n, nq) poses of n playing clips (ClipPlayer._sample, row by row)."""
        n = self.length[clip]
        f = np.minimum(time * self.fps[clip], n - 1)
        i0 = np.floor(f).astype(np.int64)
        i1 = np.minimum(i0 + 1, n - 1)
        t = f - i0
        a, b = self.frames[clip, i0], self.frames[clip, i1]
        out = (1 - t)[:, None] * a + t[:, None] * b
        # the root's xy from the clip's first frame, turned by the anchor's yaw onto the anchor
        d = out[:, 0:2] - self.first_xy[clip]
        cy, sy = np.cos(anchor_yaw), np.sin(anchor_yaw)
        out[:, 0] = (anchor_xy[:, 0] + cy * d[:, 0]) - sy * d[:, 1]
        out[:, 1] = (anchor_xy[:, 1] + sy * d[:, 0]) + cy * d[:, 1]
        out[:, 3:7] = _yaw_mul(anchor_yaw, _nlerp(a[:, 3:7], b[:, 3:7], t))
        return out

    def step(self, dt: float, slots=None) -> None:
        """ClipPlayer.step(dt) of every slot of slots (distinct slot numbers; default all)."""
        self._step(self.s, np.arange(self.num_slots) if slots is None else np.asarray(slots, dtype=np.int64), dt)

    def _step(self, s: _Slots, rows: np.ndarray, dt: float) -> None:
        s.last_pose[rows] = s.pose[rows]
        rows = rows[s.clip[rows, NOW] >= 0]
        if not len(rows):
            return
        turn = s.turn_rate[rows] * dt
        turning = turn != 0
        if turning.any():
            r, turn = rows[turning], turn[turning]
            p, anchor = s.pose[r, 0:2], s.anchor_xy[r, NOW]
            ox, oy = anchor[:, 0] - p[:, 0], anchor[:, 1] - p[:, 1]
            c, sn = np.cos(turn), np.sin(turn)
            s.anchor_xy[r, NOW, 0] = p[:, 0] + (c * ox - sn * oy)
            s.anchor_xy[r, NOW, 1] = p[:, 1] + (sn * ox + c * oy)
            s.anchor_yaw[r, NOW] += turn
        s.time[rows, NOW] += dt
        # the blending rows: from the clip before (stepped on too) or from the start pose
        bl = s.blend_left[rows]
        before = s.clip[rows, BEFORE]
        blending = (bl > 0) & ((before >= 0) | s.has_start[rows])
        from_clip = blending & (before >= 0)
        rb = rows[from_clip]
        s.time[rb, BEFORE] += dt
        # one gather for the clips playing and the clips blended from
        both = (np.concatenate([rows, rb]), np.concatenate([np.zeros(len(rows), np.int64), np.ones(len(rb), np.int64)]))
        sampled = self._sample(s.clip[both], s.time[both], s.anchor_xy[both], s.anchor_yaw[both])
        target = sampled[: len(rows)]
        if blending.any():
            rw = rows[blending]
            old = s.start_pose[rw]
            old[from_clip[blending]] = sampled[len(rows) :]
            left = np.maximum(0.0, bl[blending] - dt)
            s.blend_left[rw] = left
            w = 1.0 - left / self.blend_s if self.blend_s > 0 else np.ones(len(rw))
            q = _nlerp(old[:, 3:7], target[blending, 3:7], w)
            mixed = (1 - w)[:, None] * old + w[:, None] * target[blending]
            mixed[:, 3:7] = q
            target[blending] = mixed
        s.pose[rows] = target
        # clips that reached their last frame: the next starts (per slot, rare)
        clip = s.clip[rows, NOW]
        ended = s.time[rows, NOW] * self.fps[clip] >= self.length[clip] - 1
        for k in rows[ended]:
            now = s.clip[k, NOW]
            if self.loop[now]:
                s.counter[k] += 1
                nxt = self._find(s, k, s.command[k])
                self._start(s, k, nxt if nxt >= 0 else now, s.pose[k])
            elif s.command[k] != self.guard:
                guard = self._find(s, k, self.guard)
                if guard >= 0:
                    s.command[k] = self.guard
                    self._start(s, k, guard, s.pose[k])

    def peek(self, ahead_s, step_s: float, slots=None) -> np.ndarray:
        """(len(slots), len(ahead_s), nq) poses the slots will reach ahead_s seconds on, stepping
        step_s (ClipPlayer.peek; their state is unchanged)."""
        slots = np.arange(self.num_slots) if slots is None else np.asarray(slots, dtype=np.int64)
        ahead_s = np.asarray(ahead_s, dtype=np.float64)
        ahead = self.s.take(slots)
        rows = np.arange(len(slots))
        out = np.zeros((len(slots), len(ahead_s), self.nq))
        done = 0
        for i in np.argsort(ahead_s, kind="stable"):
            t = max(0.0, float(ahead_s[i]))
            whole = int(math.floor(t / step_s + 1e-9)) if step_s > 0 else 0
            while done < whole:
                self._step(ahead, rows, step_s)
                done += 1
            rest = t - whole * step_s
            if rest > 1e-9 * max(step_s, 1e-6):
                last = ahead.take(rows)
                self._step(last, rows, rest)
                out[:, i] = last.pose
            else:
                out[:, i] = ahead.pose
        return out

    def hold_within(self, slots, xy: np.ndarray, max_m: float) -> np.ndarray:
        """ClipPlayer.hold_within of each slot of slots toward xy (len(slots), 2); True where
        it moved the clips."""
        slots = np.asarray(slots, dtype=np.int64)
        s = self.s
        d = s.pose[slots, 0:2] - np.asarray(xy)
        gap = np.hypot(d[:, 0], d[:, 1])
        far = gap > max_m
        if far.any():
            d, gap = d[far], gap[far]
            self.shift(slots[far], -d * (gap - max_m)[:, None] / gap[:, None])
        return far

    def shift(self, slots, dxy: np.ndarray) -> None:
        """Move the clips of slots (distinct) along the floor by dxy (len(slots), 2): their
        anchors, pose, last pose and blend start (what hold_within moves)."""
        k, s = np.asarray(slots, dtype=np.int64), self.s
        s.anchor_xy[k] += dxy[:, None, :]
        s.pose[k, 0:2] += dxy
        s.last_pose[k, 0:2] += dxy
        started = s.has_start[k]
        s.start_pose[k[started], 0:2] += dxy[started]

    def facings(self, slots) -> np.ndarray:
        """facing() of each slot of slots."""
        return np.array([self.facing(int(k)) for k in np.asarray(slots, dtype=np.int64)])

    # --- checkpoints -----------------------------------------------------------------------

    def state_dict(self) -> dict:
        return {f.name: getattr(self.s, f.name).copy() for f in fields(self.s)} | {"names": list(self.names)}

    def load_state_dict(self, state: dict) -> None:
        if state["names"] != self.names:
            raise ValueError(f"clip commands {state['names']} of the state differ from the library's {self.names}")
        if state["pose"].shape != self.s.pose.shape:
            raise ValueError(f"state of {state['pose'].shape} poses; this batch holds {self.s.pose.shape}")
        self.s = _Slots(**{f.name: np.array(state[f.name]) for f in fields(_Slots)})

    def slot_state(self, k: int) -> dict:
        """Slot k as ClipPlayer.state_dict has it (ClipPlayer.from_state restores it)."""
        s = self.s

        def playing(j: int) -> _Playing:
            return _Playing(int(s.clip[k, j]), float(s.time[k, j]), s.anchor_xy[k, j].copy(), float(s.anchor_yaw[k, j]))

        return {
            "nq": self.nq, "turn_rate": float(s.turn_rate[k]), "blend_s": self.blend_s,
            "current_command": self.names[s.command[k]], "now": playing(NOW), "before": playing(BEFORE),
            "blend_left": float(s.blend_left[k]), "pose": s.pose[k].copy(), "last_pose": s.last_pose[k].copy(),
            "start_pose": s.start_pose[k].copy() if s.has_start[k] else None, "counter": int(s.counter[k]),
        }  # fmt: skip

    def load_slot_state(self, k: int, state: dict) -> None:
        """Slot k from a ClipPlayer.state_dict."""
        if state.get("nq", self.nq) != self.nq or state.get("blend_s", self.blend_s) != self.blend_s:
            raise ValueError(f"clip player state of nq {state.get('nq')}, blend_s {state.get('blend_s')}; "
                             f"this batch plays nq {self.nq}, blend_s {self.blend_s}")  # fmt: skip
        command = state["current_command"]
        if command not in self._index:
            raise ValueError(f"clip player state commands {command!r}; known: {', '.join(self.names)}")
        s = self.s
        self.clear(k)
        for j, p in ((NOW, state["now"]), (BEFORE, state["before"])):
            s.clip[k, j], s.time[k, j], s.anchor_xy[k, j], s.anchor_yaw[k, j] = p.clip, p.time, p.anchor_xy, p.anchor_yaw
        s.turn_rate[k], s.blend_left[k], s.counter[k] = state["turn_rate"], state["blend_left"], state["counter"]
        s.command[k] = self._index[command]
        s.pose[k], s.last_pose[k] = state["pose"], state["last_pose"]
        s.has_start[k] = state["start_pose"] is not None
        if s.has_start[k]:
            s.start_pose[k] = state["start_pose"]


class SlotPlayer:
    """One slot of a BatchClipPlayer with the interface the command players use of a ClipPlayer
    (aip.command_player): command, current_command, commands, pose, facing, turn_rate; and for
    reading a slot on its own: now, peek, state_dict, clone (a ClipPlayer of the slot's state)."""

    __slots__ = ("batch", "k")

    def __init__(self, batch: BatchClipPlayer, k: int):
        self.batch, self.k = batch, k

    def command(self, command: str) -> None:
        self.batch.command(self.k, command)

    def commands(self) -> list[str]:
        return self.batch.commands()

    def facing(self) -> float:
        return self.batch.facing(self.k)

    @property
    def current_command(self) -> str:
        return self.batch.names[self.batch.s.command[self.k]]

    @property
    def moving(self) -> bool:
        return bool(self.batch.moving([self.k])[0])

    @property
    def pose(self) -> np.ndarray:
        """A copy of the slot's pose."""
        return self.batch.s.pose[self.k].copy()

    @property
    def counter(self) -> int:
        return int(self.batch.s.counter[self.k])

    @property
    def turn_rate(self) -> float:
        return float(self.batch.s.turn_rate[self.k])

    @turn_rate.setter
    def turn_rate(self, value: float) -> None:
        self.batch.s.turn_rate[self.k] = value

    @property
    def now(self) -> _Playing:
        """A copy of the clip playing (ClipPlayer.now)."""
        return self.batch.slot_state(self.k)["now"]

    def peek(self, ahead_s, step_s: float) -> np.ndarray:
        """ClipPlayer.peek of this slot alone: (len(ahead_s), nq)."""
        return self.batch.peek(ahead_s, step_s, [self.k])[0]

    def state_dict(self) -> dict:
        return self.batch.slot_state(self.k)

    def clone(self) -> ClipPlayer:
        """A ClipPlayer with a copy of this slot's state (the slot goes on unchanged)."""
        return ClipPlayer.from_state(self.batch.clips, self.batch.nq, self.batch.slot_state(self.k))


def _nlerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Rows of clip_player._nlerp: (n, 4) quaternions a, b and (n,) weights t (the same
    operations in the same order, on whole rows)."""
    ab = a * b
    k = np.where(((ab[:, 0] + ab[:, 1]) + ab[:, 2]) + ab[:, 3] < 0, -t, t)
    q = (1 - t)[:, None] * a + k[:, None] * b
    q2 = q * q
    return q / np.sqrt(((q2[:, 0] + q2[:, 1]) + q2[:, 2]) + q2[:, 3])[:, None]


_SWAP = [3, 2, 1, 0]
_SIGN = np.array([-1.0, -1.0, 1.0, 1.0])


def _yaw_mul(yaw: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Rows of clip_player._yaw_mul: (n,) yaws, (n, 4) quaternions; c * (w, x, y, z) then
    -s * z, -s * y, +s * x, +s * w (a negated product added is the product subtracted)."""
    half = 0.5 * yaw
    return np.cos(half)[:, None] * q + _SIGN * (np.sin(half)[:, None] * q[:, _SWAP])
