"""train.py as a user meets it: no lost work (SIGINT and SIGTERM save a checkpoint, one right
after the first iteration, policy.pt and checkpoint.pt one pair, stale temporaries removed), a
closing summary, and one-line errors with exit status 2 for every config, checkpoint and file
mistake (train.py, export_onnx.py, evaluate.py)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from aip.config import load_config, write_config

REPO = Path(__file__).resolve().parents[2]
TRAIN = REPO / "trainer" / "train.py"
SMOKE = REPO / "trainer" / "configs" / "smoke.toml"
sys.path.insert(0, str(REPO / "trainer"))
import train  # noqa: E402


def smoke_args(runs: Path, iterations: int, *extra: str) -> list[str]:
    sets = ["env.data_source=synthetic", f"run.runs_dir={runs}", f"run.iterations={iterations}",
            "run.checkpoint_every_iters=1000", "run.progress_bar=false", *extra]  # fmt: skip
    return [a for s in sets for a in ("--set", s)]


def start(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(TRAIN), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, cwd=REPO)  # fmt: skip


def rows(run_dir: Path) -> int:
    path = run_dir / "metrics.jsonl"
    return len(path.read_text().splitlines()) if path.exists() else 0


def wait_for_rows(proc: subprocess.Popen, runs: Path, n: int, timeout_s: float = 240) -> Path:
    """The run folder once its metrics.jsonl holds n rows (the process still running)."""
    end = time.time() + timeout_s
    while time.time() < end:
        assert proc.poll() is None, proc.communicate()
        found = [d for d in runs.glob("*") if rows(d) >= n]
        if found:
            return found[0]
        time.sleep(0.2)
    proc.kill()
    raise AssertionError(f"no {n} iterations within {timeout_s} s")


def iterations(run_dir: Path) -> tuple[int, int]:
    ckpt = torch.load(run_dir / "checkpoint.pt", weights_only=False)
    policy = torch.load(run_dir / "policy.pt", weights_only=False)
    return ckpt["iteration"], policy["iteration"]


def test_sigint_and_sigterm_save_a_checkpoint_then_resume_finishes(tmp_path):
    runs = tmp_path / "runs"
    proc = start("--config", str(SMOKE), *smoke_args(runs, 10_000))
    run_dir = wait_for_rows(proc, runs, 3)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "SIGINT: stopping after this iteration" in err
    done = rows(run_dir)
    assert iterations(run_dir) == (done, done) and done >= 3, "the checkpoint holds every logged iteration"
    assert f"training stopped by SIGINT: iterations 0 -> {done}" in out
    assert f'resume with: make train ARGS="--resume {run_dir}"' in out
    assert not list(run_dir.glob("*.tmp"))

    proc = start("--resume", str(run_dir), "--set", "run.iterations=10000")
    wait_for_rows(proc, runs, done + 2)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    more = rows(run_dir)
    assert iterations(run_dir) == (more, more) and more >= done + 2
    assert f"training stopped by SIGTERM: iterations {done} -> {more}" in out

    proc = subprocess.run([sys.executable, str(TRAIN), "--resume", str(run_dir), "--set", f"run.iterations={more + 2}"],
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert iterations(run_dir) == (more + 2, more + 2)
    assert f"training finished: iterations {more} -> {more + 2}, {2 * 16 * 16:,} env steps" in proc.stdout
    assert "last iteration: episode/length_s" in proc.stdout or "last iteration: reward/total/red" in proc.stdout
    assert f"export next:  make export CHECKPOINT={run_dir / 'checkpoint.pt'}" in proc.stdout


def test_a_kill_after_the_first_iteration_leaves_a_resumable_run(tmp_path):
    runs = tmp_path / "runs"
    proc = start("--config", str(SMOKE), *smoke_args(runs, 10_000))
    run_dir = wait_for_rows(proc, runs, 1)
    deadline = time.time() + 60
    while not (run_dir / "policy.pt").exists() and time.time() < deadline:
        time.sleep(0.05)
    proc.kill()  # SIGKILL: no handler runs
    proc.communicate()
    assert iterations(run_dir)[0] >= 1, "a checkpoint right after the first iteration"

    # what a kill during a save leaves: a temporary, and policy.pt from an older checkpoint
    (run_dir / "checkpoint.pt.tmp").write_bytes(b"PK\x03\x04 half a file")
    stale = torch.load(run_dir / "policy.pt", weights_only=False)
    stale["iteration"] = 0
    torch.save(stale, run_dir / "policy.pt")
    n = iterations(run_dir)[0]
    proc = subprocess.run([sys.executable, str(TRAIN), "--resume", str(run_dir), "--set", f"run.iterations={n}"],
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert f"removed {run_dir / 'checkpoint.pt.tmp'}" in proc.stdout
    assert f"policy.pt rewritten from checkpoint.pt (iteration {n})" in proc.stdout
    assert iterations(run_dir) == (n, n) and not list(run_dir.glob("*.tmp"))


def test_resume_of_a_run_without_checkpoint_starts_it_again(tmp_path):
    cfg = load_config(SMOKE, smoke_args(tmp_path, 1)[1::2])
    run_dir = tmp_path / "early"
    run_dir.mkdir()
    write_config(cfg, run_dir / "config.toml")  # all a run stopped during start-up has
    assert train.main(["--resume", str(run_dir)]) == 0
    assert iterations(run_dir) == (1, 1)
    info = json.loads((run_dir / "run.json").read_text())
    assert info["run_id"] == "early" and len(info["arena_sha256"]) == 64


def run_tool(*args, cwd=REPO) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *map(str, args)], capture_output=True, text=True, timeout=300, cwd=cwd,
                          env=dict(os.environ, PYTHONWARNINGS="ignore"))  # fmt: skip


def assert_one_line(proc: subprocess.CompletedProcess, tool: str, message: str) -> None:
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines == [lines[0]] and lines[0].startswith(f"{tool}: error: "), proc.stderr
    assert message in lines[0], lines[0]


@pytest.fixture()
def tool(monkeypatch, capsys):
    """Runs a tool's main in this process, as its `__main__` does (aip.cli.run): the exit status
    and stderr, as a CompletedProcess."""
    sys.path.insert(0, str(REPO / "export"))
    import evaluate

    import export_onnx
    from aip import cli

    mains = {"train.py": (train.main, ()), "export_onnx.py": (export_onnx.main, (export_onnx.ExportError,))}

    def run(name: str, *args) -> subprocess.CompletedProcess:
        monkeypatch.setattr(sys, "argv", [name, *map(str, args)])
        capsys.readouterr()
        if name == "evaluate.py":
            status = cli.run(evaluate.main)
        else:
            main, errors = mains[name]
            status = cli.run(main, [str(a) for a in args], errors)
        out, err = capsys.readouterr()
        return subprocess.CompletedProcess(name, status, out, err)

    return run


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    runs = tmp_path_factory.mktemp("runs")
    cfg = load_config(SMOKE, smoke_args(runs, 1)[1::2])
    run_dir = runs / "tiny"
    run_dir.mkdir()
    train.train(cfg, run_dir, resume=False)
    return run_dir


def truncated(src: Path, dst: Path) -> Path:
    data = src.read_bytes()
    dst.write_bytes(data[: len(data) // 2])
    return dst


def test_config_mistakes_end_in_one_line_and_exit_2(tmp_path, tool):
    runs = ["--set", f"run.runs_dir={tmp_path / 'runs'}"]
    # as a user runs it: a process, exit status 2, one line, no traceback (--debug: the traceback)
    assert_one_line(run_tool(TRAIN, "--config", SMOKE, *runs, "--set", "env.num_envs=-4"), "train.py",
                    "env.num_envs = -4: must be a whole number >= 1")
    debug = run_tool(TRAIN, "--config", SMOKE, *runs, "--set", "ppo.gamma=1.5", "--debug")
    assert debug.returncode == 1 and "Traceback" in debug.stderr and "ConfigError" in debug.stderr
    cases = [
        (["--set", "ppo.gamma=1.5"], "ppo.gamma = 1.5: must be in (0, 1]"),
        (["--set", "ppo.gamma=nan"], "ppo.gamma = nan: must be finite"),
        (["--set", "ppo.nosuch=1"], "unknown config key 'ppo.nosuch' (--set ppo.nosuch=1); valid keys: sim.sim_dt_s"),
    ]
    for extra, message in cases:
        assert_one_line(tool("train.py", "--config", SMOKE, *runs, *extra), "train.py", message)
    assert_one_line(tool("train.py", "--config", tmp_path / "none.toml"), "train.py",
                    f"config file {tmp_path / 'none.toml'}: No such file or directory")
    assert_one_line(tool("train.py", "--resume", tmp_path), "train.py", f"--resume {tmp_path}: not a run folder")
    assert not (tmp_path / "runs").exists(), "a refused config makes no run folder"


def test_checkpoint_and_policy_mistakes_are_reported_as_such(tiny_run, tmp_path, tool):
    bad = truncated(tiny_run / "checkpoint.pt", tmp_path / "checkpoint.pt")
    size = bad.stat().st_size
    assert_one_line(run_tool(REPO / "export" / "export_onnx.py", bad), "export_onnx.py",
                    f"checkpoint {bad}: truncated ({size} bytes, the end of the torch archive is missing)")
    policy = truncated(tiny_run / "policy.pt", tmp_path / "policy.pt")
    assert_one_line(run_tool(REPO / "trainer" / "evaluate.py", tiny_run, "--policy", policy, "--episodes", "2"),
                    "evaluate.py", f"{policy}: truncated or not a torch file")
    assert_one_line(tool("train.py", "--config", SMOKE, "--init-from", bad), "train.py",
                    f"checkpoint {bad}: truncated ({size} bytes")
    assert_one_line(tool("train.py", "--config", SMOKE, "--init-from", tiny_run / "checkpoint.pt", "--init-actors", policy),
                    "train.py", f"policy file {policy}: truncated ({policy.stat().st_size} bytes")
    alone = run_tool(REPO / "trainer" / "train.py", "--config", SMOKE, "--init-actors", policy)  # argparse: usage, then the error
    assert alone.returncode == 2
    assert alone.stderr.strip().splitlines()[-1] == "train.py: error: --init-actors replaces the actors of --init-from: give both"
    assert_one_line(tool("export_onnx.py", tmp_path / "none.pt"), "export_onnx.py",
                    f"checkpoint {tmp_path / 'none.pt'}: no such file")
    assert_one_line(tool("evaluate.py", tmp_path / "norun"), "evaluate.py",
                    f"config file {tmp_path / 'norun' / 'config.toml'}: No such file or directory")

    # a resumed run with a damaged checkpoint
    run_dir = tmp_path / "damaged"
    run_dir.mkdir()
    for name in ("config.toml", "run.json"):
        (run_dir / name).write_bytes((tiny_run / name).read_bytes())
    (run_dir / "checkpoint.pt").write_bytes(b"")
    assert_one_line(tool("train.py", "--resume", run_dir), "train.py",
                    f"checkpoint {run_dir / 'checkpoint.pt'}: empty file")
