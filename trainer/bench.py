"""Benchmark of the training loop against raw batched MuJoCo stepping of the same arena.

    python trainer/bench.py [--config trainer/configs/shadowbox.toml] [--iters 3] [--set k=v ...]
    python trainer/bench.py --config trainer/configs/tracker.toml    (run.kind = "tracker")

Prints `name: value` lines:
    raw_env_steps_per_s        mujoco.batch.Batch.step(nstep=substeps) of all num_envs arena
                               copies at once, replaying exactly the states and controls the
                               timed training iterations stepped (no policy, no features)
    rollout_env_steps_per_s    the training loop's collection phase (features, both actors, the
                               critic, the simulator, falls, resets, discriminator inputs)
    train_env_steps_per_s      whole iterations (collection + discriminator and PPO updates)
    rollout_over_raw           the goal ratios (issue 15: >= 0.85)
    train_over_raw             (>= 0.5)
One env step is one policy step (1 / policy_hz) of one arena copy holding both fighters. The
tracker's configs (run.kind = "tracker") time TrackerAgent's iterations on its arena the same way.

    python trainer/bench.py --backend warp [--warp-envs 64] [--device cpu|cuda]

measures the MuJoCo Warp backend (aip.warp_env) instead, on synthetic reset clips:
    warp_cpu_parity_max_dqpos  largest qpos difference to classic MuJoCo over 100 policy steps
                               of toppling actions in 4 copies, each step from the same state
    warp_free_run_max_dqpos    the same run left to diverge (float32 against float64)
    warp_flags_identical       1 if done, terminated, truncated, failed and hits agreed in every
                               step of both runs
    warp_env_steps_per_s       WarpArenaEnv.step of --warp-envs copies on --device (physics,
                               falls, hits, resets; no policy)
    classic_env_steps_per_s    ArenaEnv.step of as many copies, sim.num_threads threads

    python trainer/bench.py --backend warp --warp-train [--config C] [--warp-envs 4096] [--iters 3]

times whole training iterations of the config on the warp backend instead (the GPU figures of
docs/trainer.md "Training on GPUs"; tools/gpu_figures.sh runs the set):
    warp_rollout_env_steps_per_s   the collection phase, every copy on --device
    warp_train_env_steps_per_s     whole iterations (collection and updates)
"""

from __future__ import annotations

import argparse
import time

import mujoco
import mujoco.batch
import numpy as np
import torch

from aip.agent import AIPAgent
from aip.config import load_config
from aip.tracker.agent import TrackerAgent


class Recorder:
    """Records the simulator state rows of every physics call the environment makes."""

    def __init__(self, env):
        self.env = env
        self.records: list[tuple[np.ndarray, np.ndarray]] = []
        self._physics = env._physics
        env._physics = self._wrapped

    def _wrapped(self, ids):
        self.records.append((ids.copy(), self.env.batch.state[ids].copy()))
        return self._physics(ids)


def raw_stepping(env, records, repeats: int = 2) -> float:
    """env-steps/s of bare mujoco.batch.Batch.step(nstep=substeps) of all copies at once, from
    exactly the states (and controls) the training loop stepped: a non-persistent batch, no
    forward stage, no policy, no features, no resets."""
    batch = mujoco.batch.Batch(env.model, env.num_envs, env.cfg.sim.num_threads)
    full = []  # group records assembled into whole-batch steps
    rows = np.zeros_like(batch.state)
    covered = np.zeros(env.num_envs, dtype=bool)
    for ids, state in records:
        rows[ids] = state
        covered[ids] = True
        if covered.all():
            full.append(rows.copy())
            covered[:] = False
    best = 0.0
    for _ in range(repeats):
        elapsed = 0.0
        for state in full:
            batch.state[:] = state
            t0 = time.perf_counter()
            batch.step(nstep=env.substeps)
            elapsed += time.perf_counter() - t0
        best = max(best, len(full) * env.num_envs / elapsed)
    return best


def synthetic_arena(backend: str, n: int, device: str, threads: int = 1):
    """An arena of n copies on backend, reset from the synthetic clips (no dataset needed)."""
    from aip import names
    from aip.demo_data import build_demo_data, synthetic_sets
    from aip.env import ArenaLayout, load_arena, make_env

    cfg = load_config(None, [f"env.num_envs={n}", "env.episode_s=1.0", f"sim.num_threads={threads}", f"sim.backend={backend}"])
    model, _ = load_arena(cfg)
    single, pairs = synthetic_sets(0)
    demo = build_demo_data(model, ArenaLayout.from_model(model, names), single, pairs, cfg.sim.policy_hz)
    return make_env(cfg, model, demo.pool, names, device)


def env_steps_per_s(env, steps: int, device: str) -> float:
    """env.step rate of every copy on toppling actions (after 2 warm-up steps)."""
    from aip.warp_env import toppling_actions

    acts = toppling_actions(env.num_envs, env.num_fighters, env.act_size, steps + 2).to(device)
    env.reset(seed=0)
    sync = torch.cuda.synchronize if torch.device(device).type == "cuda" else (lambda: None)
    for a in acts[:2]:
        env.step(a)
    sync()
    t0 = time.perf_counter()
    for a in acts[2:]:
        env.step(a)
    sync()
    return steps * env.num_envs / (time.perf_counter() - t0)


