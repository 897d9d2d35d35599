"""Tracker runs on the MuJoCo Warp backend (aip.tracker.warp, Warp's CPU device) against the CPU
backend's tracker env (aip.tracker.env) on the same actions from the same seed: qpos, rewards,
terminations (lost tracks and falls), truncations, resets, pushes, reference frames and
commanded episodes; the tracker's rule functions on numpy and torch; a short training run; the GPU figures' bench.
About 45 s with a warm kernel cache."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from test_warp_backend import ROOT, train

from aip import names
from aip.config import load_config
from aip.demo_data import synthetic_sets
from aip.env import ArenaLayout, load_arena
from aip.motion import rotations as rot
from aip.tracker import reward as rw
from aip.tracker.env import TrackerEnv, make_tracker_env
from aip.tracker.reference import ReferenceLibrary
from aip.tracker.warp import WarpTrackerEnv

N = 4
# pushes strong enough to cost tracks and topple boxers, episodes short enough to truncate
BASE = ["tracker.push_prob=0.05", "tracker.push_impulse_ns=[40.0, 80.0]", "env.episode_s=2.0"]
# (overrides, seed, steps, residual scale): lost tracks end the episodes; with the drift rule
# widened, falls do (the PD targets on the reference: the residuals' stumbles cross the feet); a
# share of the episodes on command players. The seeds are clear of the contacts the two engines
# resolve differently (docs/trainer.md, "The MuJoCo Warp backend"): a glove meeting its own chest
# at a distance within float32 rounding of 0, and a boxer's own feet (box on box).
CASES = {
    "lost_tracks": ((), 1, 45, 0.2),
    "falls": (("tracker.max_body_error_m=3.0",), 3, 45, 0.0),
    "commanded": (("tracker.command_frac=0.5",), 11, 30, 0.2),
}
FLAGS = ("terminated", "truncated", "done", "fell", "sim_failed", "episode_steps")


def config(backend: str, *overrides: str):
    return load_config(None, ["run.kind=tracker", f"env.num_envs={N}", "env.data_source=synthetic", "sim.num_threads=1",
                              f"sim.backend={backend}", *BASE, *overrides])  # fmt: skip


@pytest.fixture(scope="module")
def library():
    torch.set_num_threads(1)
    cfg = config("cpu")
    model, _ = load_arena(cfg)
    single, _ = synthetic_sets(0)
    return model, ReferenceLibrary.build(model, ArenaLayout.from_model(model, names), single, cfg.sim.policy_hz)


def pair(library, *overrides: str) -> tuple[WarpTrackerEnv, TrackerEnv]:
    model, lib = library
    warp = make_tracker_env(config("warp", *overrides), model, lib, "cpu")
    assert isinstance(warp, WarpTrackerEnv)
    return warp, TrackerEnv(config("cpu", *overrides), model, lib)


def actions(steps: int, seed: int, scale: float) -> torch.Tensor:
    """Small residuals about the reference (the tracker holds it, the pushes cost the tracks)."""
    return scale * torch.randn(steps, N, 2, 28, generator=torch.Generator().manual_seed(seed))


def compare(cpu: TrackerEnv, warp: WarpTrackerEnv, acts: torch.Tensor, resync: bool) -> dict:
    """Step both on acts (T, N, F, A) from their current states: the largest qpos (before and
    after the resets), reward, term and reference differences, the first step where a flag, the
    reference frame indices, the clocks, the commanded episodes or the generator differ (-1:
    none), and what happened. resync: each step starts the warp env from the CPU env's state (its
    arena, reference bookkeeping, clip players and generator: one policy step's error)."""
    r = dict(max_dqpos=0.0, max_dreward=0.0, max_dterm=0.0, max_dref=0.0, first_flag_diff=-1, first_frame_diff=-1,
             resets=0, lost=0, falls=0, truncated=0, commanded_steps=0)  # fmt: skip
    pushes = cpu.pushes
    for t, a in enumerate(acts):
        if resync:
            warp.load_state_dict(cpu.state_dict())
        sc, sw = cpu.step(a), warp.step(a)
        before = float((sw.next_raw.qpos.double() - sc.next_raw.qpos.double()).abs().max())
        after = float(np.abs(warp.arena.qpos.double().numpy() - cpu.arena.qpos).max())
        r["max_dqpos"] = max(r["max_dqpos"], before, after)
        r["max_dreward"] = max(r["max_dreward"], float((sw.reward - sc.reward).abs().max()))
        r["max_dterm"] = max(r["max_dterm"], max(float((sw.terms[k] - sc.terms[k]).abs().max()) for k in rw.TERMS))
        r["max_dref"] = max(r["max_dref"], float((sw.ref - sc.ref).abs().max()), float((sw.next_ref - sc.next_ref).abs().max()))
        if r["first_flag_diff"] < 0 and any(not torch.equal(getattr(sw, k), getattr(sc, k)) for k in FLAGS):
            r["first_flag_diff"] = t
        same = np.array_equal(warp.frame, cpu.frame) and np.array_equal(warp.steps, cpu.steps)
        same &= warp.rng.bit_generator.state == cpu.rng.bit_generator.state
        if cpu.cmd is not None:
            same &= np.array_equal(warp.cmd.active, cpu.cmd.active)
            r["commanded_steps"] += int(cpu.cmd.active.sum())
        if r["first_frame_diff"] < 0 and not same:
            r["first_frame_diff"] = t
        r["resets"] += int(sc.done.sum())
        r["falls"] += int(sc.fell.sum())
        r["lost"] += int((sc.terminated & ~sc.fell).sum())
        r["truncated"] += int(sc.truncated.sum())
    r["pushes"] = cpu.pushes - pushes
    return r


