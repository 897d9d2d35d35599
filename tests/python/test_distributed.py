"""Training on several processes (aip.distributed, torchrun) on the CPU, over gloo: two ranks
train as one process would on the union of their batches, one run folder is written, and a
resume continues every rank exactly."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from aip.runlog import CheckpointError

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "trainer"))
import ddp_check  # noqa: E402  (trainer/ddp_check.py)
import train  # noqa: E402  (trainer/train.py)

SMOKE = ROOT / "trainer" / "configs" / "smoke_tracker.toml"
TORCHRUN = [sys.executable, "-m", "torch.distributed.run"]  # what .venv/bin/torchrun runs
# a small tracker run (its pushes are each rank's own draws)
SMALL_RUN = [
    "env.data_source=synthetic",
    "env.num_envs=4",
    "sim.num_threads=1",
    "ppo.horizon_steps=8",
    "tracker.push_prob=0.2",
    "run.progress_bar=false",
]

pytestmark = pytest.mark.slow


def _sets(overrides: list[str]) -> list[str]:
    return [a for o in overrides for a in ("--set", o)]


def _two_ranks(split_runs: str, ports: tuple[int, int]) -> dict[str, float]:
    """A rank's work: the update check of trainer/ddp_check.py, then a 2-rank run of one
    iteration and its resume to two (train.main, as torchrun starts it, each start on a port of
    its own); the check's figures on rank 0."""
    figures = ddp_check.check_kinds(["aip", "tracker"])
    os.environ["MASTER_PORT"] = str(ports[0])
    train.main(["--config", str(SMOKE), *_sets(SMALL_RUN + ["run.iterations=1", f"run.runs_dir={json.dumps(split_runs)}"])])
    (run_dir,) = Path(split_runs).iterdir()
    os.environ["MASTER_PORT"] = str(ports[1])
    train.main(["--resume", str(run_dir), "--set", "run.iterations=2"])
    return figures


@pytest.fixture(scope="module")
def two_ranks(tmp_path_factory) -> tuple[dict[str, float], Path]:
    """One start of two local gloo processes for both tests below (starting them is most of
    the cost): the check's figures, and the folder of the split run."""
    split = tmp_path_factory.mktemp("split")
    ports = (ddp_check.free_port(), ddp_check.free_port())
    return ddp_check.start_ranks(_two_ranks, (str(split), ports), world_size=2), split


def test_one_update_on_two_ranks_equals_the_update_of_the_union(two_ranks):
    """Two gloo ranks, each with its own arena copies and seed, run one training iteration of
    the AIP agent (actors, centralised critic, interaction discriminators and motion prior) and
    of the tracker agent; rank 0 repeats the update in one process on the union of the two
    ranks' batches (trainer/ddp_check.py) and the weights, normaliser statistics and optimiser
    moments must agree within 1e-5.

    The minibatches are what makes this comparison mean something: each rank shuffles its own
    rows, so minibatch k of a distributed epoch is the union of the ranks' minibatches k. The
    single-process repeat therefore takes the concatenated batch (rank 0's rows, then rank 1's)
    with exactly that partition of its rows (the ranks' minibatch indices, rank 1's shifted by
    rank 0's row count), and each discriminator step on the union of the two ranks' real and
    fake minibatches of that step. A repeat on rank 0's batch alone must differ by far more
    (the check can fail), and the two ranks must hold identical networks, optimisers and
    replay buffers afterwards."""
    figures = ddp_check.with_totals(two_ranks[0], ["aip", "tracker"])
    for name, value in figures.items():
        print(f"{name}: {value:.3g}")
    assert figures["ddp_update_max_diff"] <= ddp_check.GOAL
    assert figures["ddp_ranks_max_diff"] == 0.0
    assert figures["ddp_unsynced_diff"] > 100 * ddp_check.GOAL


def _assert_same(a, b, path: str = "") -> None:
    """Every tensor, array and number of two checkpoint states equal (names of the run aside)."""
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            if k not in ("run_id", "runs_dir", "config_hash"):
                _assert_same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, torch.Tensor):
        assert torch.equal(a, b), f"{path} differs"
    elif isinstance(a, np.ndarray):
        assert np.array_equal(a, b), f"{path} differs"
    else:
        assert a == b, f"{path}: {a!r} != {b!r}"


def test_torchrun_writes_one_run_folder_and_resumes_every_rank(two_ranks, tmp_path):
    """`torchrun --nproc_per_node=2 trainer/train.py` for two iterations writes one run folder
    (rank 0's; rank 1 writes nothing) whose checkpoint holds both ranks' arena and generator
    state; one iteration, a resume on two ranks and one more iteration give it bit for bit;
    a plain single-process resume of a two-rank checkpoint is refused in one line."""
    straight = tmp_path / "straight"
    cmd = [*TORCHRUN, "--standalone", "--nproc_per_node=2", str(ROOT / "trainer" / "train.py"),
           "--config", str(SMOKE), *_sets(SMALL_RUN + ["run.iterations=2", f"run.runs_dir={json.dumps(str(straight))}"])]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.count("run dir:") == 1, proc.stdout  # rank 0 alone prints
    (run_dir,) = straight.iterdir()  # one run folder
    assert sorted(p.name for p in tmp_path.iterdir()) == ["straight"]  # nothing beside it
    assert sorted(p.name for p in run_dir.iterdir()) == [
        "checkpoint.pt", "config.toml", "metrics.jsonl", "policy.pt", "run.json", "tb",
    ]  # fmt: skip
    assert len(list((run_dir / "tb").iterdir())) == 1  # one TensorBoard writer
    assert [json.loads(row)["iter"] for row in (run_dir / "metrics.jsonl").read_text().splitlines()] == [1, 2]
    assert json.loads((run_dir / "run.json").read_text())["world_size"] == 2
    expect = torch.load(run_dir / "checkpoint.pt", weights_only=False)
    assert len(expect["ranks"]) == 2
    assert expect["env_steps"] == 2 * 2 * 4 * 8  # both ranks' steps: ranks x iterations x copies x horizon
    # each rank its own arena copies: other reference frames, simulator states and draws
    a, b = (r["env"] for r in expect["ranks"])
    assert not np.array_equal(a["frame"], b["frame"])
    assert not np.array_equal(a["arena"]["sim_state"], b["arena"]["sim_state"])
    assert a["rng"] != b["rng"]

    (split_dir,) = two_ranks[1].iterdir()
    _assert_same(expect, torch.load(split_dir / "checkpoint.pt", weights_only=False))

    with pytest.raises(CheckpointError, match="written by 2 process"):
        train.main(["--resume", str(run_dir), "--set", "run.iterations=3"])
