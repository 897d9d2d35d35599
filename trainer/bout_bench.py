"""Bout figures of the shipped models from the demo's start (aip.bout_figures), for `make bench`.

    python trainer/bout_bench.py [--bouts 32] [--seconds 60] [--policies demo_project/policies]
                                 [--tracker trainer/weights/tracker/policy.pt]

Prints `name: value` lines: the data's figures (the interaction set), the watch pair's (red.onnx
against blue.onnx) with the standing baseline for the style figure, and the spar AI's
(policies/spar/red.onnx, else red.onnx, no balance help) against the tracked player's boxer
driven by each player (the demo's script, a random player, a pressing player). Without a tracker
the spar figures are skipped, saying so.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from aip import bout_figures as bf
from aip import features as feat
from aip import names
from aip.config import load_config
from aip.demo_data import Kinematics
from aip.env import ArenaLayout, load_arena

REPO = Path(__file__).resolve().parents[1]
PLAYERS = ("script", "random", "pressing")


def single_self_features(hz: float) -> np.ndarray:
    from aip.motion import dataset

    cfg = load_config(None)
    model, _ = load_arena(cfg)
    kin = Kinematics(model, ArenaLayout.from_model(model, names))
    spec = ArenaLayout.from_model(model, names).spec
    out = []
    for clip, _ in dataset.load_single_set():
        c = clip.resample(hz) if abs(clip.fps - hz) > 1e-9 else clip
        raw = kin.raw(c.qpos[:, None], c.qvel()[:, None])
        out.append(feat.self_features(spec, feat.RawState(*(t[:, 0] for t in raw))).numpy())
    return np.concatenate(out)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bouts", type=int, default=32)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--policies", type=Path, default=REPO / "demo_project" / "policies")
    ap.add_argument("--tracker", type=Path, default=REPO / "trainer" / "weights" / "tracker" / "policy.pt")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    from aip.motion import dataset

    data = bf.data_figures(dataset.load_pair_set(), None)
    data_self = single_self_features(30.0)
    print(f"data_distance_median_m: {data['distance_median_m']:.2f}")
    print(f"data_attack_rate_per_min: {data['attack_rate_per_min']:.1f}")
    print(f"data_response_frac: {data['response_frac']:.2f}")

    # --- watch mode ---------------------------------------------------------------------------
    env = bf.make_env(args.bouts, args.seconds)
    red, blue = (bf.OnnxFighter(args.policies / f"{n}.onnx") for n in names.FIGHTERS)
    w = bf.figures(bf.run_bouts(env, {0: red, 1: blue}, args.seed), data_self)
    stand = bf.figures(bf.run_bouts(env, {0: bf.Standing(env), 1: bf.Standing(env)}, args.seed), data_self)
    case = f"({w['bouts']} bouts, {w['seconds'] / w['bouts']:.1f} s each on average)"
    print(f"watch_both_standing_frac: {w['both_standing_frac']:.2f} {case}")
    print(f"watch_distance_median_m: {w['distance_median_m']:.2f}")
    print(f"watch_attack_rate_over_data: {w['attack_rate_per_min'] / data['attack_rate_per_min']:.2f} "
          f"({w['attack_rate_per_min']:.1f} onsets per fighter-minute)")
    print(f"watch_response_frac: {w['response_frac']:.2f} ({w['attacks_within_reach']} attacks within reach)")
    print(f"watch_contacts_per_min: {w['contacts_per_min']:.1f}")
    print(f"watch_style_over_standing: {w['style_frechet'] / stand['style_frechet']:.2f} "
          f"(Frechet {w['style_frechet']:.0f}, standing {stand['style_frechet']:.0f})")

    # --- spar mode: the spar AI against the tracked player ---------------------------------------
    spar_red = args.policies / "spar" / "red.onnx"
    spar_red = spar_red if spar_red.exists() else args.policies / "red.onnx"
    if not args.tracker.is_file():
        print(f"spar_ai figures skipped: no tracker at {args.tracker} (make ship-tracker)")
    else:
        ai = bf.OnnxFighter(spar_red)
        per = {}
        for player in PLAYERS:
            env = bf.make_env(args.bouts, args.seconds, player, args.tracker)
            per[player] = bf.figures(bf.run_bouts(env, {0: ai}, args.seed), None, fighters=(0,))
        kd = {p: per[p]["knockdowns_unhit_per_min"] for p in PLAYERS}
        print("spar_ai_knockdowns_unhit_per_min: " + f"{max(kd.values()):.2f} (worst of: "
              + ", ".join(f"{p} {v:.2f}" for p, v in kd.items()) + f"; {spar_red.relative_to(REPO)}, no help)")
        rate = np.mean([per[p]["attack_rate_per_min"] for p in PLAYERS])
        print(f"spar_ai_attack_rate_over_data: {rate / data['attack_rate_per_min']:.2f} ({rate:.1f} onsets per minute)")
        within = sum(per[p]["attacks_within_reach"] for p in PLAYERS)
        met = [per[p]["response_frac"] * per[p]["attacks_within_reach"] for p in PLAYERS if per[p]["attacks_within_reach"]]
        frac = sum(met) / within if within else float("nan")
        print(f"spar_ai_response_frac: {frac:.2f} ({within} player attacks within reach)")
    print(f"bout_bench_seconds: {time.perf_counter() - t0:.0f}")


if __name__ == "__main__":
    main()
