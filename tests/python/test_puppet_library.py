"""The puppet library's pick: one guard and one segment per command, the segments standing most
alike under the pelvis and played by the clip player as their command; lunges faster than a
boxer's step are left out."""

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


def test_pick_passes_over_a_segment_the_clip_player_does_not_play_as_its_command(monkeypatch):
    """The closest jab is skipped when its rendition from the guard is no jab; a command none of
    whose segments plays as it keeps its closest; the guard is still chosen by the stance alone."""
    pose = stand_pose()
    library = [
        segment("guard", pose, frames=40),
        segment("jab", wide(pose, 0.05), tag="_retracts"),
        segment("jab", wide(pose, 0.2), tag="_thrown"),
        segment("hook", wide(pose, 0.05), tag="_only"),
    ]
    wrong = {"jab_retracts", "hook_only"}
    seen = []

    def played_note(guard, s):
        seen.append((guard.source, s.source))
        return "no attack" if s.source in wrong else None

    monkeypatch.setattr(pp, "played_note", played_note)
    chosen = pp.pick(library, lambda s: s)
    assert [s.source for s in chosen] == ["guard", "hook_only", "jab_thrown"]
    assert ("guard", "jab_retracts") in seen and all(g == "guard" for g, _ in seen)
    seen.clear()
    assert [s.source for s in pp.pick(library)] == ["guard", "hook_only", "jab_retracts"] and not seen


def test_played_note_says_when_the_clip_player_does_not_play_a_clip_as_its_command():
    """The library's cross played from its guard starts a right punch at every phase, its guard
    under the jab command none, the cross under a step command a right punch; notes name the clip
    and what was seen."""
    from aip.clip_player import load_library

    clips = REPO / "demo_project" / "puppet" / "clips.txt"
    if not clips.exists():
        pytest.fail(f"{clips} missing: run `make puppet` first")
    by_command = {c.command: c for c in load_library(clips)}

    def seg(command, c, frames=None):
        q = c.frames if frames is None else frames
        return pp.Segment(command, c.name, 0, len(q), q, c.fps)

    guard, cross = (seg(c, by_command[c]) for c in ("guard", "cross"))
    assert pp.played_note(guard, cross) is None
    note = pp.played_note(guard, seg("jab", by_command["guard"]))
    assert note.startswith(f"jab: clip {guard.name}: played from guard {guard.name}, no punch_left starts")
    note = pp.played_note(guard, seg("step_left", by_command["cross"]))
    assert note.startswith(f"step_left: clip {cross.name}: played from guard {guard.name}, a punch_right starts")
    assert pp.played_note(guard, guard) is None
    phases, at = pp.rendition(guard, cross)
    assert len(phases) == round(pp.PLAY_HZ / pp.LABEL_HZ) and at == round(pp.GUARD_LEAD_S * pp.LABEL_HZ)
