"""Train two boxers with Adversarial Interaction Priors (AIP = AMP + MAGAIL + MAPPO), or the motor
layer they act through (`run.kind = "tracker"`, aip.tracker: one physics tracker for both boxers).

    python trainer/train.py --config trainer/configs/<name>.toml [--set key=value ...]
    python trainer/train.py --resume runs/<name>-<timestamp> [--set run.iterations=N]
    python trainer/train.py --config trainer/configs/<name>.toml --init-from runs/<run>/checkpoint.pt

A run folder runs/<name>-<timestamp>/ holds:
    config.toml      the resolved config (every field, with its doc)
    run.json         run id, config hash, arena sha256, reward form, data summary, start times
    checkpoint.pt    everything needed to resume exactly (written atomically)
    policy.pt        what the exporter needs (actors, normalisers, feature spec, action mapping)
    policy_<it>.pt   kept policy snapshots (run.snapshot_every_iters)
    metrics.jsonl    one JSON row of metrics per iteration
    tb/              TensorBoard scalars (reward/<term>/<fighter>, disc/<name>/acc_real, ...)

A resumed run continues from its last checkpoint with the RNG states, optimisers, replay
buffers, normalisers and simulator state it had: N iterations straight and N/2 + resume + N/2
give the same weights. On resume only `run.*` fields may be changed with --set.

--init-from starts a new run from another run's networks, normalisers, discriminators and
replay buffers (fine-tuning: the config may add task terms or change step sizes, not network
sizes or the arena); optimisers, simulator state and counters start fresh, and run.json records
which checkpoint it came from. --init-actors POLICY takes the actors (with their observation
normalisers) from a policy file instead, e.g. a snapshot policy_<iter>.pt of the same run, beside
the critic and discriminators of a later checkpoint.

Several processes (aip.distributed), each with its own arena copies and seed, train as one:

    torchrun --nproc_per_node=N trainer/train.py --config trainer/configs/<name>.toml

Rank 0 alone reads and writes the run folder (it hands the config and checkpoints to the other
ranks); its checkpoint.pt holds every rank's arena and generator state under "ranks", so that a
resume with as many processes continues every rank where it stopped.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import torch

from aip import cli
from aip.agent import AIPAgent
from aip.config import TrainConfig, load_config, write_config
from aip.distributed import SINGLE, Ranks
from aip.runlog import (
    CheckpointError,
    RunLog,
    atomic_save,
    atomic_write_text,
    check_checkpoint_file,
    load_checkpoint,
    new_run_dir,
    remove_stale_temporaries,
    repair_policy,
    save_checkpoint_pair,
)

# the figures of the closing summary, where the run's kind logs them
SUMMARY_FIGURES = (
    "episode/length_s",
    "episode/fall_rate",
    "reward/total/red",
    "reward/total/blue",
    "reward/total",
    "disc/common/acc_real",
    "disc/common/acc_fake",
    "tracking/pose_error_cm",
)


class Stopped(Exception):
    """Training stopped by a signal (SIGINT, SIGTERM) after its checkpoint was written."""

    def __init__(self, signum: int, agent):
        super().__init__(f"stopped by {signal.Signals(signum).name} at iteration {agent.iteration}")
        self.signum = signum
        self.agent = agent

    @property
    def exit_status(self) -> int:
        return 128 + self.signum  # 130 for SIGINT, 143 for SIGTERM, as a shell reports them


def parse_args(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--config", help="TOML config (trainer/configs/*.toml)")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override, e.g. ppo.actor_lr=1e-5",
    )
    ap.add_argument(
        "--resume", metavar="RUN_DIR", help="continue the run in RUN_DIR from its checkpoint"
    )
    ap.add_argument(
        "--init-from",
        metavar="CHECKPOINT",
        help="new run (--config) starting from the networks of another run's checkpoint.pt",
    )
    ap.add_argument(
        "--init-actors",
        metavar="POLICY",
        help="with --init-from: the actors from this policy file (a run's policy.pt or policy_<iter>.pt) instead",
    )
    ap.add_argument("--debug", action="store_true", help="show the traceback of an error")
    args = ap.parse_args(argv)
    if bool(args.config) == bool(args.resume):
        ap.error("give exactly one of --config or --resume")
    if args.init_from and not args.config:
        ap.error("--init-from starts a new run: give it with --config, not --resume")
    # (rank 0 of a torchrun run reads the file and hands it on: other machines need no copy)
    if args.init_from and os.environ.get("RANK", "0") == "0" and not Path(args.init_from).is_file():
        ap.error(f"--init-from {args.init_from}: no such file")
    if args.init_actors and not args.init_from:
        ap.error("--init-actors replaces the actors of --init-from: give both")
    if args.init_actors and os.environ.get("RANK", "0") == "0" and not Path(args.init_actors).is_file():
        ap.error(f"--init-actors {args.init_actors}: no such file")
    return args


def resolve(args: argparse.Namespace) -> tuple[TrainConfig, Path, bool, Init]:
    """The config, run folder, whether it resumes from a checkpoint, and --init-from (with
    --init-actors). A run folder without a checkpoint (stopped before its first iteration ended)
    starts again in the same folder, from its config.toml (and the --init-from its run.json names)."""
    if not args.resume:
        cfg = load_config(args.config, args.set)
        if args.init_from:
            check_checkpoint_file(args.init_from)
        if args.init_actors:
            check_checkpoint_file(args.init_actors, "policy file")
        return cfg, new_run_dir(cfg.run.runs_dir, cfg.run.name), False, Init(args.init_from, args.init_actors)
    run_dir = Path(args.resume)
    if not (run_dir / "config.toml").is_file():
        raise cli.UserError(f"--resume {run_dir}: not a run folder (no config.toml in it)")
    saved = load_config(run_dir / "config.toml")
    cfg = load_config(run_dir / "config.toml", args.set)
    changed = [s for s in ("sim", "env", "disc", "ppo", "tracker") if getattr(saved, s) != getattr(cfg, s)]
    if changed:
        raise cli.UserError(
            f"--resume: only run.* may change, but --set changed section(s) {', '.join(changed)}"
        )
    if (run_dir / "checkpoint.pt").exists():
        return cfg, run_dir, True, Init()
    info = json.loads((run_dir / "run.json").read_text()) if (run_dir / "run.json").is_file() else {}
    init = info.get("init_from", {})
    print(f"{run_dir} has no checkpoint yet: starting it again from iteration 0", flush=True)
    return cfg, run_dir, False, Init(init.get("checkpoint"), init.get("actors_from"))


@dataclass(frozen=True)
class Init:
    """Where a new run's networks come from: --init-from's checkpoint, and --init-actors' policy
    file for the actors alone (None: none)."""

    checkpoint: str | None = None
    actors: str | None = None

    def record(self) -> dict:
        """run.json's init_from (how a restart without a checkpoint finds them again)."""
        return {"checkpoint": str(self.checkpoint)} | ({"actors_from": str(self.actors)} if self.actors else {})


