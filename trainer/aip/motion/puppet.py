"""The player's puppet clips: labelled segments of the single-actor set, written in the text
format the Godot runtime reads (see godot_plugin/src/core/puppet.h).

    python -m aip.motion puppet -o demo_project/puppet/clips.txt

Commands and the labels they are cut from (the data holds no hooks or slips, so those commands
reuse the closest moves and say so in the clip names):

    guard          guard            step_forward   step_forward    jab     punch_left
    step_back      step_back        step_left      step_left       cross   punch_right
    step_right     step_right       hook           punch_right from the side-punch clips
    dodge          step_back (short backward steps)

Of the segments at least MIN_SEGMENT_S long and no faster than MAX_ROOT_SPEED_M_S, the library
keeps one guard and one segment per command, those whose feet stand most alike under the pelvis
at their ends (`stance`): the clip player places a new clip by the pelvis, so a segment whose
feet stand elsewhere (the other foot forward, a wider stance) makes the blend slide the feet tens
of centimetres in 0.2 s, which a body on its own feet cannot follow (docs/decisions.md). The chosen
punch segments start up to PUNCH_LEAD_S before their label, with the throw. Of a command's
segments the closest is kept that the clip player's rendition from the guard (`played_note`: the
runtime's blend, at every phase of its physics steps) makes what the command says by the labels'
rule, the rule the bout figures count attacks by: a punch an attack of its glove, a step or dodge
none; where no segment of a command is, the closest is kept and `build` notes it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aip.motion.clip import MotionClip

ARENA = Path(__file__).resolve().parents[1] / "assets" / "arena.xml"

MIN_SEGMENT_S = {"guard": 0.8, "jab": 0.3, "cross": 0.3, "hook": 0.3, "dodge": 0.3}
DEFAULT_MIN_S = 0.4
MAX_SEGMENT_S = 2.0
MAX_ROOT_SPEED_M_S = 1.2  # faster segments are lunges and walks, not a boxer's steps
# A punch's label starts 0.1 s before its far-glove run, when the throw is half done; the chosen
# punch segment starts up to this much earlier, over guard frames (a punch thrown out of a step
# keeps its label's start: the step is not part of it), so the clip player throws it as the
# capture did. The picks are made on the segments as labelled (docs/decisions.md).
PUNCH_LEAD_S = 0.17
PUNCHES = {"jab", "cross", "hook"}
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


def with_throw(s: Segment, clip: MotionClip) -> Segment:
    """Punch segment s of clip, started up to PUNCH_LEAD_S earlier over the guard frames before
    it (not into a step it is thrown from); other segments as they are."""
    if s.command not in PUNCHES or clip.labels is None:
        return s
    first, lead_to = s.start, max(0, s.start - round(PUNCH_LEAD_S * clip.fps))
    while first > lead_to and clip.labels[first - 1] == "guard":
        first -= 1
    return Segment(s.command, s.source, first, s.stop, clip.qpos[first : s.stop], s.fps)


def stance(qpos: np.ndarray) -> np.ndarray:
    """(T, 2, 2): the feet's floor positions (right, left) relative to the root, in the root's
    heading frame, of poses qpos (T, 35), by MuJoCo kinematics on the arena's first boxer."""
    import mujoco

    from aip import names
    from aip.env import ArenaLayout

    model = mujoco.MjModel.from_xml_path(str(ARENA))
    fighter = ArenaLayout.from_model(model, names).fighters[0]
    feet = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, names.prefixed(names.FIGHTERS[0], b))
            for b in names.FOOT_BODIES]
    data = mujoco.MjData(model)
    base = model.key_qpos[0].copy() if model.nkey else model.qpos0.copy()
    out = np.zeros((len(qpos), 2, 2))
    for t, q in enumerate(qpos):
        data.qpos[:] = base
        data.qpos[fighter.qpos_idx] = q
        mujoco.mj_kinematics(model, data)
        w, x, y, z = q[3:7]
        h = np.arctan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z))
        c, s = np.cos(h), np.sin(h)
        for k, b in enumerate(feet):
            dx, dy = data.xpos[b][0:2] - q[0:2]
            out[t, k] = (c * dx + s * dy, -s * dx + c * dy)
    return out


def stance_gap(a: np.ndarray, b: np.ndarray) -> float:
    """How far the feet of stance a (2, 2) stand from those of b: the larger foot's distance."""
    return float(np.max(np.linalg.norm(a - b, axis=-1)))


