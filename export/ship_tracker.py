#!/usr/bin/env python3
"""Ship a tracker run (the motor layer) to the demo and commit-sized weights to continue it.

    python export/ship_tracker.py runs/<tracker run>/checkpoint.pt [--dest demo_project/policies]
                                  [--weights trainer/weights/tracker] [--trials 40]

1. exports the checkpoint with export/export_onnx.py into the run's folder
   (runs/<run>/export/tracker/), parity checked;
2. evaluates that snapshot (aip.tracker.evaluation: tracking, pushes, contact sheet) there;
3. replaces, in DEST: tracker.onnx, parity/tracker_states.txt, parity/tracker_rollout.txt and
   tracker_evaluation.json; in WEIGHTS: checkpoint.pt (actor, critic, value normaliser and the
   policy payload; no optimiser or simulator state: a new machine continues the run with
   `train.py --config trainer/configs/tracker.toml --init-from WEIGHTS/checkpoint.pt`),
   policy.pt, config.toml, training.json (steps and measured hours to this snapshot),
   tracking_sheet.png, curves.png and README.md. Every replaced file is printed. Nothing changes unless
   export and evaluation succeed.

`make bench` reads the shipped files: the tracker figures come from evaluating WEIGHTS, the
tracked-drive figures from `spar_bench --tracker DEST/tracker.onnx`.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # the contact sheet renders offscreen (software EGL works)

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "trainer"))
sys.path.insert(0, str(REPO / "export"))

import export_onnx as ex  # noqa: E402
from aip.runlog import atomic_save, load_checkpoint, read_metrics  # noqa: E402

DEFAULT_DEST = REPO / "demo_project" / "policies"
DEFAULT_WEIGHTS = REPO / "trainer" / "weights" / "tracker"
KEEP = ("format", "run_id", "iteration", "env_steps", "config", "config_hash", "arena_sha256",
        "actor", "critic", "value_norm", "policy")  # fmt: skip


def training_time(run_dir: Path, iteration: int) -> dict:
    """Env steps and measured hours (the iterations' own wall time) up to `iteration`, summed
    over the runs this one started from (`--init-from`, recorded in run.json)."""
    hours, steps, runs = 0.0, 0, []
    first = {"run_id": run_dir.name, "iteration": iteration}
    while run_dir is not None:
        rows = [r for r in read_metrics(run_dir) if r.get("iter", 0) <= iteration]
        hours += sum(float(r.get("perf/iteration_s", 0.0)) for r in rows) / 3600.0
        steps += int(rows[-1]["env_steps"]) if rows else 0
        info = run_dir / "run.json"
        parent = json.loads(info.read_text()).get("init_from") if info.is_file() else None
        actors = f" (started with the actors of {parent['actors_from']})" if parent and parent.get("actors_from") else ""
        runs.append(f"{run_dir.name} to iteration {iteration}{actors}")
        if not parent:
            break
        run_dir, iteration = Path(parent["checkpoint"]).parent, int(parent["iteration"])
        shipped = run_dir / "training.json"
        if not (run_dir / "metrics.jsonl").is_file() and ("shipped_training" in parent or shipped.is_file()):
            # weights shipped before (trainer/weights/tracker): their own lineage, as recorded when
            # the run started from them (run.json), else as the file beside them records it now
            before = parent.get("shipped_training") or json.loads(shipped.read_text())
            chain = {r.split(" to iteration")[0] for r in runs}
            if before.get("run_id") in chain:
                raise ValueError(
                    f"{shipped} records run {before['run_id']}, which this lineage already counts: the weights "
                    f"were shipped again from a run started from them; restore the {shipped.name} they had "
                    f"when {runs[0].split(' to iteration')[0]} started (git) and ship again")
            hours += float(before["train_hours"])
            steps += int(before["env_steps"])
            runs += [r if "(recorded in " in r else f"{r} (recorded in {shipped})" for r in before["lineage"]]
            break
        if not (run_dir / "metrics.jsonl").is_file():
            runs.append(f"{run_dir.name} (its metrics are not on this machine: not counted)")
            break
    return {
        **first,
        "env_steps": steps,
        "samples": 2 * steps,
        "train_hours": hours,
        "lineage": runs,
        "measured": "sum of perf/iteration_s in metrics.jsonl (collection + update) over the lineage, this machine kind",
    }


def commanded_row(report: dict) -> str:
    c = report.get("commanded")
    if not c:
        return ""
    return (f"| lost tracks per minute on the demo's script through the clip player (falls {c['falls']}, drifts "
            f"{c['drifts']} in {c['tracked_minutes']:.1f} min) | {c['lost_per_min']:.2f} | |\n") + runtime_row(report)


def runtime_row(report: dict) -> str:
    rt = report.get("runtime") or {}
    if not rt or "skipped" in rt:
        return ""
    from aip.tracker.evaluation import RUNTIME_PLAYERS

    players = ", ".join(f"{k} {rt[k]:.2f}" for k in RUNTIME_PLAYERS if k in rt)
    return (f"| the player's boxer alone in the runtime's core, falls per minute ({rt['seconds_per_player']:.0f} s "
            f"per player) | {players} | <= 0.5 |\n")


def shown(path: Path) -> str:
    """A path as the README shows it: relative to the repository when inside it."""
    path = Path(path).resolve()
    return str(path.relative_to(REPO)) if path.is_relative_to(REPO) else str(path)


def exported(dest: Path) -> str:
    path = Path(dest).resolve()
    if path.is_relative_to(REPO):
        return f"Exported as `{shown(path / 'tracker.onnx')}`"
    return "Not shipped to the demo (exported for its evaluation only)"


def readme(info: dict, report: dict, meta: dict, dest: Path, weights: Path) -> str:
    t, p, fa = report["tracking"], report["pushes"], report["falls"]
    return f"""# The tracker (motor layer): weights to continue its training

Run `{info['run_id']}`, iteration {info['iteration']}; with the runs it started from
({'; '.join(info['lineage'])}): {info['env_steps']} env steps ({info['samples']} samples: both boxers
track), {info['train_hours']:.2f} h of training on a 2-core machine. {exported(dest)} (sha256 of the arena
`{meta.get('aip/arena_sha256', '')[:16]}...`, reference offsets `{meta.get('aip/ref_offsets', '')}`).

Continue on any machine (fresh optimisers, same networks and normalisers):

    .venv/bin/python trainer/train.py --config {shown(weights / 'config.toml')} --init-from {shown(weights / 'checkpoint.pt')}

Figures of this snapshot (`trainer/evaluate.py {shown(weights)}`, docs/trainer.md "The tracker"):

| figure | value | goal |
| --- | --- | --- |
| body-position error, mean | {t['body_error_cm_mean']:.2f} cm | <= 5 |
| body-position error, p95 | {t['body_error_cm_p95']:.2f} cm | <= 12 |
| root drift, mean | {t['root_drift_cm_mean']:.2f} cm | |
| falls per minute, the set looped with the drift rule off ({fa['falls']} in {fa['tracked_minutes']:.2f} min) | {fa['falls_per_min']:.2f} | <= 0.5 |
| lost tracks per minute, the drift rule on (falls {t['falls']}, drifts {t['drifts']} in {t['tracked_minutes']:.2f} min) | {t['lost_per_min']:.2f} | |
| torso push survived by every direction in 90% of {p['trials_per_direction']} trials | {p['survived_ns']:g} N s | >= 25 |
{commanded_row(report)}
`tracking_sheet.png`: tracked (red) beside the reference played kinematically (blue);
`curves.png`: the run's learning curves to this snapshot.
"""


def ship(checkpoint: Path, dest: Path, weights: Path, trials: int, loops: int = 3, commanded_s: float = 60.0) -> list[str]:
    from aip.tracker import evaluation

    state = load_checkpoint(checkpoint)
    if state.get("format") != "aip.tracker_checkpoint/1":
        raise ValueError(f"{checkpoint}: not a tracker run's checkpoint.pt (format {state.get('format')!r})")
    run_dir = checkpoint.parent
    out = run_dir / "export" / "tracker"
    report = ex.export(checkpoint, out, None, 64, False)
    if not report["parity_ok"]:
        raise RuntimeError(f"parity failed ({report['torch_vs_onnxruntime_max_abs_diff']}): nothing shipped")
    policy = out / "policy.pt"
    atomic_save(state["policy"], policy)
    (out / "config.toml").write_bytes((run_dir / "config.toml").read_bytes())
    evaluation_report = evaluation.evaluate_run(out, out / "eval", policy, None, trials, loops=loops,
                                                commanded_s=commanded_s, runtime_s=commanded_s)
    evaluation.plot_curves(run_dir, out / "eval" / "curves.png")
    info = training_time(run_dir, int(state["iteration"]))
    meta = ex_meta(out / "tracker.onnx")

    replaced = []
    weights.mkdir(parents=True, exist_ok=True)
    (dest / "parity").mkdir(parents=True, exist_ok=True)
    copies = [
        (out / "tracker.onnx", dest / "tracker.onnx"),
        (out / "parity" / "tracker_states.txt", dest / "parity" / "tracker_states.txt"),
        (out / "parity" / "tracker_rollout.txt", dest / "parity" / "tracker_rollout.txt"),
        (out / "eval" / "eval.json", dest / "tracker_evaluation.json"),
        (policy, weights / "policy.pt"),
        (run_dir / "config.toml", weights / "config.toml"),
        (out / "eval" / "tracking_sheet.png", weights / "tracking_sheet.png"),
        (out / "eval" / "curves.png", weights / "curves.png"),
    ]
    for src, dst in copies:
        shutil.copyfile(src, dst)
        replaced.append(str(dst))
    atomic_save({k: state[k] for k in KEEP}, weights / "checkpoint.pt")
    (weights / "training.json").write_text(json.dumps(info, indent=2) + "\n")
    (weights / "README.md").write_text(readme(info, evaluation_report, meta, dest, weights))
    replaced += [str(weights / n) for n in ("checkpoint.pt", "training.json", "README.md")]
    return replaced


def ex_meta(path: Path) -> dict[str, str]:
    import onnx

    return {p.key: p.value for p in onnx.load(str(path)).metadata_props}


def main(argv: list[str] | None = None) -> int:
    from aip.tracker.evaluation import PUSH_TRIALS_PER_DIRECTION

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--dest", type=Path, default=DEFAULT_DEST)
    ap.add_argument("--weights", type=Path, default=DEFAULT_WEIGHTS)
    ap.add_argument("--trials", type=int, default=PUSH_TRIALS_PER_DIRECTION, help="push trials per direction")
    ap.add_argument("--loops", type=int, default=3, help="times the clip set is tracked")
    ap.add_argument("--commanded-s", type=float, default=60.0, help="seconds of commanded tracking")
    args = ap.parse_args(argv)
    try:
        replaced = ship(args.checkpoint, args.dest, args.weights, args.trials, args.loops, args.commanded_s)
    except (ValueError, FileNotFoundError, ex.ExportError) as e:
        print(f"ship_tracker: {e}", file=sys.stderr)
        return 2
    except RuntimeError as e:
        print(f"ship_tracker: {e}", file=sys.stderr)
        return 1
    for path in replaced:
        print(f"replaced: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