def make_agent(cfg: TrainConfig, ranks: Ranks = SINGLE):
    """The agent of the config's run.kind: AIPAgent, or TrackerAgent for the motor layer."""
    if cfg.run.kind == "tracker":
        from aip.tracker.agent import TrackerAgent

        return TrackerAgent(cfg, ranks=ranks)
    return AIPAgent(cfg, ranks=ranks)


def save_checkpoint(agent, run_dir: Path, ranks: Ranks = SINGLE) -> None:
    """checkpoint.pt, then policy.pt: one consistent pair (runlog.save_checkpoint_pair), written
    by rank 0; with several ranks it also holds each rank's own state (`agent.local_state()`:
    arena copies and generators) as state["ranks"][rank]. Every rank calls it."""
    parts = ranks.gather_object(agent.local_state()) if ranks.distributed else None
    if not ranks.is_main:
        return
    state = agent.state_dict()
    if parts is not None:
        state["ranks"] = parts
    save_checkpoint_pair(state, run_dir)


def read_checkpoint(path: Path, world_size: int) -> dict:
    """The checkpoint at path, refused unless it was written by a run of world_size processes
    (each rank resumes its own arena copies)."""
    state = load_checkpoint(path)
    saved = len(state["ranks"]) if "ranks" in state else 1
    if saved != world_size:
        raise CheckpointError(
            f"checkpoint {path} was written by {saved} process(es) and this run has {world_size}: "
            f"resume it on {saved} (torchrun's --nnodes times --nproc_per_node; 1 is a plain python run)"
        )
    return state


def rank_view(state: dict, ranks: Ranks) -> dict:
    """The checkpoint as this rank resumes it: the shared parts, with its own arena and generators."""
    return {**state, **state["ranks"][ranks.rank]} if ranks.distributed else state


class _SignalStop:
    """While active, SIGINT and SIGTERM ask the training loop to stop after the iteration under
    way (it then writes its checkpoint); a second SIGINT stops at once without saving."""

    def __init__(self):
        self.signum: int | None = None
        self._previous = {}

    def _handle(self, signum, _frame):
        if self.signum is not None and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.signum = signum
        print(
            f"\n{signal.Signals(signum).name}: stopping after this iteration and saving the "
            "checkpoint (Ctrl-C again: quit without saving)",
            file=sys.stderr,
            flush=True,
        )

    def __enter__(self):
        for s in (signal.SIGINT, signal.SIGTERM):
            self._previous[s] = signal.signal(s, self._handle)
        return self

    def __exit__(self, *exc):
        for s, handler in self._previous.items():
            signal.signal(s, handler)


