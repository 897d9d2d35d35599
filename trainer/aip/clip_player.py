"""The command-driven clip player of the player's boxer, as the runtime has it (`aip::Puppet`,
godot_plugin/src/core/puppet.cpp): the trainer's partners play the same clips the same way.

Rules (one definition, two implementations held equal by tests/python/test_clip_player.py
against the C++ core on a shared fixture):

- a command names clips (the library's `command` column); clips of one command take turns;
- a new clip starts where the player stands and faces: its first frame's root is moved to the
  current pose's xy and turned by the heading difference; over `blend_s` the pose blends from
  the clip before (still playing on) to the new one (positions linear, root rotation nlerp);
  a clip started while a blend is under way blends from the pose reached, held;
- a looping clip (guard) restarts from where it stands at its end; a one-shot move (punch,
  step, dodge) hands back to the guard at its end; a repeated command of the looping clip
  playing keeps it looping;
- `turn_rate` (rad/s) turns the clip's anchor about where the player stands; `facing()` is where
  the clip playing faces (auto-face turns from it);
- `hold_within(xy, max_m)` moves the clips along the floor so the pose stays within max_m of
  a body that is pushed away from it.

Library file format: docs of `load_library` (the runtime's `load_puppet_clips`).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

HEADER = "aip-puppet-clips 1"
BLEND_S = 0.2


@dataclass
class Clip:
    name: str
    command: str
    fps: float
    loop: bool
    frames: np.ndarray  # (T, nq)
    first_line: int = 0  # line of its first frame in the library file (0: not read from one)


def load_library(path: str | Path) -> list[Clip]:
    """`aip-puppet-clips 1`, then per clip `clip <name> <command> <fps> <frames> <nq> <loop>` and
    one line of nq numbers per frame. Errors name the file and line."""
    lines = Path(path).read_text().splitlines()
    if not lines or not lines[0].startswith(HEADER):
        raise ValueError(f"{path}:1: expected the header {HEADER!r}")
    clips, i = [], 1
    while i < len(lines):
        if not lines[i].strip():
            i += 1
            continue
        head = lines[i].split()
        if len(head) != 7 or head[0] != "clip":
            raise ValueError(f"{path}:{i + 1}: expected 'clip <name> <command> <fps> <frames> <nq> <loop>'")
        _, name, command, fps, n, nq, loop = head
        n, nq = int(n), int(nq)
        rows = lines[i + 1 : i + 1 + n]
        if len(rows) != n:
            raise ValueError(f"{path}:{i + 1}: clip {name!r} ends after {len(rows)} of {n} frames")
        frames = np.array([[float(v) for v in r.split()] for r in rows])
        if frames.shape != (n, nq) or not np.isfinite(frames).all():
            raise ValueError(f"{path}:{i + 2}: clip {name!r} needs {n} rows of {nq} finite numbers")
        clips.append(Clip(name, command, float(fps), loop != "0", frames, i + 2))
        i += 1 + n
    if not clips:
        raise ValueError(f"{path}: no clips in the library")
    return clips


def _heading(q: np.ndarray) -> float:
    fx = 1 - 2 * (q[2] * q[2] + q[3] * q[3])
    fy = 2 * (q[1] * q[2] + q[0] * q[3])
    return math.atan2(fy, fx)


def _nlerp(a, b, t: float) -> tuple[float, float, float, float]:
    """Normalised lerp of two quaternions (4 floats each), along the shorter way."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    k = -t if aw * bw + ax * bx + ay * by + az * bz < 0 else t
    u = 1 - t
    w, x, y, z = u * aw + k * bw, u * ax + k * bx, u * ay + k * by, u * az + k * bz
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return w / n, x / n, y / n, z / n


def _yaw_mul(yaw: float, q) -> tuple[float, float, float, float]:
    """The rotation about world z by yaw, then q (wxyz): quat_mul(yaw_quat(yaw), q), unrolled
    in floats (the clip player samples poses every physics step and every peek)."""
    c, s = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    w, x, y, z = q
    return c * w - s * z, c * x - s * y, c * y + s * x, c * z + s * w


@dataclass
class _Playing:
    clip: int = -1
    time: float = 0.0
    anchor_xy: np.ndarray = field(default_factory=lambda: np.zeros(2))
    anchor_yaw: float = 0.0


