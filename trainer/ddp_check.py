"""Several ranks train as one process on the union of their batches (aip.distributed): a check.

    python trainer/ddp_check.py [--kind aip|tracker|both] [--ranks 2]

Starts `--ranks` gloo processes on the CPU with the variables torchrun sets (so that they join
through the same `Ranks.start` as train.py), each an agent of a small config with its own arena
copies and seed. Every rank runs one training iteration (rollout, discriminator steps, MAPPO
epochs, normalisers) and records what its updates were given. Rank 0 then repeats the update in
one process, from the same starting state, on the union of the ranks' batches:

- each discriminator step on the union of the ranks' real and fake minibatches of that step;
- the PPO epochs on the concatenated batch (rank order), with minibatch k of an epoch the union
  of the ranks' minibatches k of that epoch: each rank shuffles its own rows, so a single
  process on the union only makes the same steps with that partition of the union's rows,
  which is what `aip.ppo.minibatch_indices` is made to return for the repeat;
- the observation normalisers on the union of the rollouts.

Prints `name: value` lines (per agent kind, and the largest over the kinds):
    ddp_update_max_diff       max |rank 0 after the update - the union's update| over every
                              weight, normaliser statistic and optimiser moment (Adam's
                              moments are compared too: its first step is blind to the scale
                              of a gradient); goal <= 1e-5
    ddp_ranks_max_diff        max difference between the ranks' networks, optimisers and
                              replay buffers after the update (they must stay equal)
    ddp_unsynced_diff         the same update on rank 0's batch alone against the union's, max
                              over the networks' weights: how far apart the weights of ranks
                              that did not combine would be (so that the first figure can fail)
"""

from __future__ import annotations

import argparse
import copy
import os
import socket
import sys
from contextlib import contextmanager
from dataclasses import fields, is_dataclass, replace
from pathlib import Path

import torch
import torch.multiprocessing as mp

TRAINER = Path(__file__).resolve().parent
sys.path.insert(0, str(TRAINER))

import aip.agent  # noqa: E402  (the trainer's folder first on sys.path, as for train.py)
import aip.ppo  # noqa: E402
import aip.tracker.agent  # noqa: E402
from aip.config import load_config  # noqa: E402
from aip.distributed import SINGLE, Ranks  # noqa: E402

# small agents: a few arena copies, small networks, step sizes large enough that a wrong
# combination shows well above the goal; partners in the AIP run, so that the ranks' counts of
# their fighters' own rows differ (the weighting of aip.distributed.Ranks.share matters)
SMALL = [
    "env.data_source=synthetic",
    "env.num_envs=4",
    "sim.num_threads=1",
    "ppo.horizon_steps=8",
    "ppo.epochs=2",
    "ppo.minibatches=2",
    "ppo.actor_hidden=[32, 32]",
    "ppo.critic_hidden=[32, 32]",
    "ppo.actor_lr=1e-3",
    "ppo.critic_lr=1e-3",
    "run.progress_bar=false",
]
CONFIGS = {
    "aip": (
        TRAINER / "configs" / "smoke.toml",
        SMALL + ["env.partner_frac=0.5", "disc.hidden=[32, 32]", "disc.lr=1e-3",
                 "disc.batch_size=32", "disc.updates_per_iter=2"],
    ),  # fmt: skip
    "tracker": (TRAINER / "configs" / "smoke_tracker.toml", SMALL),
}
GOAL = 1e-5


def make_agent(kind: str, ranks: Ranks):
    path, overrides = CONFIGS[kind]
    cfg = load_config(path, overrides)
    if kind == "tracker":
        return aip.tracker.agent.TrackerAgent(cfg, ranks=ranks)
    return aip.agent.AIPAgent(cfg, ranks=ranks)


# ---------------------------------------------------------------------------------------------
# What a rank's update is given
# ---------------------------------------------------------------------------------------------


