"""Exchanges: an attack at reach and the other boxer's answer to it. One definition for the data
(composed exchange pairs, the quality report's `data_response_frac`) and for the evaluation of
policies (`watch_response_frac`, on labels of simulated motion).

- an **attack onset** is the first frame of a punch label (`punch_left`, `punch_right`);
- it is **within reach** when the root distance at that frame is at most `ATTACK_REACH_M`;
- the opponent **meets** it when, within `RESPONSE_WINDOW_S` from the onset, it steps back or
  to the side (a dodge is a short step back in our clips), or it keeps its guard: no punch and
  no step forward in the whole window.

`compose_exchanges` builds pairs around every attack of the single-actor set: the attacker's
window from `lead_s` before the onset to `tail_s` after it, against a defender window that meets
it, placed so that the mean root distance is `distance_m`, close enough for the punch to land on a
boxer that did nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aip.motion.clip import MotionClip, PairClip

PUNCHES = ("punch_left", "punch_right")
MOVES_AWAY = ("step_back", "step_left", "step_right")
ATTACK_REACH_M = 1.15
RESPONSE_WINDOW_S = 0.5


def attack_onsets(labels: np.ndarray) -> np.ndarray:
    """Frames where a punch label starts."""
    punch = np.isin(np.asarray(labels).astype(str), PUNCHES)
    return np.flatnonzero(punch & ~np.r_[False, punch[:-1]])


def meets(defender: np.ndarray, onset: int, fps: float) -> str:
    """How the defender meets an attack starting at `onset`: 'moves' (steps back or aside),
    'guard' (keeps its guard), or '' (it does not: punches back or steps in)."""
    end = min(len(defender), onset + max(1, round(RESPONSE_WINDOW_S * fps)))
    window = np.asarray(defender[onset:end]).astype(str)
    if np.isin(window, MOVES_AWAY).any():
        return "moves"
    if not np.isin(window, (*PUNCHES, "step_forward")).any():
        return "guard"
    return ""


@dataclass(frozen=True)
class Exchange:
    attacker: int  # 0 red, 1 blue
    onset: int
    distance_m: float
    within_reach: bool
    met: str


def exchanges(labels: tuple[np.ndarray, np.ndarray], distance: np.ndarray, fps: float) -> list[Exchange]:
    """Every attack onset of either fighter, with its distance and how it was met."""
    out = []
    for a in (0, 1):
        for t in attack_onsets(labels[a]):
            d = float(distance[t])
            out.append(Exchange(a, int(t), d, d <= ATTACK_REACH_M, meets(labels[1 - a], int(t), fps)))
    return out


def response_stats(found: list[Exchange]) -> dict:
    """Counts and the response fraction over attacks within reach."""
    reach = [e for e in found if e.within_reach]
    met = [e for e in reach if e.met]
    return {
        "attacks": len(found),
        "within_reach": len(reach),
        "met": len(met),
        "met_by_moving": sum(e.met == "moves" for e in reach),
        "response_frac": len(met) / len(reach) if reach else float("nan"),
    }


def pair_exchanges(pair: PairClip) -> list[Exchange]:
    from aip.motion.quality import facing_errors

    dist, _ = facing_errors(pair)
    labels = tuple(a.labels if a.labels is not None else np.full(a.num_frames, "guard") for a in pair.actors)
    return exchanges(labels, dist, pair.fps)


# ---------------------------------------------------------------------------------------------
# Composition
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ExchangeConfig:
    lead_s: float = 0.8
    """attacker window before the attack's onset"""
    tail_s: float = 1.2
    """attacker window after the onset"""
    distance_m: float = 1.0
    """mean root distance of an exchange pair (a punch from here lands on a boxer that stays)"""
    distance_min_m: float = 0.7
    distance_max_m: float = 1.8
    facing_max_deg: float = 60.0
    step_s: float = 0.1
    """spacing of the defender window starts tried"""
    per_attack: int = 1
    """pairs kept per attack (the best-placed defenders)"""


def compose_exchanges(clips: list[MotionClip], config: ExchangeConfig = ExchangeConfig()) -> list[PairClip]:
    """One pair per attack onset of every clip (as red): the best defender window that meets it
    (moving away first, else guard), placed by aip.motion.compose's rigid placement."""
    from aip.motion import compose

    if not clips:
        return []
    fps = clips[0].fps
    band = compose.ComposeConfig(distance_m=config.distance_m, distance_min_m=config.distance_min_m,
                                 distance_max_m=config.distance_max_m, facing_max_deg=config.facing_max_deg)  # fmt: skip
    partners = clips + [c.mirrored() for c in clips]
    lead, tail = round(config.lead_s * fps), round(config.tail_s * fps)
    pairs = []
    for red_src in clips:
        if red_src.labels is None:
            continue
        for onset in attack_onsets(red_src.labels):
            if onset - lead < 0 or onset + tail > red_src.num_frames:
                continue
            red_win = red_src.slice(float((onset - lead) / fps), float((onset + tail) / fps))
            n = red_win.num_frames
            red, _ = compose._canonical(red_win)
            best = []
            for partner in partners:
                if partner.labels is None or partner.name.removesuffix("_mirror") == red_src.name:
                    continue  # never against yourself
                for start in range(0, partner.num_frames - n + 1, max(1, round(config.step_s * fps))):
                    how = meets(partner.labels[start : start + n], lead, fps)
                    if not how:
                        continue
                    blue_win = partner.slice(start / fps, (start + n - 1) / fps)  # both ends inclusive
                    if blue_win.num_frames != n:
                        continue
                    placed = compose._try_pair(red, blue_win, band)
                    if placed is None:
                        continue
                    score = (2.0 if how == "moves" else 1.0) + compose.timing_score(red, placed[0])
                    best.append((score, how, placed, partner, start))
            best.sort(key=lambda b: -b[0])
            for k, (_score, how, (blue, yaw, shift), partner, start) in enumerate(best[: config.per_attack]):
                meta = {
                    "composed": True,
                    "captured": False,
                    "method": "aip.motion.exchange: an attack and an answer to it, rigidly placed",
                    "exchange": {"attacker": "red", "onset_s": round(lead / fps, 3), "met": how},
                    "red": {"clip": red_src.name, "onset_frame": int(onset)},
                    "blue": {"clip": partner.name, "window_start_s": round(start / fps, 3),
                             "yaw_rad": round(float(yaw), 4), "shift_m": round(float(shift), 3)},
                    "licence": sorted({red_src.meta.get("licence", "?"), partner.meta.get("licence", "?")}),
                    "attribution": sorted({a for a in (red_src.meta.get("attribution"), partner.meta.get("attribution")) if a}),
                }  # fmt: skip
                for actor in (red, blue):
                    actor.meta["composed"] = True
                name = f"exchange_{red_src.name}_{onset}_{k}"
                pairs.append(PairClip(name, fps, (red, blue), meta))
                # the same exchange with the roles swapped, so that both fighters' interaction
                # discriminators see attacks and answers
                swapped = dict(meta, exchange=dict(meta["exchange"], attacker="blue"), red=meta["blue"], blue=meta["red"])
                pairs.append(PairClip(name + "_swapped", fps, (blue, red), swapped))
    return pairs
