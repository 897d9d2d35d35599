#!/usr/bin/env python3
"""The demo's bout figures as it runs in headless Godot, by the bench's rules (`aip.bout_figures`),
beside trainer/bout_bench.py's: does the game show what the bench measures?

    python tools/godot_bouts.py [--mode spar|watch] [--seconds 180] [-- demo options]

Spar mode (the default) runs the demo's default spar AI against the player's boxer under the
demo's autoplay script (`--autoplay`, the bench's `script` player); watch mode the watch pair.
godot_plugin/bench/godot_bouts.gd records the arena's qpos every policy step and its falls, hits
and resets; each bout runs from a reset to the first fall or the end of the round's fight, as the
bench's bouts end at the first fall. Prints `godot_spar_ai_*` (red: knockdowns not within 1 s of
a hit taken, attack rate over the data's, response to the player's attacks within reach) or
`godot_watch_*` (both boxers), the bench's lines (`aip.bout_figures.spar_lines`, `watch_lines`). Long bouts give the figures
the bench's noise: 180 s is about three of the bench's 32 bouts of 60 s.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "python"))  # the headless Godot runner of the tests
sys.path.insert(0, str(REPO / "tools"))

from godot_bench import demo_copy  # noqa: E402

from aip import bout_figures as bf  # noqa: E402
from aip import names  # noqa: E402
from godot_env import run_godot  # noqa: E402

SCRIPT = REPO / "godot_plugin" / "bench" / "godot_bouts.gd"
FIGHT = 0  # bout.gd's Phase.FIGHT
HZ = 30.0


def parse(text: str, path: str) -> tuple[list[dict], int]:
    """The recording as bouts: per bout its qpos (T, 2, nq), hit onsets (T, 2), who fell, the
    step of the last hit each took; and the ticks per step."""
    lines = text.splitlines()
    head = lines[0].split() if lines else []
    if len(head) != 4 or head[0] != "aip-godot-bouts" or head[1] != "1":
        raise SystemExit(f"{path}:1: expected 'aip-godot-bouts 1 <mode> <ticks per step>', got {lines[:1]}")
    per_step = int(head[3])
    index = {n: i for i, n in enumerate(names.FIGHTERS)}
    bouts, cur = [], None

    def close():
        if cur is not None and len(cur["qpos"]) >= 3:
            bouts.append(cur)

    def fresh():
        return {"qpos": [], "hits": [], "fell": [False, False], "last_hit": [-1, -1], "over": False}

    for n, line in enumerate(lines[1:], start=2):
        w = line.split()
        if not w:
            continue
        if w[0] == "reset":
            close()
            cur = fresh()
        elif cur is None or cur["over"]:
            continue
        elif w[0] == "q":
            if int(w[2]) != FIGHT:  # the round is over (a break or the result): the bout ends
                cur["over"] = True
                continue
            q = np.array(w[3:], dtype=np.float64)
            nq = len(q) // 2
            if nq * 2 != len(q):
                raise SystemExit(f"{path}:{n}: a qpos of {len(q)} numbers is not two boxers'")
            cur["qpos"].append(q.reshape(2, nq))
            cur["hits"].append([False, False])
        elif w[0] == "hit" and cur["qpos"]:
            a = index[w[2]]
            cur["hits"][-1][a] = True
            cur["last_hit"][1 - a] = len(cur["qpos"]) - 1
        elif w[0] == "fell":
            cur["fell"][index[w[2]]] = True
            cur["over"] = True
    close()
    return bouts, per_step


def as_bouts(bouts: list[dict]) -> bf.Bouts:
    """The recorded bouts in the bench's layout (copies padded to the longest bout)."""
    N, T = len(bouts), max(len(b["qpos"]) for b in bouts)
    nq = bouts[0]["qpos"][0].shape[1]
    qpos, hits = np.zeros((T, N, 2, nq)), np.zeros((T, N, 2), dtype=bool)
    for c, b in enumerate(bouts):
        qpos[: len(b["qpos"]), c] = np.array(b["qpos"])
        hits[: len(b["hits"]), c] = np.array(b["hits"])
    length = np.array([len(b["qpos"]) for b in bouts])
    fell = np.array([b["fell"] for b in bouts])
    last_hit = np.array([[h if h >= 0 else -(10**9) for h in b["last_hit"]] for b in bouts])
    selfs = [np.zeros((N, 2, 1))] * T  # no style figure here
    return bf.Bouts(qpos, selfs, hits, length, fell, last_hit, HZ)


