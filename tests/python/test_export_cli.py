"""export_onnx.py and ship.py as a user meets them: the export goes into the run's folder by
default, files tracked by git are replaced only when asked and each replaced file is named, and
`make ship` replaces the shipped pair together with its README.md and evaluation.json so that
the checks on the shipped files hold for the new pair."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import onnx
import pytest

from aip.config import load_config

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "trainer"))
sys.path.insert(0, str(REPO / "export"))
import ship  # noqa: E402
import train  # noqa: E402

import export_onnx  # noqa: E402
from aip import cli  # noqa: E402

FAST = ["--synthetic-states", "--states", "8"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    runs = tmp_path_factory.mktemp("runs")
    over = ["env.data_source=synthetic", f"run.runs_dir={runs}", "run.iterations=2", "run.progress_bar=false"]
    run_dir = runs / "tiny-20261215-000000"
    run_dir.mkdir()
    train.train(load_config(REPO / "trainer" / "configs" / "smoke.toml", over), run_dir, resume=False)
    return run_dir


def export_main(capsys, *args) -> tuple[int, list[str], str]:
    """export_onnx.py's main as its __main__ runs it: (exit status, stdout lines, stderr)."""
    capsys.readouterr()
    argv0, sys.argv[0] = sys.argv[0], "export_onnx.py"
    try:
        status = cli.run(export_onnx.main, [str(a) for a in args], (export_onnx.ExportError,))
    finally:
        sys.argv[0] = argv0
    out, err = capsys.readouterr()
    return status, out.splitlines(), err


def meta(path: Path) -> dict[str, str]:
    return {p.key: p.value for p in onnx.load(str(path)).metadata_props}


def test_export_goes_into_the_run_folder_and_names_what_it_replaces(run_dir, capsys):
    status, out, _ = export_main(capsys, run_dir / "checkpoint.pt", *FAST)
    export = run_dir / "export"
    assert status == 0 and f"models: {export / 'red.onnx'} {export / 'blue.onnx'}" in out
    assert not [line for line in out if line.startswith("replaced ")]
    assert meta(export / "red.onnx")["aip/run_id"] == run_dir.name
    assert (export / "parity" / "states.txt").is_file() and (export / "parity" / "rollout.txt").is_file()
    status, out, _ = export_main(capsys, run_dir / "checkpoint.pt", *FAST)
    assert status == 0 and f"replaced {export / 'red.onnx'}" in out and f"replaced {export / 'parity' / 'states.txt'}" in out
    assert not [p for p in run_dir.iterdir() if p.name.startswith(".")], "temporary folder left behind"


def test_tracked_files_are_replaced_only_when_asked(run_dir, tmp_path, capsys):
    repo = tmp_path / "repo"
    status, _, _ = export_main(capsys, run_dir / "checkpoint.pt", "-o", repo / "policies", *FAST)
    assert status == 0
    git = ["git", "-C", str(repo), "-c", "user.name=test", "-c", "user.email=test@example.invalid"]
    subprocess.run(["git", "init", "-q", str(repo)], check=True)
    subprocess.run([*git, "add", "policies"], check=True)
    subprocess.run([*git, "commit", "-q", "-m", "shipped"], check=True)
    before = {p: p.read_bytes() for p in (repo / "policies").rglob("*") if p.is_file()}

    status, out, err = export_main(capsys, run_dir / "checkpoint.pt", "-o", repo / "policies", *FAST)
    assert status == 2 and out == []
    assert err.strip() == (
        f"export_onnx.py: error: {repo / 'policies'} holds files tracked by git (blue.onnx, parity/rollout.txt, "
        "parity/states.txt, red.onnx): nothing written; `make ship CHECKPOINT=...` replaces the shipped policies "
        "with their README.md and evaluation.json, or pass --replace, or export elsewhere with -o"
    )
    assert {p: p.read_bytes() for p in (repo / "policies").rglob("*") if p.is_file()} == before

    status, out, _ = export_main(capsys, run_dir / "checkpoint.pt", "-o", repo / "policies", "--replace", *FAST)
    assert status == 0
    assert f"replaced {repo / 'policies' / 'red.onnx'} (tracked by git)" in out
    assert f"replaced {repo / 'policies' / 'parity' / 'rollout.txt'} (tracked by git)" in out


def test_ship_replaces_the_pair_with_its_readme_and_evaluation(run_dir, tmp_path, capsys):
    dest = tmp_path / "policies"
    shutil.copytree(REPO / "demo_project" / "policies", dest)
    spar = {p: p.read_bytes() for p in (dest / "spar").rglob("*") if p.is_file()}
    old = json.loads((dest / "evaluation.json").read_text())
    capsys.readouterr()
    status = cli.run(ship.main, [str(run_dir / "checkpoint.pt"), "--dest", str(dest), "--episodes", "2", *FAST],
                     (export_onnx.ExportError,))  # fmt: skip
    out = capsys.readouterr().out.splitlines()
    assert status == 0, out
    for name in ("README.md", "evaluation.json", "red.onnx", "blue.onnx", "parity/states.txt", "parity/rollout.txt"):
        assert f"replaced {dest / name}" in out, name

    # what tests/python/test_shipped_assets.py checks of the shipped pair
    report = json.loads((dest / "evaluation.json").read_text())
    for fighter in ("red", "blue"):
        m = meta(dest / f"{fighter}.onnx")
        assert (m["aip/run_id"], int(m["aip/iteration"])) == (report["run_id"], report["iteration"]) == (run_dir.name, 2)
    assert report["policy"]["episodes"] == 2 and report["policy_file"] == "policy_000002.pt"
    readme = (dest / "README.md").read_text()
    assert f"`{run_dir.name}`, iteration 2" in readme and "--episodes 2" in readme
    assert f"This pair replaced `{old['run_id']}` iteration {old['iteration']}." in readme
    assert {p: p.read_bytes() for p in (dest / "spar").rglob("*") if p.is_file()} == spar, "spar/ is not ship's"
    assert (run_dir / "export" / "eval" / "eval.json").is_file()

    # the C++ runtime replays the new fixtures (test_export.py's check of the shipped pair)
    exe = REPO / "build" / "template_debug" / "core_tests"
    if not exe.exists():
        pytest.skip(f"{exe} not built (make build)")
    proc = subprocess.run([str(exe), "--gtest_filter=PolicyParity.CtrlMatches*:PolicyParity.ClosedLoop*"],
                          capture_output=True, text=True, timeout=300,
                          env=dict(os.environ, AIP_POLICY_DIR=str(dest),
                                   AIP_ARENA_XML=str(REPO / "trainer" / "aip" / "assets" / "arena.xml")))  # fmt: skip
    assert proc.returncode == 0 and "[  PASSED  ] 2 tests" in proc.stdout, proc.stdout[-4000:]
