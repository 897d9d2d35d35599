#!/usr/bin/env python3
"""Learning curves of several training runs side by side, from their metrics.jsonl (a run
continued from another with --init-from may follow it: give them in order, joined with '+').

    python tools/compare_runs.py LABEL=RUN_DIR[+RUN_DIR...] ... --out curves.png
                                 [--metrics reward/style/red,episode/length_s,...]

One panel per metric against env steps (a joined lineage counts on from its first run's last
step), each run a line, smoothed over a fiftieth of its rows, one legend below.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

DEFAULT = ("reward/style/red", "reward/int/red", "episode/length_s", "episode/fall_rate", "disc/common/acc_fake")


def read_rows(run: Path) -> list[dict]:
    path = run / "metrics.jsonl"
    if not path.is_file():
        raise SystemExit(f"compare_runs.py: error: {path}: no such file (not a run folder?)")
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def lineage(spec: str) -> tuple[str, list[dict]]:
    """LABEL=RUN[+RUN...] -> the label and its rows, env steps counted on across the runs."""
    label, sep, runs = spec.partition("=")
    if not sep or not runs:
        raise SystemExit(f"compare_runs.py: error: {spec!r}: expected LABEL=RUN_DIR[+RUN_DIR...]")
    rows, offset = [], 0
    for run in runs.split("+"):
        mine = read_rows(Path(run))
        rows += [{**r, "env_steps": r["env_steps"] + offset} for r in mine]
        offset = rows[-1]["env_steps"] if rows else offset
    return label, rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", metavar="LABEL=RUN_DIR[+RUN_DIR...]")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--metrics", default=",".join(DEFAULT))
    args = ap.parse_args(argv)
    metrics = [m for m in args.metrics.split(",") if m]
    series = [lineage(s) for s in args.runs]
    fig, axes = plt.subplots(1, len(metrics), figsize=(3.4 * len(metrics), 3.2), squeeze=False)
    for ax, key in zip(axes[0], metrics):
        for label, rows in series:
            pts = [(r["env_steps"], r[key]) for r in rows if key in r and np.isfinite(r[key])]
            if not pts:
                continue
            x, y = map(np.asarray, zip(*pts))
            w = max(1, len(y) // 50)
            ax.plot(x[w - 1 :] / 1e6, np.convolve(y, np.ones(w) / w, mode="valid"), label=label)
        ax.set_title(key, fontsize=10)
        ax.set_xlabel("M env steps")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 3), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=100)
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