def bench_spar(bouts: int) -> dict:
    """The bench's figures of the demo's default spar AI (bout_bench's) under the script player."""
    commander = REPO / "demo_project" / "policies" / "commanded" / "red_commander.onnx"
    if not commander.is_file():
        raise SystemExit(f"{commander}: no commanded spar AI shipped to compare with (make ship-commanded)")
    ai = bf.OnnxCommander(commander)
    return bf.figures(bf.run_bouts(bf.commanded_env([ai], bouts, 60.0, "script"), {0: ai}, 0), None, fighters=(0,))


def print_spar(prefix: str, f: dict, data: dict, what: str) -> None:
    """bout_figures.spar_lines of one player's figures f, under prefix, and red's hits."""
    for line in bf.spar_lines({"script": f}, data, what):
        print(prefix + line.removeprefix("spar_ai_"))
    print(f"{prefix}hits_per_min: {f['contacts_per_min']:.1f}")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mode", choices=("spar", "watch"), default="spar")
    ap.add_argument("--seconds", type=float, default=180.0)
    ap.add_argument("--bench-bouts", type=int, default=32,
                    help="bouts of 60 s of the bench's own (the same models, the script player) to print beside (0: none)")
    ap.add_argument("demo_args", nargs="*", help="the demo's options (spar: default --autoplay)")
    args = ap.parse_args(argv)
    demo_args = args.demo_args or (["--autoplay"] if args.mode == "spar" else [])
    from aip.motion import dataset

    with tempfile.TemporaryDirectory() as tmp:
        project = demo_copy(Path(tmp), SCRIPT)
        record = Path(tmp) / "bouts.txt"
        os.environ.update(AIP_BOUTS_OUT=str(record), AIP_BOUTS_SECONDS=str(args.seconds), AIP_BOUTS_MODE=args.mode)
        run = run_godot(project, ["--fixed-fps", "60", "--script", "res://godot_bouts.gd", "--", *demo_args],
                        timeout_s=120 + 2 * args.seconds)  # fmt: skip
        if run.returncode != 0 or not record.is_file():
            raise SystemExit(f"godot_bouts.gd failed ({run.returncode}):\n{run.stdout[-3000:]}\n{run.stderr[-3000:]}")
        bouts, per_step = parse(record.read_text(), str(record))
    if per_step * HZ != 60.0:
        raise SystemExit(f"the recording's {per_step} ticks a step are not the policies' {HZ:g} Hz at 60 ticks a second")
    if not bouts:
        raise SystemExit("no bout of three policy steps or more in the recording")
    data = bf.data_figures(dataset.load_pair_set(), None)
    b = as_bouts(bouts)
    seconds = float(b.length.sum() / HZ)
    if args.mode == "spar":
        f = bf.figures(b, None, fighters=(0,))
        if args.bench_bouts and not args.demo_args:
            print_spar("bench_spar_ai_", bench_spar(args.bench_bouts), data, f"{args.bench_bouts} bouts of 60 s, the script player")
        print_spar("godot_spar_ai_", f, data, f"{len(bouts)} bouts, {seconds:.0f} s of fight, the demo's autoplay script")
    else:
        for line in bf.watch_lines(bf.figures(b, None), None, data):  # no style figure here
            print("godot_" + line)

if __name__ == "__main__":
    main()
