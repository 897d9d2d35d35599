"""Bout figures of the shipped models from the demo's start (aip.bout_figures), for `make bench`.

    python trainer/bout_bench.py [--bouts 32] [--seconds 60] [--policies demo_project/policies]
                                 [--tracker trainer/weights/tracker/policy.pt]
                                 [--commanders DIR|policy] [--spar-commander ONNX|policy] [--watch-only]

Prints `name: value` lines: the data's figures (the interaction set), the demo's watch pair's
(the commanded pair of --commanders DIR, default the shipped demo_project/policies/commanded where
it exists: DIR/red_commander.onnx against DIR/blue_commander.onnx as commanded fighters on the
tracker and clip library their metadata names; with --commanders policy or none shipped, red.onnx
against blue.onnx) with the standing
baseline for the style figure, and the spar AI's against the tracked player's boxer driven by
each player (the demo's script, a random player, a pressing player), no balance help. The spar
AI is the demo's: the commander of --spar-commander ONNX (default policies/commanded/
red_commander.onnx where it exists), the player's boxer on the commander's own tracker and clip
library; or, with --spar-commander policy or no commander shipped, the spar policy
(policies/spar/red.onnx, else red.onnx) against the player's boxer on --tracker, whose figures
are skipped without it, saying so; --watch-only skips them, --spar-only the watch figures.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch

from aip import bout_figures as bf
from aip import names

REPO = Path(__file__).resolve().parents[1]
def sample_seeds(args) -> tuple:
    """Per fighter the seed of its commander's draws (None: argmax)."""
    s = args.sample_commanders
    return (None, None) if s is None else (s, s + 1)


def shown(path: Path) -> str:
    """path relative to the repository where inside it."""
    path = path.resolve()
    return str(path.relative_to(REPO)) if path.is_relative_to(REPO) else str(path)


def commanded_choice(word: str | None, default: Path, shipped_file: Path) -> Path | None:
    """An option naming commanded models: 'policy' (None: the PD-target models), a path, or
    nothing (default where shipped_file exists, else None)."""
    if word == "policy":
        return None
    if word is not None:
        return Path(word)
    return default if shipped_file.is_file() else None


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bouts", type=int, default=32)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--policies", type=Path, default=REPO / "demo_project" / "policies")
    ap.add_argument("--tracker", type=Path, default=REPO / "trainer" / "weights" / "tracker" / "policy.pt")
    ap.add_argument("--commanders", default=None, metavar="DIR|policy",
                    help="the watch pair: the commanded pair DIR/red_commander.onnx, DIR/blue_commander.onnx (default: "
                         "the demo's, policies/commanded, where it exists), or 'policy': red.onnx against blue.onnx")
    ap.add_argument("--spar-commander", default=None, metavar="ONNX|policy",
                    help="the spar AI is this commander (default: the demo's, policies/commanded/red_commander.onnx "
                         "if it exists), or 'policy': the spar policy")
    ap.add_argument("--sample-commanders", type=int, default=None, metavar="SEED",
                    help="commanders draw their actions from the softmax (seeded) instead of the argmax")
    ap.add_argument("--watch-only", action="store_true", help="skip the spar AI's figures")
    ap.add_argument("--spar-only", action="store_true", help="skip the watch pair's figures")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    from aip.motion import dataset

    shipped = args.policies / "commanded"  # the demo's watch pair and spar AI
    args.commanders = commanded_choice(args.commanders, shipped, shipped / "red_commander.onnx")
    if args.commanders is not None:  # refuse a wrong pair before the data's figures
        commanders = [bf.OnnxCommander(args.commanders / f"{n}_commander.onnx", seed)
                      for n, seed in zip(names.FIGHTERS, sample_seeds(args))]
        pair_env = bf.commanded_env(commanders, args.bouts, args.seconds)
        pair = dict(enumerate(commanders))
        how = "argmax" if args.sample_commanders is None else f"drawn from the softmax, seed {args.sample_commanders}"
        which = (f"{args.commanders / 'red_commander.onnx'} against blue_commander.onnx, commanded "
                 f"({how} every {commanders[0].decision_steps} policy steps"
                 f"{' while its guard plays' if commanders[0].commit_moves else ''}, tracker {pair_env.cfg.env.fighter_tracker})")
    data = bf.data_figures(dataset.load_pair_set(), None)
    data_self = bf.data_self_features(30.0)
    print(f"data_distance_median_m: {data['distance_median_m']:.2f}")
    print(f"data_attack_rate_per_min: {data['attack_rate_per_min']:.1f}")
    print(f"data_response_frac: {data['response_frac']:.2f}")

    # --- watch mode ---------------------------------------------------------------------------
    if not args.spar_only:
        env = bf.make_env(args.bouts, args.seconds)
        if args.commanders is None:
            pair_env = env
            pair = {f: bf.OnnxFighter(args.policies / f"{n}.onnx") for f, n in enumerate(names.FIGHTERS)}
            which = f"{args.policies / 'red.onnx'} against blue.onnx (ctrl out)"
        print(f"watch_pair: {which}")
        w = bf.figures(bf.run_bouts(pair_env, pair, args.seed), data_self)
        # the same standing baseline for either pair (PD targets held), so the style figures compare
        stand = bf.figures(bf.run_bouts(env, {0: bf.Standing(env), 1: bf.Standing(env)}, args.seed), data_self)
        for line in bf.watch_lines(w, stand, data):
            print(line)
    if args.watch_only:
        print(f"bout_bench_seconds: {time.perf_counter() - t0:.0f}")
        return

    # --- spar mode: the spar AI against the tracked player ---------------------------------------
    spar_red = args.policies / "spar" / "red.onnx"
    spar_red = spar_red if spar_red.exists() else args.policies / "red.onnx"
    default = args.policies / "commanded" / "red_commander.onnx"  # the demo's spar AI
    spar_commander = commanded_choice(args.spar_commander, default, default)
    if spar_commander is not None:
        ai = bf.OnnxCommander(spar_commander, sample_seeds(args)[0])
        spar_red = spar_commander
        make = lambda player: bf.commanded_env([ai], args.bouts, args.seconds, player)  # noqa: E731
    else:
        ai = bf.OnnxFighter(spar_red) if args.tracker.is_file() else None
        make = lambda player: bf.make_env(args.bouts, args.seconds, player, args.tracker)  # noqa: E731
    if ai is None:
        print(f"spar_ai figures skipped: no tracker at {args.tracker} (make ship-tracker)")
    else:
        for line in bf.spar_lines(bf.spar_figures(ai, make, args.seed), data, shown(spar_red)):
            print(line)
    print(f"bout_bench_seconds: {time.perf_counter() - t0:.0f}")


if __name__ == "__main__":
    import sys

    from aip import cli

    sys.exit(cli.run(main))  # a mistake in the input: one line, exit 2 (--debug: the traceback)
