"""Reference clips a tracker must not follow are refused where they are loaded, naming the file,
line, clip and frame (docs/rules.md "Reference clips"): the trainer's check (aip.tracker.reference)
on the same cases and with the same messages as the runtime's (core check_reference_clips,
godot_plugin/tests/test_arena.cpp RefusesAReferenceClipOutOfRangeOrJumpingNamingLineAndFrame)."""

from pathlib import Path

import numpy as np
import pytest

from aip import bout_figures as bf
from aip.clip_player import load_library
from aip.tracked_drive import DEFAULT_CLIPS
from aip.tracker.reference import ReferenceError, check_library, hinge_ranges

HINGES = np.array([[-1.0, 1.0], [-1.0, 1.0]])  # abdomen_z, abdomen_y (the first two of names.JOINTS)


def reference_library(tmp_path: Path, root_x: float, hinge: float) -> Path:
    """One clip of 9 qpos values (2 hinges); frame 1 moves the root to x and the first hinge."""
    path = tmp_path / "ref.txt"
    path.write_text("aip-puppet-clips 1\nclip a jab 30 3 9 0\n0 0 1 1 0 0 0 0.2 0\n"
                    f"{root_x:f} 0 1 1 0 0 0 {hinge:f} 0\n{root_x:f} 0 1 1 0 0 0 0.2 0\n")
    return path


def refusal(tmp_path: Path, root_x: float, hinge: float, hinges=HINGES) -> str | None:
    path = reference_library(tmp_path, root_x, hinge)
    try:
        check_library("ref.txt", load_library(path), hinges)
    except ReferenceError as e:
        return str(e)
    return None


def test_refuses_a_hinge_out_of_range_or_a_root_jump_naming_line_and_frame(tmp_path):
    assert refusal(tmp_path, 0.49, 1.049) is None  # within the jump and the range's tolerance
    assert refusal(tmp_path, 0.0, 1.051) == ("ref.txt:4: clip 'a' frame 1: hinge abdomen_z = 1.051 rad is outside its "
                                             "range [-1.000, 1.000] (tolerance 0.050)")
    assert refusal(tmp_path, 0.0, -1.2) == ("ref.txt:4: clip 'a' frame 1: hinge abdomen_z = -1.200 rad is outside its "
                                            "range [-1.000, 1.000] (tolerance 0.050)")
    assert refusal(tmp_path, 0.51, 0.2) == ("ref.txt:4: clip 'a' frame 1: the root jumps 0.510 m from the frame "
                                            "before (at most 0.500 m)")
    # a clip of another size is not played on this fighter, so not checked
    assert refusal(tmp_path, 3.0, 9.0, HINGES[:1]) is None


def test_the_shipped_library_passes_and_a_bad_one_stops_the_tracked_drive(tmp_path):
    env = bf.make_env(1, 1.0)
    ranges = hinge_ranges(env.model, env.layout.fighters[0].qvel_idx)
    assert ranges.shape == (28, 2) and np.isfinite(ranges).all()
    check_library(DEFAULT_CLIPS, load_library(DEFAULT_CLIPS), ranges)  # the demo's clips are fine
    # the library with one hinge pushed out of its range in one frame, as the trainer loads it
    lines = DEFAULT_CLIPS.read_text().splitlines()
    k = next(i for i, line in enumerate(lines) if line.startswith("clip ")) + 3  # the third frame of the first clip
    row = lines[k].split()
    row[7 + 5] = f"{ranges[5, 1] + 0.3:.6f}"
    lines[k] = " ".join(row)
    bad = tmp_path / "clips.txt"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(ReferenceError, match=rf"{bad}:{k + 1}: clip '.*' frame 2: hinge .* is outside its range"):
        bf.make_env(1, 1.0, more=['env.fighter_drive="commanded"', f'env.fighter_clips="{bad}"'])