class ClipPlayer:
    def __init__(self, clips: list[Clip], nq: int):
        self.clips = [c for c in clips if c.frames.shape[1] == nq and len(c.frames)]
        self.nq = nq
        self.turn_rate = 0.0
        self.blend_s = BLEND_S
        self.current_command = "guard"
        self.now, self.before = _Playing(), _Playing()
        self.blend_left = 0.0
        self.pose = np.zeros(nq)
        self.pose[3] = 1.0
        self.last_pose = self.pose.copy()
        self.start_pose: np.ndarray | None = None
        self.counter = 0
        # the roots (xy, z, quat) of every frame as floats, for the per-step sampling
        self._root_rows = [c.frames[:, 0:7].tolist() for c in self.clips]
        self._first_xy = [tuple(c.frames[0, 0:2].tolist()) for c in self.clips]

    def commands(self) -> list[str]:
        return list(dict.fromkeys(c.command for c in self.clips))

    def _find(self, command: str) -> int:
        matches = [i for i, c in enumerate(self.clips) if c.command == command]
        return matches[self.counter % len(matches)] if matches else -1

    def command(self, command: str) -> None:
        clip = self._find(command)
        if clip < 0:
            raise ValueError(f"unknown clip command {command!r}; known: {', '.join(self.commands())}")
        if command == self.current_command and self.now.clip >= 0 and self.clips[self.now.clip].loop:
            return
        self.counter += 1
        self.current_command = command
        self._start(clip, self.pose)

    @property
    def moving(self) -> bool:
        """Whether a one-shot move (punch, step, dodge) plays, not the looping guard."""
        return self.now.clip >= 0 and not self.clips[self.now.clip].loop

    def reset(self, qpos: np.ndarray) -> None:
        self.start_pose = None
        self.pose = np.array(qpos, dtype=np.float64)
        self.last_pose = self.pose.copy()
        self.now, self.before = _Playing(), _Playing()
        self.blend_left = 0.0
        self.current_command = "guard"
        guard = self._find("guard")
        if guard >= 0:
            self._start(guard, qpos)
            self.start_pose = self.pose.copy()
            self.blend_left = self.blend_s

    def _start(self, clip: int, from_qpos: np.ndarray) -> None:
        # mid-blend, the pose reached is the blend's source (held), so that the clip before the
        # last one does not drop out of the mix at once; else the clip before plays on
        mid_blend = self.blend_left > 0 and self.now.clip >= 0
        self.before = _Playing() if mid_blend else self.now
        if mid_blend:
            self.start_pose = self.pose.copy()
        elif self.before.clip >= 0:
            self.start_pose = None
        self.blend_left = self.blend_s if (self.before.clip >= 0 or self.start_pose is not None) else 0.0
        c = self.clips[clip]
        self.now = _Playing(clip, 0.0, np.array(from_qpos[0:2], dtype=np.float64),
                            _heading(from_qpos[3:7]) - _heading(c.frames[0, 3:7]))

    def _sample(self, p: _Playing) -> np.ndarray:
        c = self.clips[p.clip]
        n = len(c.frames)
        f = min(p.time * c.fps, n - 1)
        i0 = int(math.floor(f))
        i1 = i0 + 1 if i0 + 1 < n else i0
        t = f - i0
        out = (1 - t) * c.frames[i0] + t * c.frames[i1]  # root height and hinges; xy, rotation below
        rows, (x0, y0) = self._root_rows[p.clip], self._first_xy[p.clip]
        ra, rb = rows[i0], rows[i1]
        dx = (1 - t) * ra[0] + t * rb[0] - x0
        dy = (1 - t) * ra[1] + t * rb[1] - y0
        cy, sy = math.cos(p.anchor_yaw), math.sin(p.anchor_yaw)
        ax, ay = p.anchor_xy
        out[0] = ax + cy * dx - sy * dy
        out[1] = ay + sy * dx + cy * dy
        out[3:7] = _yaw_mul(p.anchor_yaw, _nlerp(ra[3:7], rb[3:7], t))
        return out

    def step(self, dt: float) -> None:
        self.last_pose = self.pose.copy()
        if self.now.clip < 0:
            return
        turn = self.turn_rate * dt
        if turn != 0:
            (px, py), (ax, ay) = self.pose[0:2].tolist(), self.now.anchor_xy.tolist()
            ox, oy = ax - px, ay - py
            c, s = math.cos(turn), math.sin(turn)
            self.now.anchor_xy = np.array([px + (c * ox - s * oy), py + (s * ox + c * oy)])
            self.now.anchor_yaw += turn
        self.now.time += dt
        clip = self.clips[self.now.clip]
        target = self._sample(self.now)
        if self.blend_left > 0 and (self.before.clip >= 0 or self.start_pose is not None):
            if self.before.clip >= 0:
                self.before.time += dt
                old = self._sample(self.before)
            else:
                old = self.start_pose
            self.blend_left = max(0.0, self.blend_left - dt)
            w = 1.0 - self.blend_left / self.blend_s if self.blend_s > 0 else 1.0
            q = _nlerp(old[3:7].tolist(), target[3:7].tolist(), w)
            target = (1 - w) * old + w * target
            target[3:7] = q
        self.pose = target
        if self.now.time * clip.fps >= len(clip.frames) - 1:
            if clip.loop:
                self.counter += 1
                nxt = self._find(self.current_command)
                self._start(nxt if nxt >= 0 else self.now.clip, self.pose)
            elif self.current_command != "guard":
                guard = self._find("guard")
                if guard >= 0:
                    self.current_command = "guard"
                    self._start(guard, self.pose)

    def peek(self, ahead_s, step_s: float) -> np.ndarray:
        """(len(ahead_s), nq) poses the player will reach ahead_s seconds on, stepping step_s
        (its state is unchanged; the runtime's Puppet::peek_frames)."""
        order = np.argsort(ahead_s, kind="stable")
        ahead = self.clone()
        out = np.zeros((len(ahead_s), self.nq))
        done = 0
        for i in order:
            t = max(0.0, float(ahead_s[i]))
            whole = int(math.floor(t / step_s + 1e-9)) if step_s > 0 else 0
            while done < whole:
                ahead.step(step_s)
                done += 1
            rest = t - whole * step_s
            if rest > 1e-9 * max(step_s, 1e-6):
                last = ahead.clone()
                last.step(rest)
                out[i] = last.pose
            else:
                out[i] = ahead.pose
        return out

    # what a checkpoint keeps: the playing state, not the clips or what is derived from them
    _DERIVED = ("clips", "_root_rows", "_first_xy")

    def state_dict(self) -> dict:
        return copy.deepcopy({k: v for k, v in vars(self).items() if k not in self._DERIVED})

    @classmethod
    def from_state(cls, clips: list[Clip], nq: int, state: dict) -> ClipPlayer:
        player = cls(clips, nq)
        vars(player).update(copy.deepcopy({k: v for k, v in state.items() if k not in cls._DERIVED}))
        return player

    def clone(self) -> ClipPlayer:
        """A copy with its own state that shares the clips."""
        new = copy.copy(self)
        new.now, new.before = copy.copy(self.now), copy.copy(self.before)
        new.pose, new.last_pose = self.pose.copy(), self.last_pose.copy()
        new.start_pose = None if self.start_pose is None else self.start_pose.copy()
        return new

    def facing(self) -> float:
        """Where the clip playing faces (radians about +z): its first frame's heading as it was
        placed, steady while a punch turns the pelvis; the pose's heading when no clip plays."""
        if self.now.clip < 0:
            return _heading(self.pose[3:7])
        first = self.clips[self.now.clip].frames[0, 3:7]
        return math.remainder(self.now.anchor_yaw + _heading(first), 2 * math.pi)

    def hold_within(self, xy: np.ndarray, max_m: float) -> bool:
        d = self.pose[0:2] - np.asarray(xy)
        gap = float(np.hypot(*d))
        if gap <= max_m:
            return False
        shift = d * (gap - max_m) / gap
        for p in (self.now, self.before):
            p.anchor_xy = p.anchor_xy - shift
        for pose in (self.pose, self.last_pose, self.start_pose):
            if pose is not None:
                pose[0:2] -= shift
        return True
