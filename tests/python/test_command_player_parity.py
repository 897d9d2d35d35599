"""The command players in Python (aip.command_player: the demo's script, the pressing player,
auto-face; the trainer's tracked partners) against the runtime's (godot_plugin/src/core/
command_player.h): each plays 20 s of game ticks into a clip player, the opponent's distance
swinging in and out of reach, and the C++ core test `CommandPlayerParity.*`
(godot_plugin/tests/test_command_player.cpp) replays the trace.

Trace (`command_player_<kind>.txt`, kind: script or pressing):
    aip-command-player-trace 1 <kind> <start index> <ticks> <tick substeps> <dt> <target x> <target y>
    reset <nq numbers>                      the clip player's reset pose
    <t> <distance> <command> <turn rate> <nq numbers>   per tick: the clock and distance given to
        play(), then the current command and auto-face's turn rate after play() and face(), and
        the pose after the tick's physics steps
"""

from __future__ import annotations

import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from test_core_cpp import core_tests_binary

from aip import command_player as cp
from aip.clip_player import ClipPlayer, load_library

REPO = Path(__file__).resolve().parents[2]
CLIPS = REPO / "demo_project" / "puppet" / "clips.txt"
DT = 1.0 / 120.0
TICK_SUBSTEPS = 2
TICKS = 1200  # 20 s of 60 Hz ticks
TARGET = (2.0, 0.7)  # where auto-face aims


def distance_at(t: float) -> float:
    """The opponent's distance: in and out of the pressing player's reach (1.1 m)."""
    return 1.6 + 0.8 * math.sin(0.9 * t)


def trace(kind: str, start: int) -> tuple[list[str], list[str]]:
    """(file lines, commands after each tick) of one player."""
    if not CLIPS.exists():
        pytest.fail(f"{CLIPS} missing: run `make puppet` first")
    clips = load_library(CLIPS)
    nq = clips[0].frames.shape[1]
    player = ClipPlayer(clips, nq)
    guard = next(c for c in clips if c.command == "guard")
    q0 = guard.frames[0].copy()
    q0[0:2] = [0.3, -0.1]
    player.reset(q0)
    commander = cp.ScriptPlayer(cp.DEMO_SCRIPT, start) if kind == "script" else cp.PressingPlayer(start_index=start)
    lines = [f"aip-command-player-trace 1 {kind} {start} {TICKS} {TICK_SUBSTEPS} {DT:.17g} {TARGET[0]} {TARGET[1]}",
             "reset " + " ".join(f"{v:.17g}" for v in q0)]  # fmt: skip
    commands = []
    t = 0.0
    for _ in range(TICKS):
        d = distance_at(t)
        commander.play(player, t, TICK_SUBSTEPS * DT, d)
        cp.face(player, np.array(TARGET))
        command, turn = player.current_command, player.turn_rate
        for _ in range(TICK_SUBSTEPS):
            player.step(DT)
        lines.append(f"{t:.17g} {d:.17g} {command} {turn:.17g} " + " ".join(f"{v:.17g}" for v in player.pose))
        commands.append(command)
        t += TICK_SUBSTEPS * DT
    return lines, commands


@pytest.mark.parametrize("kind,start", [("script", 0), ("pressing", 1)])
def test_core_command_players_replay_the_python_players(tmp_path, kind, start):
    lines, commands = trace(kind, start)
    # the trace exercises the players: the script's strikes and steps, the pressing player's
    # walk in, combination and step back
    wanted = {"jab", "cross", "hook", "step_forward", "step_back"}
    assert wanted <= set(commands), sorted(set(commands))
    (tmp_path / f"command_player_{kind}.txt").write_text("\n".join(lines) + "\n")
    proc = subprocess.run([str(core_tests_binary()), "--gtest_filter=CommandPlayerParity.*"], capture_output=True,
                          text=True, timeout=120, env=dict(os.environ, AIP_COMMAND_PLAYER_DIR=str(tmp_path),
                                                           AIP_PUPPET_CLIPS=str(CLIPS)))  # fmt: skip
    print(proc.stdout[-3000:])
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-3000:]
    assert "SKIPPED" not in proc.stdout and "[  PASSED  ] 1 test" in proc.stdout, proc.stdout[-3000:]
    assert f"[ parity ] command player '{kind}'" in proc.stdout


def test_pressing_player_phases():
    """Nothing before 0.5 s; in from afar; at reach the combination, then 0.6 s back."""
    _, commands = trace("pressing", 0)
    tick = TICK_SUBSTEPS * DT
    first = next(i for i, c in enumerate(commands) if c != "guard")
    assert first * tick >= cp.START_S - 1e-9 and commands[first] == "step_forward"
    jab = commands.index("jab")
    assert "step_back" in commands[jab:]
