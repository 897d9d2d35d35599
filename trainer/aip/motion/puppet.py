"""The player's puppet clips: labelled segments of the single-actor set, written in the text
format the Godot runtime reads (see godot_plugin/src/core/puppet.h).

    python -m aip.motion puppet -o demo_project/puppet/clips.txt

Commands and the labels they are cut from (the data holds no hooks or slips, so those commands
reuse the closest moves and say so in the clip names):

    guard          guard            step_forward   step_forward    jab     punch_left
    step_back      step_back        step_left      step_left       cross   punch_right
    step_right     step_right       hook           punch_right from the side-punch clips
    dodge          step_back (short backward steps)

Only segments at least MIN_SEGMENT_S long are kept, at most PER_COMMAND per command.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aip.motion.clip import MotionClip

MIN_SEGMENT_S = {"guard": 0.8, "jab": 0.3, "cross": 0.3, "hook": 0.3, "dodge": 0.3}
DEFAULT_MIN_S = 0.4
MAX_SEGMENT_S = 2.0
PER_COMMAND = 4
COMMAND_OF_LABEL = {
    "guard": "guard",
    "step_forward": "step_forward",
    "step_back": "step_back",
    "step_left": "step_left",
    "step_right": "step_right",
    "punch_left": "jab",
    "punch_right": "cross",
}
LOOPING = {"guard"}


@dataclass
class Segment:
    command: str
    source: str
    start: int
    stop: int  # exclusive
    qpos: np.ndarray
    fps: float

    @property
    def name(self) -> str:
        return f"{self.source}_{self.start}"


def segments(clip: MotionClip) -> list[Segment]:
    """Runs of one label in a clip, as commands."""
    if clip.labels is None:
        return []
    out = []
    labels = list(clip.labels)
    start = 0
    for i in range(1, len(labels) + 1):
        if i == len(labels) or labels[i] != labels[start]:
            command = COMMAND_OF_LABEL.get(labels[start])
            if command:
                stop = min(i, start + int(MAX_SEGMENT_S * clip.fps))
                out.append(Segment(command, clip.name, start, stop, clip.qpos[start:stop], clip.fps))
            start = i
    # The side-punch clips give the hook; short backward steps give the dodge.
    extra = []
    for s in out:
        if s.command == "cross" and "left" in clip.name:
            extra.append(Segment("hook", s.source, s.start, s.stop, s.qpos, s.fps))
        if s.command == "step_back" and (s.stop - s.start) / s.fps <= 1.0:
            extra.append(Segment("dodge", s.source, s.start, s.stop, s.qpos, s.fps))
    return out + extra


def pick(all_segments: list[Segment]) -> list[Segment]:
    """The longest few segments per command (long enough to read as the move)."""
    chosen = []
    for command in sorted({s.command for s in all_segments}):
        ok = [s for s in all_segments if s.command == command
              and (s.stop - s.start) / s.fps >= MIN_SEGMENT_S.get(command, DEFAULT_MIN_S)]
        ok.sort(key=lambda s: s.stop - s.start, reverse=True)
        chosen += ok[:PER_COMMAND]
    return chosen


def write_library(chosen: list[Segment], path: Path) -> str:
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = ["aip-puppet-clips 1"]
    for s in chosen:
        lines.append(f"clip {s.name} {s.command} {s.fps:g} {s.qpos.shape[0]} {s.qpos.shape[1]} {int(s.command in LOOPING)}")
        lines += [" ".join(f"{v:.6g}" for v in row) for row in s.qpos]
    path.write_text("\n".join(lines) + "\n")
    counts = {}
    for s in chosen:
        counts[s.command] = counts.get(s.command, 0) + 1
    return ", ".join(f"{c}: {n}" for c, n in sorted(counts.items()))


def build(path: Path, cache_dir: Path | None = None) -> str:
    from aip.motion.dataset import load_single_set

    all_segments = []
    for clip, _weight in load_single_set(cache_dir):
        all_segments += segments(clip)
    chosen = pick(all_segments)
    if not chosen:
        raise ValueError("no labelled segments in the single-actor set (run `make data` first)")
    return write_library(chosen, path)