@contextmanager
def recording(agent):
    """Records the inputs of the agent's updates into a dict: discriminator steps (index,
    real, fake), the PPO batch and call, each epoch's minibatch partition, the rollout the
    normalisers took in."""
    rec = {"disc": [], "parts": [], "ppo_args": None, "batch": None, "roll": None}
    ppo_update, minibatch_indices = aip.ppo.ppo_update, aip.ppo.minibatch_indices
    disc_step, update_normalizers = getattr(agent, "disc_step", None), agent.update_normalizers
    discs = getattr(agent, "disc_int", []) + ([agent.disc_common] if hasattr(agent, "disc_common") else [])

    def ppo_spy(*args):
        rec["ppo_args"] = args
        rec["batch"] = {k: v.clone() for k, v in args[5].items()}
        return ppo_update(*args)

    def parts_spy(*args):
        parts = minibatch_indices(*args)
        rec["parts"].append([p.clone() for p in parts])
        return parts

    def disc_spy(disc, opt, real, fake):
        rec["disc"].append((next(k for k, m in enumerate(discs) if m is disc), real.clone(), fake.clone()))
        return disc_step(disc, opt, real, fake)

    def norm_spy(roll):
        rec["roll"] = copy.deepcopy(roll)
        return update_normalizers(roll)

    module = aip.tracker.agent if isinstance(agent, aip.tracker.agent.TrackerAgent) else aip.agent
    module.ppo_update, aip.ppo.minibatch_indices = ppo_spy, parts_spy
    agent.update_normalizers = norm_spy
    if disc_step is not None:
        agent.disc_step = disc_spy
    try:
        yield rec
    finally:
        module.ppo_update, aip.ppo.minibatch_indices = ppo_update, minibatch_indices
        del agent.update_normalizers
        if disc_step is not None:
            del agent.disc_step


def _portable(rec: dict) -> dict:
    """What rank 0 needs of another rank's record (its batches, not its modules)."""
    return {k: v for k, v in rec.items() if k != "ppo_args"}


# ---------------------------------------------------------------------------------------------
# The union's update, in one process
# ---------------------------------------------------------------------------------------------


def _cat_rolls(rolls: list):
    """The rollouts of the ranks as one, their arena copies side by side (axis 1)."""
    first = rolls[0]
    if first is None:  # a part this route does not fill (the commanded route's decides)
        return None
    if isinstance(first, torch.Tensor):
        return torch.cat(rolls, dim=1)
    if isinstance(first, list):
        return [_cat_rolls(list(xs)) for xs in zip(*rolls)]
    if isinstance(first, dict):
        return {k: _cat_rolls([r[k] for r in rolls]) for k in first}
    if is_dataclass(first):
        return replace(first, **{f.name: _cat_rolls([getattr(r, f.name) for r in rolls]) for f in fields(first)})
    raise TypeError(f"rollout part of type {type(first).__name__}")


def union_update(agent, before: dict, recs: list[dict], ppo_args: tuple) -> dict:
    """Rank 0's agent put back to `before`, then updated in one process (no ranks) on the union
    of the records' batches; its state after."""
    agent.load_state_dict(copy.deepcopy(before))
    ranks, agent.ranks = agent.ranks, SINGLE
    discs = getattr(agent, "disc_int", []) + ([agent.disc_common] if hasattr(agent, "disc_common") else [])
    opts = getattr(agent, "disc_opts", [])
    try:
        for steps in zip(*(r["disc"] for r in recs)):
            k = steps[0][0]
            agent.disc_step(discs[k], opts[k], torch.cat([s[1] for s in steps]), torch.cat([s[2] for s in steps]))

        batch = {k: torch.cat([r["batch"][k] for r in recs]) for k in recs[0]["batch"]}
        offsets = torch.cumsum(torch.tensor([0] + [len(r["batch"]["obs"]) for r in recs[:-1]]), 0)
        epochs = [
            [torch.cat([r["parts"][e][k] + int(o) for r, o in zip(recs, offsets)]) for k in range(len(recs[0]["parts"][e]))]
            for e in range(len(recs[0]["parts"]))
        ]
        partitions = iter(epochs)
        minibatch_indices = aip.ppo.minibatch_indices
        aip.ppo.minibatch_indices = lambda *_: next(partitions)
        try:
            aip.ppo.ppo_update(*ppo_args[:5], batch, *ppo_args[6:9], SINGLE)
        finally:
            aip.ppo.minibatch_indices = minibatch_indices
        agent.update_normalizers(_cat_rolls([r["roll"] for r in recs]))
    finally:
        agent.ranks = ranks
    return copy.deepcopy(agent.state_dict())


def trained_parts(state: dict, replay: bool = False) -> dict:
    """The networks, statistics and optimisers of a checkpoint state (and the replay buffers)."""
    skip = ("env", "rng", "policy", "config")
    return {k: v for k, v in state.items() if k not in skip and (replay or not k.startswith("replay"))}