def warp_main(args) -> dict[str, float]:
    """The warp backend's parity with classic MuJoCo and its env-step rate (module doc)."""
    from aip.warp_env import compare, toppling_actions

    torch.set_num_threads(1)
    warp, cpu = synthetic_arena("warp", 4, "cpu"), synthetic_arena("cpu", 4, "cpu")
    acts = toppling_actions(4, warp.num_fighters, warp.act_size, 100)
    runs = []
    for resync in (True, False):
        warp.reset(seed=1), cpu.reset(seed=1)
        runs.append(compare(cpu, warp, acts, resync))
    fast = synthetic_arena("warp", args.warp_envs, args.device)
    classic = synthetic_arena("cpu", args.warp_envs, "cpu", threads=args.threads)
    figures = {
        "warp_cpu_parity_max_dqpos": runs[0]["max_dqpos"],
        "warp_free_run_max_dqpos": runs[1]["max_dqpos"],
        "warp_flags_identical": float(all(r["first_flag_diff"] == -1 for r in runs)),
        "warp_env_steps_per_s": env_steps_per_s(fast, args.warp_steps, args.device),
        "classic_env_steps_per_s": env_steps_per_s(classic, args.warp_steps, "cpu"),
    }
    name = torch.cuda.get_device_name(args.device) if torch.device(args.device).type == "cuda" else "Warp's CPU device"
    print(f"warp_device: {args.device} ({name})")
    print(f"warp_envs: {args.warp_envs} (classic MuJoCo: {args.threads} threads)")
    for key, value in figures.items():
        print(f"{key}: {value:.2e}" if "dqpos" in key else f"{key}: {value:.0f}")
    return figures


def warp_train_main(args) -> dict[str, float]:
    """Whole training iterations of args.config on the warp backend (module doc)."""
    over = ["sim.backend=warp", f"run.device={args.device}", f"env.num_envs={args.warp_envs}", *args.set]
    cfg = load_config(args.config, over)
    torch.set_num_threads(cfg.run.torch_threads)
    agent = TrackerAgent(cfg) if cfg.run.kind == "tracker" else AIPAgent(cfg)
    agent.train_iteration()  # warm-up: kernels, graph capture, allocations, replay fill
    roll, train = [], []
    for _ in range(args.iters):
        m = agent.train_iteration()
        roll.append(m["perf/rollout_env_steps_per_s"])
        train.append(m["perf/env_steps_per_s"])
    name = torch.cuda.get_device_name(args.device) if torch.device(args.device).type == "cuda" else "Warp's CPU device"
    figures = {"warp_rollout_env_steps_per_s": float(np.median(roll)), "warp_train_env_steps_per_s": float(np.median(train))}
    print(f"config: {args.config}")
    print(f"warp_device: {args.device} ({name})")
    print(f"warp_envs: {args.warp_envs} x {cfg.ppo.horizon_steps} steps an iteration, {args.iters} timed")
    for key, value in figures.items():
        print(f"{key}: {value:.0f}")
    return figures


def main(argv=None) -> dict[str, float]:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--config", default="trainer/configs/shadowbox.toml")
    ap.add_argument(
        "--iters", type=int, default=3, help="timed training iterations (after one warm-up)"
    )
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument(
        "--profile", action="store_true", help="cProfile one rollout and print the top entries"
    )
    ap.add_argument("--backend", choices=("cpu", "warp"), default="cpu", help="'warp': the MuJoCo Warp backend's figures")
    ap.add_argument("--warp-envs", type=int, default=64, help="arena copies of the warp throughput figure")
    ap.add_argument("--warp-steps", type=int, default=20, help="timed policy steps of the warp throughput figure")
    ap.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu", help="device of the warp backend")
    ap.add_argument("--threads", type=int, default=1, help="threads of classic MuJoCo beside the warp figure")
    ap.add_argument("--warp-train", action="store_true", help="with --backend warp: time whole iterations of --config")
    args = ap.parse_args(argv)
    if args.warp_train and args.backend != "warp":
        ap.error("--warp-train needs --backend warp")
    if args.warp_train:
        return warp_train_main(args)
    if args.backend == "warp":
        return warp_main(args)

    cfg = load_config(args.config, args.set)
    torch.set_num_threads(cfg.run.torch_threads)
    agent = TrackerAgent(cfg) if cfg.run.kind == "tracker" else AIPAgent(cfg)
    arena = agent.env.arena if cfg.run.kind == "tracker" else agent.env  # the ArenaEnv stepped
    agent.train_iteration()  # warm-up (allocations, replay fill)

    if args.profile:
        import cProfile
        import pstats

        prof = cProfile.Profile()
        prof.enable()
        agent.rollout()
        prof.disable()
        pstats.Stats(prof).sort_stats("tottime").print_stats(25)

    rec = Recorder(arena)
    roll_rates, train_rates = [], []
    for _ in range(args.iters):
        m = agent.train_iteration()
        roll_rates.append(m["perf/rollout_env_steps_per_s"])
        train_rates.append(m["perf/env_steps_per_s"])
    raw = raw_stepping(arena, rec.records)
    roll, train = float(np.median(roll_rates)), float(np.median(train_rates))
    figures = {
        "raw_env_steps_per_s": raw,
        "rollout_env_steps_per_s": roll,
        "train_env_steps_per_s": train,
        "rollout_over_raw": roll / raw,
        "train_over_raw": train / raw,
    }
    print(f"config: {args.config}")
    print(f"kind: {cfg.run.kind}")
    print(f"num_envs: {cfg.env.num_envs}")
    print(f"threads: {cfg.sim.num_threads} mujoco, {cfg.run.torch_threads} torch")
    print(f"pipeline_groups: {cfg.sim.pipeline_groups}")
    for name, value in figures.items():
        print(f"{name}: {value:.2f}" if name.endswith("_raw") else f"{name}: {value:.0f}")
    return figures


if __name__ == "__main__":
    main()
