"""The puppet library's pick: one guard and one segment per command, the segments standing most
alike under the pelvis; lunges faster than a boxer's step are left out."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from aip import names
from aip.env import ArenaLayout
from aip.motion import puppet as pp

REPO = Path(__file__).resolve().parents[2]

FPS = 30.0


def stand_pose() -> np.ndarray:
    model = mujoco.MjModel.from_xml_path(str(pp.ARENA))
    fighter = ArenaLayout.from_model(model, names).fighters[0]
    key = model.key_qpos[0] if model.nkey else model.qpos0
    return key[fighter.qpos_idx].copy()


def segment(command: str, pose: np.ndarray, frames: int = 24, step_m: float = 0.0, tag: str = "") -> pp.Segment:
    qpos = np.repeat(pose[None], frames, axis=0)
    qpos[:, 0] += np.arange(frames) * step_m  # step_m per frame along x
    return pp.Segment(command, f"{command}{tag}", 0, frames, qpos, FPS)


def wide(pose: np.ndarray, rad: float) -> np.ndarray:
    """The same pose with the legs spread sideways by rad at each hip."""
    q = pose.copy()
    q[7 + names.JOINTS.index("right_hip_x")] -= rad
    q[7 + names.JOINTS.index("left_hip_x")] += rad
    return q


def test_stance_is_the_feet_under_the_pelvis_and_turns_with_it():
    pose = stand_pose()
    a = pp.stance(pose[None])[0]
    moved = pose.copy()
    moved[0:2] += [1.0, -2.0]
    moved[3:7] = [np.cos(0.4), 0.0, 0.0, np.sin(0.4)]  # turned 0.8 rad about z
    assert np.allclose(pp.stance(moved[None])[0], a, atol=1e-6)
    assert pp.stance_gap(pp.stance(wide(pose, 0.3)[None])[0], a) > 0.1


def test_pick_keeps_one_segment_per_command_closest_to_the_guard_stance():
    pose = stand_pose()
    library = [
        segment("guard", pose, frames=40),
        segment("jab", wide(pose, 0.35), tag="_wide"),
        segment("jab", wide(pose, 0.05), tag="_near"),
        segment("step_forward", pose, step_m=0.1, tag="_lunge"),  # 3 m/s
        segment("step_forward", wide(pose, 0.1), step_m=0.01, tag="_step"),  # 0.3 m/s
    ]
    chosen = pp.pick(library)
    assert [s.source for s in chosen] == ["guard", "jab_near", "step_forward_step"]
    assert pp.root_speed(library[3]) > pp.MAX_ROOT_SPEED_M_S


def test_pick_chooses_the_guard_the_commands_stand_closest_to():
    pose = stand_pose()
    library = [
        segment("guard", wide(pose, 0.4), tag="_wide"),
        segment("guard", pose, tag="_narrow"),
        segment("jab", wide(pose, 0.02)),
        segment("cross", wide(pose, 0.04)),
    ]
    assert pp.pick(library)[0].source == "guard_narrow"


def test_punch_segments_start_with_the_throw_before_their_label():
    """Up to PUNCH_LEAD_S of guard frames before a punch's label belong to its segment (after
    the pick, which is made on the segments as labelled)."""
    from aip.motion.clip import MotionClip

    pose = stand_pose()
    clip = MotionClip("c", FPS, np.repeat(pose[None], 60, axis=0))
    clip.labels = np.array(["guard"] * 20 + ["punch_left"] * 10 + ["step_back"] * 15 + ["guard"] * 15, dtype="<U12")
    lead = round(pp.PUNCH_LEAD_S * FPS)
    assert lead >= 3  # the throw: several frames before the label's 0.1 s pad
    cut = {s.command: s for s in pp.segments(clip)}
    assert (cut["jab"].start, cut["jab"].stop) == (20, 30) and (cut["dodge"].start, cut["dodge"].stop) == (30, 45)
    thrown = pp.with_throw(cut["jab"], clip)
    assert (thrown.start, thrown.stop) == (20 - lead, 30) and np.array_equal(thrown.qpos, clip.qpos[20 - lead : 30])
    assert pp.with_throw(cut["step_back"], clip) is cut["step_back"], "only punches take the lead"
    # out of a step, the punch keeps its label's start but for the guard frames between them
    clip.labels[:18] = "step_forward"
    thrown = pp.with_throw(pp.segments(clip)[2], clip)
    assert (thrown.command, thrown.start, thrown.stop) == ("jab", 18, 30)


def test_check_clip_says_when_a_clip_is_not_what_its_command_says_by_the_labels():
    """A thrown punch is one under a punch command and a note under another; a guard under a
    punch command is a note; the guard under the guard is none (the library's own clips)."""
    from aip.clip_player import load_library

    clips = REPO / "demo_project" / "puppet" / "clips.txt"
    if not clips.exists():
        pytest.fail(f"{clips} missing: run `make puppet` first")
    by_command = {c.command: c for c in load_library(clips)}
    cross, guard = by_command["cross"], by_command["guard"]
    assert pp.check_clip("cross", cross.name, cross.frames, cross.fps) is None
    note = pp.check_clip("step_left", cross.name, cross.frames, cross.fps)
    assert note.startswith(f"step_left: clip {cross.name}: the right glove goes out at ") and "a punch by the labels' rule" in note
    assert pp.check_clip("guard", guard.name, guard.frames, guard.fps) is None
    note = pp.check_clip("jab", guard.name, guard.frames, guard.fps)
    assert note.startswith(f"jab: clip {guard.name}: the left glove's fastest outward speed is ") and "it is no attack" in note
