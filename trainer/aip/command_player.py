"""Players that drive the player's boxer by commands, for the trainer's partners: the demo's
autoplay script, random players and a pressing player, and the demo's auto-face.

The rules are the runtime's (godot_plugin/bench/spar_bench.cpp `Player`, which reproduces the
demo's PlayerInput under `--autoplay`):

- a script is entries `<command> <hold_s> <next_s>`: the first starts 0.5 s in, each next one
  `next_s` after the last; a punch or dodge is one tap (the command once); a step is held for
  `hold_s` and commanded again whenever the step before it has ended while it is held;
- auto-face turns the boxer toward a point: turn rate = clip(3 x heading error, +-2.5 rad/s), the
  error taken from the clip player's own pose (the reference), not the body's: a tracked body
  that lags its reference would otherwise keep the reference turning past the target.

Script files use the same format as `spar_bench --script FILE` ('#' starts a comment).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aip import rules
from aip.clip_player import ClipPlayer

STRIKES = ("jab", "cross", "hook", "dodge")
START_S = 0.5  # the first entry starts after the bout has settled
FACE_GAIN = rules.FACE_GAIN
FACE_MAX_RAD_S = rules.FACE_MAX_RAD_S
# times are compared with this slack, so that clocks summed in other steps (physics steps here,
# game ticks in spar_bench, frame deltas in the demo) fire an entry on the same tick
CLOCK_TOL_S = 1e-9


@dataclass(frozen=True)
class Entry:
    command: str
    hold_s: float
    next_s: float


# The demo's autoplay script (demo_project/scenes/autoplay.gd) as clip commands; a test holds the
# three copies (this, autoplay.gd and spar_bench.cpp) equal.
DEMO_SCRIPT = (
    Entry("step_forward", 0.7, 0.8), Entry("jab", 0.0, 0.5), Entry("cross", 0.0, 0.8),
    Entry("step_back", 0.5, 0.6), Entry("hook", 0.0, 0.9), Entry("step_left", 0.6, 0.7),
    Entry("jab", 0.0, 0.45), Entry("jab", 0.0, 0.7), Entry("dodge", 0.0, 0.9),
    Entry("step_right", 0.6, 0.7), Entry("step_forward", 0.4, 0.5), Entry("cross", 0.0, 1.0),
)  # fmt: skip


def load_script(path: str | Path, commands: list[str]) -> tuple[Entry, ...]:
    """Entries of a script file; errors name the file and line and what is allowed."""
    out = []
    for no, line in enumerate(Path(path).read_text().splitlines(), 1):
        words = line.split("#", 1)[0].split()
        if not words:
            continue
        try:
            command, hold, nxt = words[0], float(words[1]), float(words[2])
            ok = len(words) == 3 and hold >= 0 and nxt > 0
        except (IndexError, ValueError):
            ok = False
        if not ok:
            raise ValueError(f"{path}:{no}: expected '<command> <hold_s >= 0> <next_s > 0>', found {line!r}")
        if command not in commands:
            raise ValueError(f"{path}:{no}: unknown command {command!r}; the clips know: {', '.join(commands)}")
        out.append(Entry(command, hold, nxt))
    if not out:
        raise ValueError(f"{path}: no entries")
    return tuple(out)


def random_script(commands: list[str], seed: int, count: int = 64) -> tuple[Entry, ...]:
    """count entries drawn from commands: steps held 0.3-0.8 s, punches tapped, 0.4-1.0 s apart
    (the distribution of `spar_bench --player random:SEED`)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        c = commands[int(rng.integers(len(commands)))]
        hold = 0.0 if c in STRIKES else float(rng.uniform(0.3, 0.8))
        out.append(Entry(c, hold, max(hold + 0.1, float(rng.uniform(0.4, 1.0)))))
    return tuple(out)


class ScriptPlayer:
    """Plays a script (looping) into a ClipPlayer, one game tick at a time."""

    def __init__(self, script: tuple[Entry, ...], start_index: int = 0):
        self.script = script
        self.index = start_index % len(script)
        self.next, self.release = START_S, -1.0
        self.held = ""

    def play(self, player: ClipPlayer, t: float, tick_s: float, distance_m: float = 0.0) -> None:
        if t >= self.release - CLOCK_TOL_S:
            self.held = ""
        if t >= self.next - CLOCK_TOL_S:
            e = self.script[self.index]
            self.index = (self.index + 1) % len(self.script)
            if e.command in STRIKES:
                player.command(e.command)
            else:
                self.held = e.command
            self.release = t + max(e.hold_s, tick_s * 0.5)
            self.next = t + e.next_s
        if self.held and player.current_command not in STRIKES and player.current_command != self.held:
            player.command(self.held)


class PressingPlayer:
    """Walks in until within reach, then throws a combination, steps back out and comes again."""

    COMBO = (Entry("jab", 0.0, 0.35), Entry("jab", 0.0, 0.4), Entry("cross", 0.0, 0.5), Entry("hook", 0.0, 0.7))

    def __init__(self, reach_m: float = 1.1, start_index: int = 0):
        self.reach_m = reach_m
        self.combo: ScriptPlayer | None = None
        self.combo_end = -1.0
        self.back_until = -1.0
        self.start_index = start_index

    def play(self, player: ClipPlayer, t: float, tick_s: float, distance_m: float = 0.0) -> None:
        if t < START_S - CLOCK_TOL_S:
            return
        if self.combo is not None:
            self.combo.play(player, t, tick_s)
            if t >= self.combo_end - CLOCK_TOL_S:
                self.combo, self.back_until = None, t + 0.6
            return
        if t < self.back_until - CLOCK_TOL_S:
            if player.current_command not in STRIKES and player.current_command != "step_back":
                player.command("step_back")
            return
        if distance_m > self.reach_m:
            if player.current_command not in STRIKES and player.current_command != "step_forward":
                player.command("step_forward")
            return
        self.combo = ScriptPlayer(self.COMBO, self.start_index)
        self.combo.next = t
        self.combo_end = t + sum(e.next_s for e in self.COMBO)


def face(player: ClipPlayer, target_xy: np.ndarray) -> None:
    """Auto-face: turn the clips toward target_xy from where the clip playing faces
    (ClipPlayer.facing: steady while a punch turns the pelvis)."""
    wanted = math.atan2(target_xy[1] - player.pose[1], target_xy[0] - player.pose[0])
    err = math.remainder(wanted - player.facing(), 2 * math.pi)
    player.turn_rate = min(max(err * FACE_GAIN, -FACE_MAX_RAD_S), FACE_MAX_RAD_S)


def make_player(kind: str, commands: list[str], seed: int):
    """'script' (the demo's), 'random' (a random script of this seed) or 'pressing'."""
    if kind == "script":
        return ScriptPlayer(DEMO_SCRIPT, seed)
    if kind == "random":
        return ScriptPlayer(random_script(commands, seed))
    if kind == "pressing":
        return PressingPlayer(start_index=seed)
    raise ValueError(f"unknown partner player {kind!r}; known: script, random, pressing")