@pytest.mark.parametrize("case", list(CASES))
def test_tracker_steps_within_1e5_every_policy_step(library, case):
    """Each policy step from the CPU env's state: qpos within 1e-5 (before and after the step's
    resets), rewards and their terms to float32 tolerance, every flag, the reference frame
    indices, clocks, commanded episodes and generator identical, the references (the frames at
    the offsets, placed) within float32 rounding of the roots they are held to."""
    overrides, seed, steps, scale = CASES[case]
    warp, cpu = pair(library, *overrides)
    warp.reset(seed=seed), cpu.reset(seed=seed)
    r = compare(cpu, warp, actions(steps, seed, scale), resync=True)
    ended = {"lost_tracks": r["lost"], "falls": r["falls"], "commanded": r["lost"]}[case]
    assert ended >= 3 and r["resets"] >= 5 and r["pushes"] >= 5, r  # the case holds them
    if case == "commanded":
        assert r["commanded_steps"] >= 0.3 * 2 * N * steps, r
    assert r["max_dqpos"] <= 1e-5, r
    assert r["max_dreward"] <= 1e-5 and r["max_dterm"] <= 5e-5, r  # a term: exp(-k err), k up to 40
    assert r["first_flag_diff"] == -1 and r["first_frame_diff"] == -1, r
    assert r["max_dref"] <= 1e-5, r


@pytest.mark.parametrize("case", list(CASES))
def test_tracker_free_run_same_flags_resets_and_frames(library, case):
    """Without re-syncing: the same starts, every step's flags, the frames played, the commanded
    episodes, the resets drawn (same seed) and the generator in step; the trajectories drift
    apart slowly (float32 against float64: 4e-6 in qpos over these runs)."""
    overrides, seed, steps, scale = CASES[case]
    warp, cpu = pair(library, *overrides)
    sw, sc = warp.reset(seed=seed), cpu.reset(seed=seed)
    assert torch.equal(sw.raw.qpos, sc.raw.qpos) and torch.equal(sw.ref, sc.ref)
    r = compare(cpu, warp, actions(steps, seed, scale), resync=False)
    assert r["first_flag_diff"] == -1 and r["first_frame_diff"] == -1, r
    assert r["resets"] >= 5 and warp.pushes == cpu.pushes >= 5, r
    assert r["max_dqpos"] < 1e-3 and r["max_dreward"] < 1e-3, r


