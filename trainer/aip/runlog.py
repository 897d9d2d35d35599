"""Run folder, TensorBoard scalars, a metrics log, a progress bar and atomic checkpoints."""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import torch


def atomic_save(obj, path: str | Path) -> None:
    """torch.save to a temporary file beside `path`, then os.replace: never a half-written file."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        torch.save(obj, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def atomic_write_text(text: str, path: str | Path) -> None:
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def new_run_dir(runs_dir: str | Path, name: str) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    path = Path(runs_dir) / f"{name}-{stamp}"
    k = 1
    while path.exists():
        path = Path(runs_dir) / f"{name}-{stamp}-{k}"
        k += 1
    path.mkdir(parents=True)
    return path


# the figures shown on the progress bar: (metric key, short label)
BAR_FIGURES = (
    ("perf/env_steps_per_s", "sps"),
    ("episode/length_s", "ep_s"),
    ("episode/fall_rate", "fall"),
    ("reward/total/red", "r_red"),
    ("reward/total/blue", "r_blue"),
    ("disc/common/acc_real", "Dc_real"),
    ("disc/common/acc_fake", "Dc_fake"),
)


class RunLog:
    """Writes every iteration's metrics to TensorBoard and metrics.jsonl; shows a progress bar."""

    def __init__(self, run_dir: Path, total_iters: int, start_iter: int, progress_bar: bool = True):
        from torch.utils.tensorboard import SummaryWriter

        self.run_dir = Path(run_dir)
        self.writer = SummaryWriter(str(self.run_dir / "tb"), purge_step=start_iter + 1)
        self.jsonl = open(self.run_dir / "metrics.jsonl", "a")  # noqa: SIM115 (closed in close())
        self.bar = None
        if progress_bar:
            from tqdm import tqdm

            self.bar = tqdm(total=total_iters, initial=start_iter, unit="it", dynamic_ncols=True)

    def log(
        self, iteration: int, env_steps: int, metrics: dict[str, float], write_tb: bool = True
    ) -> None:
        if write_tb:
            for key, value in metrics.items():
                if isinstance(value, (int, float)) and math.isfinite(value):
                    self.writer.add_scalar(key, value, iteration)
        self.jsonl.write(json.dumps({"iter": iteration, "env_steps": env_steps, **metrics}) + "\n")
        self.jsonl.flush()
        if self.bar is not None:
            shown = {label: f"{metrics[k]:.3g}" for k, label in BAR_FIGURES if k in metrics}
            self.bar.set_postfix(shown, refresh=False)
            self.bar.update(1)

    def close(self) -> None:
        self.writer.flush()
        self.writer.close()
        self.jsonl.close()
        if self.bar is not None:
            self.bar.close()


def read_metrics(run_dir: str | Path) -> list[dict]:
    """The rows of a run's metrics.jsonl, the last row per iteration (a resumed run rewrites)."""
    rows: dict[int, dict] = {}
    path = Path(run_dir) / "metrics.jsonl"
    if path.exists():
        for line in path.read_text().splitlines():
            if line.strip():
                row = json.loads(line)
                rows[row["iter"]] = row
    return [rows[k] for k in sorted(rows)]