def pick(all_segments: list[Segment], thrown=None) -> list[Segment]:
    """One guard and, per command, the segment whose ends stand closest to the guard's stance;
    with thrown (segment -> the segment as the library writes it), the closest of those the clip
    player plays as their command from that guard (`played_note`; none does: the closest). The
    guard is the one whose commands' closest segments stand closest to it in all (the sum of their
    gaps)."""
    ok = [s for s in all_segments
          if (s.stop - s.start) / s.fps >= MIN_SEGMENT_S.get(s.command, DEFAULT_MIN_S)
          and root_speed(s) <= MAX_ROOT_SPEED_M_S]
    guards = [s for s in ok if s.command == "guard"]
    if not guards:
        return []
    ends = {id(s): stance(s.qpos[[0, -1]]) for s in ok}
    commands = sorted({s.command for s in ok} - {"guard"})

    def by_gap(command: str, guard: Segment) -> list[tuple[float, Segment]]:
        ref = ends[id(guard)].mean(axis=0)
        gaps = [(max(stance_gap(ends[id(s)][0], ref), stance_gap(ends[id(s)][1], ref)), -(s.stop - s.start), i, s)
                for i, s in enumerate(ok) if s.command == command]
        return [(g[0], g[3]) for g in sorted(gaps)]

    guard = min(guards, key=lambda g: sum(by_gap(c, g)[0][0] for c in commands))
    chosen = [guard]
    for c in commands:
        candidates = [s for _, s in by_gap(c, guard)]
        plays = (s for s in candidates if thrown is None or played_note(thrown(guard), thrown(s)) is None)
        chosen.append(next(plays, candidates[0]))
    return chosen


def root_speed(s: Segment) -> float:
    """The segment's largest root speed along the floor (m/s)."""
    if len(s.qpos) < 2:
        return 0.0
    return float(np.max(np.linalg.norm(np.diff(s.qpos[:, 0:2], axis=0), axis=1)) * s.fps)


# the glove each punch command throws (labels.arms: 0 right, 1 left)
PUNCH_GLOVE = {"jab": 1, "cross": 0, "hook": 0}


# The runtime's clip player steps at the physics rate; the bout figures label poses at the
# policy rate, at whichever phase of those steps a policy step falls.
PLAY_HZ = 120.0
LABEL_HZ = 30.0
GUARD_LEAD_S = 1.0  # guard played before the command


def rendition(guard: Segment, s: Segment) -> tuple[list[np.ndarray], int]:
    """The clip player's poses (aip.clip_player, the runtime's rules) playing `guard`, then s's
    command at GUARD_LEAD_S to its end and on into the guard: one (T, nq) array at LABEL_HZ per
    phase of the PLAY_HZ steps, and the frame of the command in them."""
    from aip.clip_player import Clip, ClipPlayer

    player = ClipPlayer([Clip(guard.name, "guard", guard.fps, True, guard.qpos),
                         Clip(s.name, s.command, s.fps, False, s.qpos)], guard.qpos.shape[1])
    player.reset(guard.qpos[0])
    lead = round(GUARD_LEAD_S * PLAY_HZ)
    after = round((len(s.qpos) / s.fps + 2 * BLEND_BACK_S) * PLAY_HZ)
    poses = []
    for t in range(lead + after):
        if t == lead:
            player.command(s.command)
        player.step(1.0 / PLAY_HZ)
        poses.append(player.pose.copy())
    every = round(PLAY_HZ / LABEL_HZ)
    return [np.array(poses[p::every]) for p in range(every)], lead // every


BLEND_BACK_S = 0.6  # time after the segment for the glove to return (the labels' PUNCH_RETURN_S)


def played_note(guard: Segment, s: Segment) -> str | None:
    """A line when the clip player's rendition of s from guard (`rendition`) is not s's command
    at some phase by the labels' rule: a punch must start an attack of its glove after the
    command, any other move none; None when it is at every phase."""
    if s.command == "guard":
        return None
    from aip.motion import exchange
    from aip.motion.labels import label_clip

    want = ("punch_right", "punch_left")[PUNCH_GLOVE[s.command]] if s.command in PUNCH_GLOVE else None
    phases, at = rendition(guard, s)
    for p, poses in enumerate(phases):
        labels = label_clip(MotionClip(s.name, LABEL_HZ, poses))
        onsets = [str(labels[o]) for o in exchange.attack_onsets(labels) if o >= at - 1]
        if want is not None and want not in onsets:
            return f"{s.command}: clip {s.name}: played from guard {guard.name}, no {want} starts (phase {p} of {len(phases)})"
        if want is None and onsets:
            return f"{s.command}: clip {s.name}: played from guard {guard.name}, a {onsets[0]} starts (phase {p} of {len(phases)})"
    return None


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


def build(path: Path, cache_dir: Path | None = None, played: bool = False) -> str:
    """Write the library to path; played: pick among the segments the clip player plays as their
    command (`pick` with thrown). Returns the summary and a note per clip that does not play so."""
    from aip.motion.dataset import load_single_set

    all_segments, clips = [], {}
    for clip, _weight in load_single_set(cache_dir):
        all_segments += segments(clip)
        clips[clip.name] = clip
    thrown = {id(s): with_throw(s, clips[s.source]) for s in all_segments}
    chosen = pick(all_segments, (lambda s: thrown[id(s)]) if played else None)
    if not chosen:
        raise ValueError("no labelled segments in the single-actor set (run `make data` first)")
    final = [thrown[id(s)] for s in chosen]
    summary = write_library(final, path)
    notes = [n for s in final if (n := played_note(final[0], s))]
    return summary + "".join(f"\n[puppet] note: {n}" for n in notes)