def train(
    cfg: TrainConfig, run_dir: Path, resume: bool, init_from: str | Init | None = None,
    ranks: Ranks = SINGLE,
) -> AIPAgent:
    """Train (or resume) to cfg.run.iterations; returns the agent (an AIPAgent or TrackerAgent).
    A checkpoint is written after the first iteration, every run.checkpoint_every_iters and at
    the end; SIGINT or SIGTERM (from the start on) writes one and raises Stopped. With several
    ranks every rank calls it; rank 0 alone logs, prints and writes."""
    main = ranks.is_main
    init = init_from if isinstance(init_from, Init) else Init(init_from)
    with _SignalStop() as stop:
        agent, start = _prepare(cfg, run_dir, resume, init, ranks)
        log = RunLog(run_dir, cfg.run.iterations, agent.iteration, cfg.run.progress_bar) if main else None
        if main and not cfg.run.progress_bar:
            print(f"run {run_dir} from iteration {agent.iteration} to {cfg.run.iterations}", flush=True)
        metrics: dict = {}
        saved_at = agent.iteration if resume else None
        signum = None

        def stopping() -> bool:  # a signal to any rank stops every rank after the same iteration
            nonlocal signum
            signum = ranks.max_int(stop.signum or 0) or None
            return signum is not None

        try:
            while agent.iteration < cfg.run.iterations and not stopping():
                metrics = agent.train_iteration()
                it = agent.iteration
                if log is not None:
                    log.log(it, agent.env_steps, metrics, write_tb=it % cfg.run.log_every_iters == 0)
                if it == 1 or it % cfg.run.checkpoint_every_iters == 0 or it == cfg.run.iterations:
                    save_checkpoint(agent, run_dir, ranks)
                    saved_at = it
                if main and cfg.run.snapshot_every_iters and it % cfg.run.snapshot_every_iters == 0:
                    atomic_save(agent.policy_payload(), run_dir / f"policy_{it:06d}.pt")
            if stopping() and saved_at != agent.iteration:
                save_checkpoint(agent, run_dir, ranks)
        finally:
            if log is not None:
                log.close()
    if main:
        print_summary(agent, run_dir, *start, metrics, signum)
    if signum is not None:
        raise Stopped(signum, agent)
    return agent


def _prepare(cfg: TrainConfig, run_dir: Path, resume: bool, init: Init, ranks: Ranks = SINGLE):
    """The agent, loaded from the checkpoint or started (from --init-from, or the warm start),
    with the run folder's config.toml and run.json written (by rank 0, which hands checkpoints
    to the other ranks); and (iteration, env steps, time) at the start of this session."""
    started = time.time()
    main = ranks.is_main
    torch.set_num_threads(cfg.run.torch_threads)
    info_path = run_dir / "run.json"
    if main:
        for stale in remove_stale_temporaries(run_dir):
            print(f"removed {stale} (left by a save that did not finish)", flush=True)
    if main and not resume:  # written first, so that a run stopped before its first checkpoint can restart
        write_config(cfg, run_dir / "config.toml")
        stub = {"run_id": run_dir.name, "config_hash": cfg.hash(), "command": sys.argv}
        if init.checkpoint:
            stub["init_from"] = init.record()
        atomic_write_text(json.dumps(stub, indent=2) + "\n", info_path)
    agent = make_agent(cfg, ranks)
    agent.run_id = run_dir.name
    info: dict = {}
    if resume:
        state = ranks.from_main(lambda: read_checkpoint(run_dir / "checkpoint.pt", ranks.world_size))
        try:
            agent.load_state_dict(rank_view(state, ranks))
        except (ValueError, KeyError) as e:
            raise CheckpointError(f"checkpoint {run_dir / 'checkpoint.pt'}: does not fit this run ({e})") from e
        if main and repair_policy(run_dir, state):
            print(f"policy.pt rewritten from checkpoint.pt (iteration {agent.iteration})", flush=True)
        del state
        if main:
            info = json.loads(info_path.read_text())
            info.setdefault("resumed_at", []).append(
                {"time": time.strftime("%Y-%m-%dT%H:%M:%S"), "iteration": agent.iteration}
            )
    else:
        info = {
            "run_id": run_dir.name,
            "config_hash": cfg.hash(),
            "arena_sha256": agent.arena_sha256,
            "reward_form": cfg.disc.reward_form,
            "device": str(agent.device),
            "kind": cfg.run.kind,
            "data": agent.data_summary,
            "feature_layout": agent.feature_layout(),
            "started_at": time.strftime("%Y-%m-%dT%H:%M:%S"),
            "command": sys.argv,
        }
        if ranks.distributed:
            info["world_size"] = ranks.world_size
        if init.checkpoint:
            init_from = init.checkpoint
            source = ranks.from_main(lambda: load_checkpoint(init_from))
            try:
                info["init_from"] = {**init.record(), **agent.load_weights(source)}
            except (ValueError, KeyError) as e:
                raise CheckpointError(f"--init-from {init_from}: {e}") from e
            del source
            if init.actors:
                policy = ranks.from_main(lambda: load_checkpoint(init.actors, "policy file"))
                try:
                    info["init_from"]["actors"] = agent.load_actors(policy)
                except (ValueError, KeyError) as e:
                    raise CheckpointError(f"--init-actors {init.actors}: {e}") from e
            # shipped weights carry their lineage beside them; keep it as it was, since a later
            # ship of this run replaces that file (export/ship_tracker.training_time)
            shipped = Path(init_from).parent / "training.json"
            if shipped.is_file():
                info["init_from"]["shipped_training"] = json.loads(shipped.read_text())
            if main:
                print(
                    f"networks from {init_from} (run {info['init_from']['run_id']}, "
                    f"iteration {info['init_from']['iteration']})"
                    + (f", actors from {init.actors}" if init.actors else ""),
                    flush=True,
                )
        elif cfg.ppo.bc_pretrain_iters and cfg.run.kind == "aip" and main:
            print(f"behaviour-cloning warm start: {cfg.ppo.bc_pretrain_iters} steps", flush=True)
            info["bc_pretrain"] = agent.pretrain_actors()
            print(f"  final loss {info['bc_pretrain']}", flush=True)
        # every rank from rank 0's networks (initialised from its own seed, warm-started there)
        ranks.broadcast_modules(agent.networks())
    if main:
        write_config(cfg, run_dir / "config.toml")
        atomic_write_text(json.dumps(info, indent=2) + "\n", info_path)
    return agent, (agent.iteration, agent.env_steps, started)


