"""Benchmark of the training loop against raw batched MuJoCo stepping of the same arena.

    python trainer/bench.py [--config trainer/configs/shadowbox.toml] [--iters 3] [--set k=v ...]

Prints `name: value` lines:
    raw_env_steps_per_s        mujoco.batch.Batch.step(nstep=substeps) of all num_envs arena
                               copies at once, replaying exactly the states and controls the
                               timed training iterations stepped (no policy, no features)
    rollout_env_steps_per_s    the training loop's collection phase (features, both actors, the
                               critic, the simulator, falls, resets, discriminator inputs)
    train_env_steps_per_s      whole iterations (collection + discriminator and PPO updates)
    rollout_over_raw           the goal ratio (>= 0.7)
    train_over_raw
One env step is one policy step (1 / policy_hz) of one arena copy holding both fighters.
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
    args = ap.parse_args(argv)

    cfg = load_config(args.config, args.set)
    torch.set_num_threads(cfg.run.torch_threads)
    agent = AIPAgent(cfg)
    agent.train_iteration()  # warm-up (allocations, replay fill)

    if args.profile:
        import cProfile
        import pstats

        prof = cProfile.Profile()
        prof.enable()
        agent.rollout()
        prof.disable()
        pstats.Stats(prof).sort_stats("tottime").print_stats(25)

    rec = Recorder(agent.env)
    roll_rates, train_rates = [], []
    for _ in range(args.iters):
        m = agent.train_iteration()
        roll_rates.append(m["perf/rollout_env_steps_per_s"])
        train_rates.append(m["perf/env_steps_per_s"])
    raw = raw_stepping(agent.env, rec.records)
    roll, train = float(np.median(roll_rates)), float(np.median(train_rates))
    figures = {
        "raw_env_steps_per_s": raw,
        "rollout_env_steps_per_s": roll,
        "train_env_steps_per_s": train,
        "rollout_over_raw": roll / raw,
        "train_over_raw": train / raw,
    }
    print(f"config: {args.config}")
    print(f"num_envs: {cfg.env.num_envs}")
    print(f"threads: {cfg.sim.num_threads} mujoco, {cfg.run.torch_threads} torch")
    print(f"pipeline_groups: {cfg.sim.pipeline_groups}")
    for name, value in figures.items():
        print(f"{name}: {value:.2f}" if name.endswith("_raw") else f"{name}: {value:.0f}")
    return figures


if __name__ == "__main__":
    main()
