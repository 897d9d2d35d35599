"""The clip player of the player's boxer in Python (aip.clip_player, the trainer's partners)
against the runtime's (aip::Puppet): a shared script and the poses it gives.

`write_clip_player_fixture` writes the script and the Python poses; the C++ test
`ClipPlayerParity.*` (godot_plugin/tests/test_clip_player_parity.cpp, run by test_core_cpp.py)
replays it on aip::Puppet and compares.

Script (`clip_player_script.txt`):
    aip-clip-player-script 1 <dt> <steps>
    reset <nq numbers>
    at <step> command <name> | turn_rate <rad/s> | hold_within <x> <y> <max_m> | peek <step_s> <k> <t1..tk>
Expected (`clip_player_expected.txt`): one line of nq numbers per step (the pose after it), then
one line per peek (k x nq numbers).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from aip.clip_player import ClipPlayer, load_library

REPO = Path(__file__).resolve().parents[2]
CLIPS = REPO / "demo_project" / "puppet" / "clips.txt"
DT = 1.0 / 120.0
STEPS = 720

EVENTS = [
    (60, "command", "jab"),
    (120, "command", "step_forward"),
    (132, "command", "cross"),  # during the blend into the step
    (240, "turn_rate", 1.0),
    (300, "peek", (DT, 1 / 30, 2 / 30, 8 / 30)),
    (360, "turn_rate", 0.0),
    (420, "command", "guard"),  # the looping clip playing: keeps looping
    (480, "hold_within", (0.6, -0.2, 0.25)),
    (540, "command", "hook"),
    (600, "command", "dodge"),
    (610, "peek", (DT, 1 / 30, 0.25, 0.5)),
    (660, "command", "step_left"),
]


def library():
    if not CLIPS.exists():
        pytest.fail(f"{CLIPS} missing: run `make puppet` first")
    return load_library(CLIPS)


def start_pose(clips) -> np.ndarray:
    guard = next(c for c in clips if c.command == "guard")
    q = guard.frames[0].copy()
    q[0:2] = [0.3, -0.1]
    return q


def play(clips):
    """(poses (STEPS, nq), peeks [array (k, nq)], script lines)."""
    player = ClipPlayer(clips, clips[0].frames.shape[1])
    q0 = start_pose(clips)
    player.reset(q0)
    lines = [f"aip-clip-player-script 1 {DT!r} {STEPS}", "reset " + " ".join(repr(float(v)) for v in q0)]
    poses, peeks = [], []
    events = {}
    for at, kind, value in EVENTS:
        events.setdefault(at, []).append((kind, value))
    for step in range(STEPS):
        for kind, value in events.get(step, []):
            if kind == "command":
                player.command(value)
                lines.append(f"at {step} command {value}")
            elif kind == "turn_rate":
                player.turn_rate = value
                lines.append(f"at {step} turn_rate {value!r}")
            elif kind == "hold_within":
                x, y, m = value
                player.hold_within(np.array([x, y]), m)
                lines.append(f"at {step} hold_within {x!r} {y!r} {m!r}")
            elif kind == "peek":
                peeks.append(player.peek(np.array(value), DT))
                lines.append(f"at {step} peek {DT!r} {len(value)} " + " ".join(f"{t!r}" for t in value))
        player.step(DT)
        poses.append(player.pose.copy())
    return np.array(poses), peeks, lines


def write_clip_player_fixture(out: Path) -> None:
    poses, peeks, lines = play(library())
    (out / "clip_player_script.txt").write_text("\n".join(lines) + "\n")
    rows = [" ".join(f"{v:.17g}" for v in p) for p in poses]
    rows += [" ".join(f"{v:.17g}" for v in p.ravel()) for p in peeks]
    (out / "clip_player_expected.txt").write_text("\n".join(rows) + "\n")


def test_the_script_exercises_every_rule():
    clips = library()
    poses, peeks, _ = play(clips)
    assert np.isfinite(poses).all()
    # blends are continuous: where a command starts a clip (even mid-blend, as at 132 and 540,
    # and where the guard loop restarts at 537) no hinge jumps
    steps = np.abs(np.diff(poses[:, 7:], axis=0)).max(-1)
    for at, kind, _ in EVENTS:
        if kind == "command":
            assert steps[at - 1 : at + 2].max() < 0.2, (at, steps[at - 1 : at + 2])
    # the turn turned the heading by about 1 rad over 1 s
    def yaw(q):
        return np.arctan2(2 * (q[1] * q[2] + q[0] * q[3]), 1 - 2 * (q[2] ** 2 + q[3] ** 2))
    assert abs(np.angle(np.exp(1j * (yaw(poses[359, 3:7]) - yaw(poses[239, 3:7])))) - 1.0) < 0.35
    # hold_within pulled the root to 0.25 m of the given point
    assert np.hypot(*(poses[480, 0:2] - [0.6, -0.2])) <= 0.25 + 0.05
    # peeking does not change the player, and a peek one step ahead is the next step's pose
    assert np.allclose(peeks[0][0], poses[300], atol=1e-12)


def test_peek_matches_stepping_a_copy():
    clips = library()
    player = ClipPlayer(clips, clips[0].frames.shape[1])
    player.reset(start_pose(clips))
    for _ in range(30):
        player.step(DT)
    player.command("jab")
    ahead = player.peek(np.array([8 / 30, 1 / 30, 0.9]), DT)
    for k, t in enumerate([8 / 30, 1 / 30, 0.9]):
        copy = player.clone()
        for _ in range(round(t / DT)):
            copy.step(DT)
        assert np.allclose(ahead[k], copy.pose, atol=1e-12), t


def test_unknown_command_and_bad_library(tmp_path):
    player = ClipPlayer(library(), 35)
    with pytest.raises(ValueError, match="unknown clip command 'uppercut'; known: "):
        player.command("uppercut")
    bad = tmp_path / "clips.txt"
    bad.write_text("aip-puppet-clips 1\nclip a guard 30 2 35 1\n" + " ".join(["0"] * 35) + "\n")
    with pytest.raises(ValueError, match=r"clips.txt:2: clip 'a' ends after 1 of 2 frames"):
        load_library(bad)


def test_auto_face_turns_from_where_the_clip_faces_not_the_pelvis():
    # A cross swings the pelvis; auto-face toward where the boxer faces must not turn against it.
    import math

    from aip import command_player as cp
    from aip.clip_player import _heading

    clips = library()
    player = ClipPlayer(clips, clips[0].frames.shape[1])
    player.reset(start_pose(clips))
    for _ in range(60):
        player.step(DT)
    player.command("cross")
    player.step(DT)
    facing = player.facing()  # the cross is placed where the pelvis heads as it starts
    target = player.pose[0:2] + 3.0 * np.array([math.cos(facing), math.sin(facing)])
    swing, turns = [], []
    for _ in range(40):
        cp.face(player, target)
        turns.append(abs(player.turn_rate))
        player.step(DT)
        swing.append(abs(math.remainder(_heading(player.pose[3:7]) - facing, 2 * math.pi)))
    assert max(swing) > 0.1  # the pelvis does turn in a cross
    assert max(turns) < 0.15  # the clips barely turn: the target stays where the clip faces
    # the turn the pose's heading would have asked for: what the clips did before
    assert cp.FACE_GAIN * max(swing) > 10 * max(turns)