def print_summary(agent, run_dir: Path, start_iter: int, start_steps: int, started: float,
                  metrics: dict, signum: int | None) -> None:
    """What the session did, its last figures and the command to run next."""
    wall_s = time.time() - started
    steps = agent.env_steps - start_steps
    how = f"stopped by {signal.Signals(signum).name}" if signum else "finished"
    print(
        f"training {how}: iterations {start_iter} -> {agent.iteration}, {steps:,} env steps "
        f"({agent.env_steps:,} in all) in {wall_s / 60:.1f} min ({steps / max(wall_s, 1e-9):,.0f} env-steps/s)",
        flush=True,
    )
    shown = [f"{k} {metrics[k]:.3g}" for k in SUMMARY_FIGURES if isinstance(metrics.get(k), (int, float))]
    if shown:
        print("last iteration: " + ", ".join(shown))
    print(f"checkpoint: {run_dir / 'checkpoint.pt'} (iteration {agent.iteration}; policy.pt beside it)")
    world = agent.ranks.world_size
    if world > 1:  # a resume needs as many processes
        command = f"torchrun ... (as this run, {world} processes) trainer/train.py --resume {run_dir}"
    else:
        command = f"make train ARGS=\"--resume {run_dir}\""
    if signum or agent.iteration < agent.cfg.run.iterations:
        print(f"resume with: {command}")
    elif world > 1:
        print(f"resume for more: {command} --set run.iterations=N")
    else:
        print(f"resume for more: make train ARGS=\"--resume {run_dir} --set run.iterations=N\"")
    proposed = agent.cfg.run.kind == "aip" and agent.cfg.env.fighter_drive == "proposed"
    if proposed:
        print("export, ship: not yet (the runtime has no drive for proposed fighters)")
    else:
        print(f"export next:  make export CHECKPOINT={run_dir / 'checkpoint.pt'}   (ONNX into {run_dir / 'export'})")
    if agent.cfg.run.kind == "aip":
        print(f"evaluate:     .venv/bin/python trainer/evaluate.py {run_dir}")
        drive = agent.cfg.env.fighter_drive
        if not proposed:
            target = "ship-commanded" if drive == "commanded" else "ship"
            print(f"ship to the demo: make {target} CHECKPOINT={run_dir / 'checkpoint.pt'}")


def main(argv=None) -> int:
    args = parse_args(argv)
    ranks = Ranks.start()  # one process, or one of torchrun's
    try:
        cfg, run_dir, resume, init = ranks.from_main(lambda: resolve(args))
        if ranks.is_main:
            print(f"run dir: {run_dir}", flush=True)
        try:
            train(cfg, run_dir, resume, init, ranks)
        except Stopped as e:
            return e.exit_status
        return 0
    finally:
        ranks.close()


if __name__ == "__main__":
    sys.exit(cli.run(main))
