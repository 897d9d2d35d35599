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
which checkpoint it came from.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import torch

from aip.agent import AIPAgent
from aip.config import TrainConfig, load_config, write_config
from aip.runlog import RunLog, atomic_save, atomic_write_text, new_run_dir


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
    args = ap.parse_args(argv)
    if bool(args.config) == bool(args.resume):
        ap.error("give exactly one of --config or --resume")
    if args.init_from and not args.config:
        ap.error("--init-from starts a new run: give it with --config, not --resume")
    if args.init_from and not Path(args.init_from).is_file():
        ap.error(f"--init-from {args.init_from}: no such file")
    return args


def resolve(args: argparse.Namespace) -> tuple[TrainConfig, Path, bool]:
    """The config and run folder, new or resumed."""
    if args.resume:
        run_dir = Path(args.resume)
        if not (run_dir / "checkpoint.pt").exists():
            raise SystemExit(f"--resume {run_dir}: no checkpoint.pt in it")
        saved = load_config(run_dir / "config.toml")
        cfg = load_config(run_dir / "config.toml", args.set)
        changed = [s for s in ("sim", "env", "disc", "ppo", "tracker") if getattr(saved, s) != getattr(cfg, s)]
        if changed:
            raise SystemExit(
                f"--resume: only run.* may change, but --set changed section(s) {', '.join(changed)}"
            )
        return cfg, run_dir, True
    cfg = load_config(args.config, args.set)
    return cfg, new_run_dir(cfg.run.runs_dir, cfg.run.name), False


def make_agent(cfg: TrainConfig):
    """The agent of the config's run.kind: AIPAgent, or TrackerAgent for the motor layer."""
    if cfg.run.kind == "tracker":
        from aip.tracker.agent import TrackerAgent

        return TrackerAgent(cfg)
    return AIPAgent(cfg)


def save_checkpoint(agent, run_dir: Path) -> None:
    state = agent.state_dict()
    atomic_save(state["policy"], run_dir / "policy.pt")
    atomic_save(state, run_dir / "checkpoint.pt")


def train(
    cfg: TrainConfig, run_dir: Path, resume: bool, init_from: str | None = None
) -> AIPAgent:
    """Train (or resume) to cfg.run.iterations; returns the agent (an AIPAgent or TrackerAgent)."""
    torch.set_num_threads(cfg.run.torch_threads)
    agent = make_agent(cfg)
    agent.run_id = run_dir.name
    info_path = run_dir / "run.json"
    if resume:
        agent.load_state_dict(
            torch.load(run_dir / "checkpoint.pt", map_location="cpu", weights_only=False)
        )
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
        if init_from:
            source = torch.load(init_from, map_location="cpu", weights_only=False)
            info["init_from"] = {"checkpoint": str(init_from), **agent.load_weights(source)}
            del source
            print(
                f"networks from {init_from} (run {info['init_from']['run_id']}, "
                f"iteration {info['init_from']['iteration']})",
                flush=True,
            )
        elif cfg.ppo.bc_pretrain_iters and cfg.run.kind == "aip":
            print(f"behaviour-cloning warm start: {cfg.ppo.bc_pretrain_iters} steps", flush=True)
            info["bc_pretrain"] = agent.pretrain_actors()
            print(f"  final loss {info['bc_pretrain']}", flush=True)
    write_config(cfg, run_dir / "config.toml")
    atomic_write_text(json.dumps(info, indent=2) + "\n", info_path)

    log = RunLog(run_dir, cfg.run.iterations, agent.iteration, cfg.run.progress_bar)
    if not cfg.run.progress_bar:
        print(f"run {run_dir} from iteration {agent.iteration} to {cfg.run.iterations}", flush=True)
    try:
        while agent.iteration < cfg.run.iterations:
            metrics = agent.train_iteration()
            it = agent.iteration
            log.log(it, agent.env_steps, metrics, write_tb=it % cfg.run.log_every_iters == 0)
            if it % cfg.run.checkpoint_every_iters == 0 or it == cfg.run.iterations:
                save_checkpoint(agent, run_dir)
            if cfg.run.snapshot_every_iters and it % cfg.run.snapshot_every_iters == 0:
                atomic_save(agent.policy_payload(), run_dir / f"policy_{it:06d}.pt")
    finally:
        log.close()
    return agent


def main(argv=None) -> None:
    args = parse_args(argv)
    cfg, run_dir, resume = resolve(args)
    print(f"run dir: {run_dir}", flush=True)
    train(cfg, run_dir, resume, args.init_from)


if __name__ == "__main__":
    main()
