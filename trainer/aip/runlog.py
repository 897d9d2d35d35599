"""Run folder, TensorBoard scalars, a metrics log, a progress bar and atomic checkpoints."""

from __future__ import annotations

import json
import math
import os
import time
import zipfile
from pathlib import Path

import torch


class CheckpointError(ValueError):
    """A checkpoint or policy file that is missing, truncated or not what it should be."""


def atomic_save(obj, path: str | Path) -> None:
    """torch.save to a temporary file beside `path`, then os.replace: never a half-written file
    (and no temporary left behind when the save fails)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "wb") as f:
            torch.save(obj, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_text(text: str, path: str | Path) -> None:
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def remove_stale_temporaries(run_dir: str | Path) -> list[Path]:
    """Delete the `*.tmp` files a killed save left in a run folder; returns them."""
    stale = sorted(Path(run_dir).glob("*.tmp"))
    for path in stale:
        path.unlink(missing_ok=True)
    return stale


def check_checkpoint_file(path: str | Path, what: str = "checkpoint") -> None:
    """CheckpointError, naming the file, if it is missing, empty or a truncated torch archive
    (without reading it whole)."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{what} {path}: no such file")
    size = path.stat().st_size
    if size == 0:
        raise CheckpointError(f"{what} {path}: empty file (0 bytes; a copy or save that did not finish?)")
    with open(path, "rb") as f:
        magic = f.read(4)
    if magic[:2] == b"PK" and not zipfile.is_zipfile(path):
        raise CheckpointError(
            f"{what} {path}: truncated ({size} bytes, the end of the torch archive is missing)"
        )


def load_checkpoint(path: str | Path, what: str = "checkpoint") -> dict:
    """torch.load of a checkpoint or policy file, with a missing, empty, truncated or foreign
    file reported as CheckpointError naming the file and what is wrong with it."""
    check_checkpoint_file(path, what)
    try:
        state = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:  # torch reports damage as RuntimeError, EOFError, UnpicklingError...
        reason = str(e).split(". ")[0] or type(e).__name__
        raise CheckpointError(f"{what} {path}: not a readable torch file ({reason})") from e
    if not isinstance(state, dict):
        raise CheckpointError(f"{what} {path}: holds a {type(state).__name__}, not a checkpoint dict")
    return state


def save_checkpoint_pair(state: dict, run_dir: str | Path) -> None:
    """checkpoint.pt, then policy.pt from the same state: the pair always records one iteration
    (a kill between the two leaves policy.pt one checkpoint behind, which `repair_policy` mends)."""
    run_dir = Path(run_dir)
    atomic_save(state, run_dir / "checkpoint.pt")
    atomic_save(state["policy"], run_dir / "policy.pt")


def repair_policy(run_dir: str | Path, state: dict) -> bool:
    """Rewrite policy.pt from the checkpoint's state when it is missing or records another
    iteration than the checkpoint; True if it did."""
    path = Path(run_dir) / "policy.pt"
    try:
        policy = load_checkpoint(path, "policy")
        if policy.get("iteration") == state["policy"].get("iteration"):
            return False
    except CheckpointError:
        pass
    atomic_save(state["policy"], path)
    return True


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
