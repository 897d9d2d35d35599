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
punch segments then start up to PUNCH_LEAD_S before their label, with the throw. `build` notes
every chosen clip that is not what its command says by the labels' punch rule (`check_clip`).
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


def pick(all_segments: list[Segment]) -> list[Segment]:
    """One guard and, per command, the one segment whose ends stand closest to the guard's stance;
    the guard is the one whose commands stand closest to it in all (the sum of their gaps)."""
    ok = [s for s in all_segments
          if (s.stop - s.start) / s.fps >= MIN_SEGMENT_S.get(s.command, DEFAULT_MIN_S)
          and root_speed(s) <= MAX_ROOT_SPEED_M_S]
    guards = [s for s in ok if s.command == "guard"]
    if not guards:
        return []
    ends = {id(s): stance(s.qpos[[0, -1]]) for s in ok}
    commands = sorted({s.command for s in ok} - {"guard"})

    def closest(command: str, ref: np.ndarray) -> tuple[float, Segment]:
        gaps = [(max(stance_gap(ends[id(s)][0], ref), stance_gap(ends[id(s)][1], ref)), -(s.stop - s.start), i, s)
                for i, s in enumerate(ok) if s.command == command]
        best = min(gaps)
        return best[0], best[3]

    def library(guard: Segment) -> tuple[float, list[Segment]]:
        ref = ends[id(guard)].mean(axis=0)
        picks = [closest(c, ref) for c in commands]
        return sum(g for g, _ in picks), [guard] + [s for _, s in picks]

    return min((library(g) for g in guards), key=lambda x: x[0])[1]


def root_speed(s: Segment) -> float:
    """The segment's largest root speed along the floor (m/s)."""
    if len(s.qpos) < 2:
        return 0.0
    return float(np.max(np.linalg.norm(np.diff(s.qpos[:, 0:2], axis=0), axis=1)) * s.fps)


# the glove each punch command throws (labels.arms: 0 right, 1 left)
PUNCH_GLOVE = {"jab": 1, "cross": 0, "hook": 0}


def check_clip(command: str, name: str, qpos: np.ndarray, fps: float) -> str | None:
    """A line when a clip does not do what its command says by the labels' punch rule
    (aip.motion.labels): a punch whose glove never goes out fast enough to count as thrown, or
    another move with a glove that does (played into the guard, the arm returns and the rule sees a
    punch). None when it agrees."""
    from aip.motion import labels as lb

    reach = np.linalg.norm(lb.arms(np.asarray(qpos, dtype=np.float64)), axis=-1)  # (T, 2)
    extension = reach / lb.ARM_REACH_M
    speed = np.gradient(reach, 1.0 / fps, axis=0) if len(reach) > 1 else np.zeros_like(reach)
    out = np.where(extension > lb.PUNCH_EXTENSION, speed, 0.0).max(0)  # fastest outward at reach
    side = ("right", "left")
    if command in PUNCH_GLOVE:
        k = PUNCH_GLOVE[command]
        if out[k] <= lb.PUNCH_SPEED_M_S:
            fastest = speed[:, k].max()
            how = " (it only comes back: the clip starts at the punch's reach)" if fastest <= 0 else ""
            return (f"{command}: clip {name}: the {side[k]} glove's fastest outward speed is {fastest:.1f} m/s{how}, "
                    f"under the labels' {lb.PUNCH_SPEED_M_S:g} m/s for a thrown punch: played, it is no attack")
        return None
    k = int(np.argmax(out))
    if out[k] > lb.PUNCH_SPEED_M_S:
        return (f"{command}: clip {name}: the {side[k]} glove goes out at {out[k]:.1f} m/s to {extension[:, k].max():.2f} "
                "of its reach: played into the guard, it is a punch by the labels' rule")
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


def build(path: Path, cache_dir: Path | None = None) -> str:
    from aip.motion.dataset import load_single_set

    all_segments, clips = [], {}
    for clip, _weight in load_single_set(cache_dir):
        all_segments += segments(clip)
        clips[clip.name] = clip
    chosen = pick(all_segments)
    if not chosen:
        raise ValueError("no labelled segments in the single-actor set (run `make data` first)")
    final = [with_throw(s, clips[s.source]) for s in chosen]
    summary = write_library(final, path)
    notes = [n for s in final if (n := check_clip(s.command, s.name, s.qpos, s.fps))]
    return summary + "".join(f"\n[puppet] note: {n}" for n in notes)