def random_samples(k: int, seed: int) -> tuple[rw.Sample, rw.Sample]:
    """A simulated side and its reference k rows apart, some rows close (kept), some far (lost)."""
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(k, 35))
    q[:, 3:7] = rot.normalize(q[:, 3:7])
    sim = rw.Sample(q, rng.normal(size=(k, 34)), rng.normal(size=(k, 15, 3)), rng.normal(size=(k, 3)))
    scale = np.where(rng.random(k) < 0.5, 0.02, 0.5)
    noisy = [x + scale.reshape((-1,) + (1,) * (x.ndim - 1)) * rng.normal(size=x.shape) for x in (sim.qpos, sim.qvel, sim.xpos, sim.com)]
    noisy[0][:, 3:7] = rot.normalize(noisy[0][:, 3:7])
    noisy[0][: k // 4, 3:7] = q[: k // 4, 3:7]  # the same orientation: the angle's zero branch
    return sim, rw.Sample(*noisy)


def test_rule_functions_agree_on_numpy_and_torch_in_float64(library):
    """The reward terms, body errors, root drift and terminations (TrackerEnv._judge) on numpy
    arrays and on float64 tensors: to 1e-12, the terminations identical."""
    model, lib = library
    env = TrackerEnv(config("cpu", "tracker.command_frac=0.5", "tracker.command_loss=pose"), model, lib)
    worst = 0.0
    for seed in range(3):
        sim, ref = random_samples(N * 2, seed)
        g = np.random.default_rng(seed)
        fell, failed, commanded = g.random((N, 2)) < 0.2, g.random(N) < 0.2, g.random((N, 2)) < 0.5
        a = env._judge(sim, ref, fell, failed, commanded)
        t = lambda x: rw.Sample(*(torch.from_numpy(v) for v in (x.qpos, x.qvel, x.xpos, x.com)))  # noqa: E731
        b = env._judge(t(sim), t(ref), torch.from_numpy(fell), torch.from_numpy(failed), torch.from_numpy(commanded))
        for k in rw.TERMS:
            assert b[0][k].dtype == torch.float64
            worst = max(worst, float(np.abs(a[0][k] - b[0][k].numpy()).max()))
        for u, v in zip(a[1:4], b[1:4]):
            worst = max(worst, float(np.abs(u - v.numpy()).max()))
        assert np.array_equal(a[4], b[4].numpy()) and a[4].any() and not a[4].all()
    assert worst <= 1e-12, worst


def test_tracker_training_runs_on_warp_and_resumes(tmp_path):
    """tracker.toml loads on warp (with its commanded episodes); two iterations of
    smoke_tracker.toml on warp train, and one iteration, a resume and one more give the same
    networks bit for bit."""
    load_config(ROOT / "trainer" / "configs" / "tracker.toml", ["sim.backend=warp"])
    smoke = ROOT / "trainer" / "configs" / "smoke_tracker.toml"
    over = [f"run.runs_dir={json.dumps(str(tmp_path))}", "run.iterations=2", "run.checkpoint_every_iters=1",
            "env.data_source=synthetic", "sim.backend=warp", "sim.num_threads=1"]  # fmt: skip
    straight_dir, split_dir = tmp_path / "straight", tmp_path / "split"
    straight_dir.mkdir(), split_dir.mkdir()
    straight = train.train(load_config(smoke, over), straight_dir, resume=False)
    assert isinstance(straight.env, WarpTrackerEnv) and straight.iteration == 2
    train.train(load_config(smoke, over + ["run.iterations=1"]), split_dir, resume=False)
    train.main(["--resume", str(split_dir), "--set", "run.iterations=2"])
    resumed = torch.load(split_dir / "checkpoint.pt", weights_only=False)
    expect = straight.state_dict()
    assert resumed["iteration"] == 2
    for part in ("actor", "critic"):
        for name, w in expect[part].items():
            assert torch.isfinite(w).all() and torch.equal(w, resumed[part][name]), (part, name)


def test_bench_times_whole_warp_iterations(capsys):
    """trainer/bench.py --backend warp --warp-train (the GPU figures' script, tools/gpu_figures.sh)
    on Warp's CPU device: both figures printed, from iterations that ran."""
    import bench

    config = ROOT / "trainer" / "configs" / "smoke_tracker.toml"
    figures = bench.main(["--backend", "warp", "--warp-train", "--device", "cpu", "--config", str(config),
                          "--warp-envs", "4", "--iters", "1", "--set", "env.data_source=synthetic",
                          "--set", "sim.num_threads=1"])  # fmt: skip
    out = capsys.readouterr().out
    assert "warp_device: cpu (Warp's CPU device)" in out and "warp_envs: 4 x 16 steps" in out
    assert 0 < figures["warp_train_env_steps_per_s"] <= figures["warp_rollout_env_steps_per_s"], figures
    with pytest.raises(SystemExit):
        bench.main(["--warp-train"])  # needs --backend warp
