"""Bout figures of a commanded pair (aip.bout_figures.OnnxCommander, `trainer/bout_bench.py
--commanders`, evaluate.py's watch figures): a smoke commander pair with decisive logits
(tests/python/commanded_fixture.py) exported by export_onnx.py, measured through ONNX Runtime as
the runtime runs it, against the torch policies' greedy choices, and refused on a wrong tracker."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import onnx
import pytest
from commanded_fixture import SMOKE, export_commander_pair, make_agent

from aip import bout_figures as bf
from aip import names
from aip.cli import UserError

REPO = Path(__file__).resolve().parents[2]
CLIPS = REPO / "demo_project" / "puppet" / "clips.txt"
BOUT_S = 2.0


@pytest.fixture(scope="module")
def exported(tmp_path_factory) -> Path:
    if not CLIPS.exists():
        pytest.fail(f"{CLIPS} missing: run `make puppet` first")
    out = tmp_path_factory.mktemp("commanders")
    proc = export_commander_pair(out, CLIPS, 4)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out


def commanders(folder: Path) -> list[bf.OnnxCommander]:
    return [bf.OnnxCommander(folder / f"{n}_commander.onnx") for n in names.FIGHTERS]


class Recording:
    """A controller that keeps every state it was asked about and its answer."""

    def __init__(self, inner):
        self.inner, self.calls = inner, []

    def __call__(self, raw, f):
        out = self.inner(raw, f)
        self.calls.append((raw, f, out))
        return out


def test_bout_bench_measures_the_commanded_pair(exported):
    proc = subprocess.run([sys.executable, str(REPO / "trainer" / "bout_bench.py"), "--commanders", str(exported),
                           "--bouts", "2", "--seconds", str(BOUT_S), "--watch-only"],
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = dict(line.split(": ", 1) for line in proc.stdout.splitlines() if ": " in line)
    assert "red_commander.onnx" in lines["watch_pair"] and "commanded" in lines["watch_pair"]
    value = {k: float(v.split()[0]) for k, v in lines.items()
             if k.startswith("watch_") and k not in ("watch_pair", "watch_move_share")}
    assert 0 <= value["watch_both_standing_frac"] <= 1
    assert 0.3 < value["watch_distance_median_m"] < 4.0
    assert value["watch_attack_rate_over_data"] >= 0 and value["watch_contacts_per_min"] >= 0
    assert math.isfinite(value["watch_style_over_standing"]) and value["watch_style_over_standing"] > 0
    # no attack within reach in a short bout: no response fraction to give
    assert 0 <= value["watch_response_frac"] <= 1 or "(0 attacks" in lines["watch_response_frac"]
    assert "spar_ai" not in proc.stdout, "--watch-only skips the spar figures"
    # the bench's figures are this pair's (seed 0, the bench's default)
    pair = commanders(exported)
    w = bf.figures(bf.run_bouts(bf.commanded_env(pair, 2, BOUT_S), dict(enumerate(pair)), seed=0))
    assert abs(value["watch_distance_median_m"] - w["distance_median_m"]) <= 0.005 + 1e-9
    assert abs(value["watch_both_standing_frac"] - w["both_standing_frac"]) <= 0.005 + 1e-9
    # what the commanders played: every fighter-step in one of the library's moves
    share = {m: float(v) for m, v in (item.split() for item in lines["watch_move_share"].split(", "))}
    assert set(share) == set(w["move_share"]) and "guard" in share
    assert abs(sum(share.values()) - 1.0) <= 0.005 * len(share) + 1e-9  # each printed to 2 decimals
    assert all(abs(share[m] - w["move_share"][m]) <= 0.005 + 1e-9 for m in share)  # 0.125 prints as 0.12


def test_commander_choices_are_the_torch_policys_greedy_choices(exported):
    pair = commanders(exported)
    env = bf.commanded_env(pair, 2, BOUT_S)
    rec = {f: Recording(c) for f, c in enumerate(pair)}
    bouts = bf.run_bouts(env, rec, seed=3)
    torch_policy = bf.TorchPolicy(make_agent(CLIPS, exported / "policy.pt"))
    chosen = set()
    # asked at the decision steps only: every aip/decision_steps policy steps of a copy's episode,
    # and a copy whose bout ended goes on from a fresh episode (its own count from 0)
    T, every = int(bouts.length.max()), pair[0].decision_steps
    ends = bouts.length.tolist()
    asked = [t for t in range(T) if any((t if t < e else t - e) % every == 0 for e in ends)]
    for f, r in rec.items():
        assert len(r.calls) == len(asked), (len(r.calls), asked)
        assert [len(raw.qpos) for raw, _, _ in r.calls] == [
            sum((t if t < e else t - e) % every == 0 for e in ends) for t in asked]
        for raw, g, actions in r.calls:
            assert np.array_equal(actions, torch_policy(raw, g)), f
            chosen.update(actions.tolist())
    assert len(chosen) > 1, "the decisive logits choose more than one action"


def test_committed_fighters_are_asked_when_each_decides(tmp_path):
    """With committed moves the boxers decide at different steps (each while its own guard
    plays): each commander is asked for exactly the copies where it decides, the other's moves
    notwithstanding."""
    proc = export_commander_pair(tmp_path, CLIPS, 4, commit_moves=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    pair = commanders(tmp_path)
    env = bf.commanded_env(pair, 2, 3.0)
    decided, step = [], env.step

    def recorded_step(actions):
        state = step(actions)
        decided.append(state.decided.numpy().copy())
        return state

    env.step = recorded_step
    rec = {f: Recording(c) for f, c in enumerate(pair)}
    bf.run_bouts(env, rec, seed=3)
    assert any((d[:, 0] != d[:, 1]).any() for d in decided), "the boxers never decided apart: nothing tested"
    for f, r in rec.items():
        want = [int(d[:, f].sum()) for d in decided if d[:, f].any()]
        assert [len(raw.qpos) for raw, _, _ in r.calls] == want, f


def test_evaluate_watch_figures_are_the_bench_figures(exported):
    """evaluate.py's watch figures of the run's torch policies equal the exported pair's."""
    sys.path.insert(0, str(REPO / "trainer"))
    import evaluate

    agent = make_agent(CLIPS, exported / "policy.pt")
    mine = evaluate.watch_figures(agent, SMOKE, 2, BOUT_S, seed=5)
    env = bf.commanded_env(commanders(exported), 2, BOUT_S)
    bench = bf.figures(bf.run_bouts(env, dict(enumerate(commanders(exported))), seed=5), bf.data_self_features(30.0))
    for key in ("both_standing_frac", "distance_median_m", "attack_rate_per_min", "contacts_per_min", "style_frechet"):
        assert np.isclose(mine["pair"][key], bench[key], rtol=1e-6), key
    assert mine["standing"]["style_frechet"] > 0 and mine["data"]["attack_rate_per_min"] > 0