def float_tensors(state, path: str = "") -> dict[str, torch.Tensor]:
    """The floating-point tensors of a nested state, by path (`actors[0].net.0.weight`)."""
    if isinstance(state, dict):
        return {k: v for key, x in state.items() for k, v in float_tensors(x, f"{path}.{key}").items()}
    if isinstance(state, (list, tuple)):
        return {k: v for i, x in enumerate(state) for k, v in float_tensors(x, f"{path}[{i}]").items()}
    if isinstance(state, torch.Tensor) and state.is_floating_point() and state.numel():
        return {path: state}
    return {}


def max_diff(a, b, only: str = "") -> float:
    """Largest absolute difference between the floating-point tensors of two nested states
    (those whose path holds `only`)."""
    ta, tb = float_tensors(a), float_tensors(b)
    if ta.keys() != tb.keys():
        raise ValueError(f"the states differ in their tensors: {sorted(ta.keys() ^ tb.keys())[:4]}")
    return max([float((x.double() - tb[k].double()).abs().max()) for k, x in ta.items() if only in k] + [0.0])


# ---------------------------------------------------------------------------------------------
# Ranks
# ---------------------------------------------------------------------------------------------


def check_kind(kind: str, ranks: Ranks) -> dict[str, float]:
    agent = make_agent(kind, ranks)
    ranks.broadcast_modules(agent.networks())  # as train.py starts a run
    before = copy.deepcopy(agent.state_dict())
    with recording(agent) as rec:
        agent.train_iteration()
    after = copy.deepcopy(agent.state_dict())
    recs = ranks.gather_object(_portable(rec))
    states = ranks.gather_object(trained_parts(after, replay=True))
    if not ranks.is_main:
        return {}
    union = union_update(agent, before, recs, rec["ppo_args"])
    alone = union_update(agent, before, recs[:1], rec["ppo_args"])
    return {
        f"ddp_update_max_diff/{kind}": max_diff(trained_parts(after), trained_parts(union)),
        f"ddp_ranks_max_diff/{kind}": max(max_diff(states[0], s) for s in states[1:]),
        f"ddp_unsynced_diff/{kind}": max_diff(trained_parts(alone), trained_parts(union), only=".net."),
    }


def check_kinds(kinds: list[str]) -> dict[str, float]:
    """One rank's part of the check (the figures on rank 0)."""
    torch.set_num_threads(1)
    ranks = Ranks.start()
    try:
        figures: dict[str, float] = {}
        for kind in kinds:
            figures.update(check_kind(kind, ranks))
        return figures
    finally:
        ranks.close()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _as_rank(rank: int, world_size: int, port: int, fn, args: tuple, queue) -> None:
    os.environ.update(
        RANK=str(rank), WORLD_SIZE=str(world_size), LOCAL_RANK=str(rank),
        MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port),
    )  # fmt: skip
    result = fn(*args)
    if rank == 0:
        queue.put(result)


def start_ranks(fn, args: tuple, world_size: int = 2):
    """fn(*args) in world_size new processes of this machine with the variables torchrun sets
    (fn joins them with Ranks.start); rank 0's result. fn must be importable by name."""
    ctx = mp.get_context("spawn")
    queue = ctx.SimpleQueue()
    mp.start_processes(_as_rank, (world_size, free_port(), fn, args, queue), nprocs=world_size, start_method="spawn")
    return queue.get()


def with_totals(figures: dict[str, float], kinds: list[str]) -> dict[str, float]:
    """The figures per kind and each one's largest over the kinds."""
    figures = dict(figures)
    for name in ("ddp_update_max_diff", "ddp_ranks_max_diff", "ddp_unsynced_diff"):
        figures[name] = max(figures[f"{name}/{k}"] for k in kinds)
    return figures


def run_check(kinds: list[str], world_size: int = 2) -> dict[str, float]:
    """The figures of the module doc, from world_size gloo processes on this machine."""
    return with_totals(start_ranks(check_kinds, (kinds,), world_size), kinds)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kind", choices=("aip", "tracker", "both"), default="both")
    ap.add_argument("--ranks", type=int, default=2, help="processes (>= 2)")
    args = ap.parse_args(argv)
    if args.ranks < 2:
        ap.error(f"--ranks {args.ranks}: give 2 or more (one process has nothing to combine)")
    kinds = ["aip", "tracker"] if args.kind == "both" else [args.kind]
    figures = run_check(kinds, args.ranks)
    for name, value in figures.items():
        print(f"{name}: {value:.3g}", flush=True)
    return 0 if figures["ddp_update_max_diff"] <= GOAL else 1


if __name__ == "__main__":
    sys.exit(main())
