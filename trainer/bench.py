"""Benchmark of the training loop against raw batched MuJoCo stepping of the same arena.

    python trainer/bench.py [--config trainer/configs/shadowbox.toml] [--iters 3] [--set k=v ...]

Prints `name: value` lines:
    raw_env_steps_per_s        mujoco.batch.Batch.step(nstep=substeps) of num_envs arena copies,
                               from the training run's own reset states, no policy, no features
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


def raw_stepping(agent: AIPAgent, steps: int, episode_steps: int = 30) -> float:
    """env-steps/s of bare Batch stepping from the agent's reset distribution."""
    env = agent.env
    batch = mujoco.batch.Batch(env.model, env.num_envs, agent.cfg.sim.num_threads)
    qpos, qvel, ctrl = batch.bind("qpos"), batch.bind("qvel"), batch.bind("ctrl")
    elapsed, done = 0.0, 0
    while done < steps:
        q, v = env._sample_reset(env.num_envs)
        batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
        for f in range(env.num_fighters):
            qpos[:, env._qpos_idx[f]] = q[:, f]
            qvel[:, env._qvel_idx[f]] = v[:, f]
            mid = 0.5 * (env.layout.fighters[f].ctrl_low + env.layout.fighters[f].ctrl_high)
            ctrl[:, env._act_idx[f]] = mid
        batch.forward()
        n = min(episode_steps, steps - done)
        t0 = time.perf_counter()
        for _ in range(n):
            batch.step(nstep=env.substeps)
        elapsed += time.perf_counter() - t0
        done += n
    return steps * env.num_envs / elapsed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="trainer/configs/shadowbox.toml")
    ap.add_argument("--iters", type=int, default=3, help="timed training iterations (after one warm-up)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--profile", action="store_true", help="cProfile one rollout and print the top entries")
    args = ap.parse_args()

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

    roll_rates, train_rates, sim_share = [], [], []
    for _ in range(args.iters):
        m = agent.train_iteration()
        roll_rates.append(m["perf/rollout_env_steps_per_s"])
        train_rates.append(m["perf/env_steps_per_s"])
        sim_share.append(m["perf/sim_s"] / m["perf/rollout_s"])
    raw = raw_stepping(agent, steps=cfg.ppo.horizon_steps * args.iters)
    roll, train = float(np.median(roll_rates)), float(np.median(train_rates))
    print(f"config: {args.config}")
    print(f"num_envs: {cfg.env.num_envs}")
    print(f"threads: {cfg.sim.num_threads}")
    print(f"raw_env_steps_per_s: {raw:.0f}")
    print(f"rollout_env_steps_per_s: {roll:.0f}")
    print(f"train_env_steps_per_s: {train:.0f}")
    print(f"rollout_over_raw: {roll / raw:.2f}")
    print(f"train_over_raw: {train / raw:.2f}")
    print(f"sim_share_of_rollout: {float(np.median(sim_share)):.2f}")


if __name__ == "__main__":
    main()