def with_metadata(exported: Path, out: Path, **changes) -> Path:
    """A copy of the exported pair with metadata keys (aip/<key>) changed."""
    out.mkdir()
    for n in names.FIGHTERS:
        model = onnx.load(str(exported / f"{n}_commander.onnx"))
        for p in model.metadata_props:
            p.value = changes.get(p.key.removeprefix("aip/"), p.value)
        onnx.save(model, str(out / f"{n}_commander.onnx"))
    return out


def test_refuses_a_tracker_other_than_the_one_trained_with(exported, tmp_path):
    other = with_metadata(exported, tmp_path / "other", tracker_sha256="0" * 64)
    with pytest.raises(UserError, match=r"policy.pt: tracker file is sha256 [0-9a-f]{12}, .*red_commander.onnx was "
                                        r"trained with aip/tracker_sha256 000000000000"):
        bf.commanded_env(commanders(other), 1, BOUT_S)
    gone = with_metadata(exported, tmp_path / "gone", tracker="trainer/weights/none/policy.pt")
    with pytest.raises(FileNotFoundError, match=r"none/policy.pt: no such tracker file, which .*red_commander.onnx"):
        bf.commanded_env(commanders(gone), 1, BOUT_S)
    # the bench says it in one line, exit 2
    shutil.copy(exported / "policy.pt", other / "policy.pt")
    proc = subprocess.run([sys.executable, str(REPO / "trainer" / "bout_bench.py"), "--commanders", str(other),
                           "--watch-only"], capture_output=True, text=True, timeout=120)  # fmt: skip
    assert proc.returncode == 2 and "aip/tracker_sha256 000000000000" in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def test_bout_bench_measures_a_commanded_spar_ai(exported):
    """--spar-commander: the spar figures of red's commander against the tracked player's boxer,
    which follows the commander's own tracker and clips; the same as its bouts measured here."""
    proc = subprocess.run([sys.executable, str(REPO / "trainer" / "bout_bench.py"), "--commanders", str(exported),
                           "--spar-commander", str(exported / "red_commander.onnx"), "--bouts", "2",
                           "--seconds", str(BOUT_S)], capture_output=True, text=True, timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = dict(line.split(": ", 1) for line in proc.stdout.splitlines() if ": " in line)
    assert "red_commander.onnx, no help" in lines["spar_ai_knockdowns_unhit_per_min"]
    worst = float(lines["spar_ai_knockdowns_unhit_per_min"].split()[0])
    ai = bf.OnnxCommander(exported / "red_commander.onnx")
    per = []
    for player in ("script", "random", "pressing"):
        env = bf.commanded_env([ai], 2, BOUT_S, player)
        assert env.commanded is not None and env.cfg.env.partner_players == [player]
        per.append(bf.figures(bf.run_bouts(env, {0: ai}, seed=0), None, fighters=(0,))["knockdowns_unhit_per_min"])
    assert abs(worst - max(per)) <= 0.005 + 1e-9
    assert float(lines["spar_ai_attack_rate_over_data"].split()[0]) >= 0
