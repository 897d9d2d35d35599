#!/usr/bin/env python3
"""Ship a training run's fighter policies to the demo: `make ship CHECKPOINT=...`.

    python export/ship.py runs/<run>/checkpoint.pt [--dest demo_project/policies] [--episodes 32]

1. exports the checkpoint (or a policy snapshot of the run, policy_<iter>.pt) with
   export/export_onnx.py into the run's own folder (runs/<run>/export/), parity checked;
2. evaluates that very snapshot with trainer/evaluate.py (runs/<run>/export/eval/);
3. replaces, in DEST, red.onnx, blue.onnx, parity/, evaluation.json (the evaluation's report)
   and README.md (written from the run's run.json, the models' metadata and the evaluation),
   and prints every file it replaced. Nothing in DEST changes unless all three steps succeed;
   anything else in DEST (spar mode's spar/) is left alone.

The tests that read the shipped files (tests/python/test_shipped_assets.py, test_export.py's
parity replay, test_demo.py's watch-mode check against evaluation.json) then hold for the new
pair. Exit status: 0 shipped, 1 parity failed (nothing replaced), 2 a mistake in the input.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

import onnx

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "trainer"))
sys.path.insert(0, str(REPO / "export"))

import export_onnx as ex  # noqa: E402
from aip import cli  # noqa: E402
from aip.runlog import atomic_save, load_checkpoint  # noqa: E402

DEFAULT_DEST = REPO / "demo_project" / "policies"
class ParityFailed(Exception):
    """The exported graphs do not reproduce torch: nothing shipped."""


SHIPPED = ("red.onnx", "blue.onnx", "parity/states.txt", "parity/rollout.txt")


def policy_file(checkpoint: Path, payload: dict, export_dir: Path) -> Path:
    """A policy file evaluate.py can read for exactly this snapshot: the given file if it is one
    (policy.pt, policy_<iter>.pt), else the checkpoint's payload saved beside the export."""
    if load_checkpoint(checkpoint).get("format") == payload["format"]:
        return checkpoint
    path = export_dir / f"policy_{int(payload['iteration']):06d}.pt"
    atomic_save(payload, path)
    return path


def lineage(run_dir: Path) -> list[str]:
    """run ids from this run back through the --init-from checkpoints its run.json files name."""
    out, seen = [], set()
    while run_dir and run_dir.name not in seen:
        seen.add(run_dir.name)
        info_path = run_dir / "run.json"
        info = json.loads(info_path.read_text()) if info_path.is_file() else {}
        origin = info.get("init_from")
        if not origin:
            break
        out.append(f"`{origin.get('run_id', '?')}` iteration {origin.get('iteration', '?')}")
        run_dir = Path(origin["checkpoint"]).parent
    return out


def licences(data_source: str) -> str:
    if data_source != "dataset":
        return f"trained on `{data_source}` clips (made up, no capture data)"
    from aip.motion import dataset

    found = []
    for clip, _ in dataset.load_single_set():
        licence, by = clip.meta.get("licence", "unknown"), clip.meta.get("attribution", "")
        text = by if licence in by else f"{by}, {licence}" if by else licence
        if text not in found:
            found.append(text)
    return "derived from clips of the motion datasets (`docs/motion_data.md`): " + "; ".join(
        f'"{t}"' for t in found
    )


def readme(meta: dict, info: dict, cfg: dict, report: dict, policy: Path, episodes: int,
           previous: str | None) -> str:
    """README.md of the shipped pair, from the run's files and the evaluation."""
    p, b, data = report["policy"], report["standing_baseline"], report["interaction_set"]
    ps, bs = p["demo_start"], b["demo_start"]
    env, ppo = cfg["env"], cfg["ppo"]
    tasks = [f"{k.removeprefix('task_w_')} ({v:g})" for k, v in env.items() if k.startswith("task_w_") and v]
    came = lineage(Path(info["_dir"]))
    d = info.get("data", {})
    rows = [
        ("run", f"`{meta['aip/run_id']}`, iteration {meta['aip/iteration']} (config hash "
                f"`{meta['aip/config_hash']}`, kind {info.get('kind', 'aip')})"),
        ("started from", ", from ".join(came) if came else "scratch (no `--init-from`)"),
        ("training", f"{int(meta['aip/env_steps']):,} environment steps in this run; actor MLP "
                     f"{ppo['actor_hidden']}; discriminator reward `{meta['aip/reward_form']}`; task terms "
                     f"{', '.join(tasks) if tasks else 'none'}"),
        ("data", f"{d.get('single_clips', '?')} single-actor clips ({d.get('single_seconds', 0):.1f} s), "
                 f"{d.get('pair_clips', '?')} pairs ({d.get('pair_seconds', 0):.1f} s); "
                 f"`env.data_source` = `{env['data_source']}`"),
        ("rates", f"physics step {float(meta['aip/sim_dt_s']):.6g} s, policy {float(meta['aip/policy_hz']):g} Hz"),
        ("arena", f"`arena_sha256` {meta['aip/arena_sha256'][:8]}…{meta['aip/arena_sha256'][-6:]} (the runtime "
                  f"refuses a policy exported for another arena)"),
        ("from the demo's start", f"{ps['copies']} copies at the stand keyframe, {ps['episode_s']:.1f} s each: "
                                  f"{ps['mean_time_standing_s']:.1f} s standing, falls in {ps['fall_frac']:.2f} of "
                                  f"them (standing still: {bs['mean_time_standing_s']:.1f} s), "
                                  f"{ps['hit_rate_per_min']:.1f} hits per fighter-minute"),
        ("from data states", f"fall rate {p['fall_rate']:.2f} (standing still {b['fall_rate']:.2f}), "
                             f"{p['mean_time_standing_s']:.1f} s standing (standing still "
                             f"{b['mean_time_standing_s']:.1f} s), {p['hit_rate_per_min']:.1f} hits per fighter-minute"),
        ("style", f"punching {p['attack_time_frac']:.3f} of the time (data {data['attack_time_frac']:.3f}); root "
                  f"distance {p['mean_distance_m']:.2f} m (data {data['mean_distance_m']:.2f} m); facing "
                  f"{p['mean_facing_deg']:.0f}° (data {data['mean_facing_deg']:.0f}°); style Fréchet distance "
                  f"{p['frechet_style']:.0f} (standing still {b['frechet_style']:.0f})"),
    ]
    table = "\n".join(f"| {k} | {v} |" for k, v in rows)
    replaced = f"\n\nThis pair replaced {previous}." if previous else ""
    return f"""# Shipped policies

`red.onnx` and `blue.onnx` are the two fighters' actors in watch mode (spar mode's red is
`spar/red.onnx`, see `spar/README.md`), shipped by `make ship CHECKPOINT=...` (`export/ship.py`:
`export/export_onnx.py`, then `trainer/evaluate.py` on the same snapshot) from our own training
run of `trainer/train.py`. `parity/` holds the exporter's fixtures (ctrl on interaction-set states
and a 2 s closed-loop bout) that the C++ and Godot tests replay
(`tests/python/test_export.py::test_shipped_policies_reproduce_their_parity_fixtures`).

| | |
| --- | --- |
{table}

`evaluation.json` is `trainer/evaluate.py`'s report of exactly this snapshot (`--policy
{policy.name} --episodes {episodes}`); the tests check that its run and iteration match the
models' metadata, and the watch-mode test requires both boxers to stay up for its 10 s when no
evaluated bout from the demo's start fell.

Licence: {licences(env['data_source'])}.

Read the metadata yourself:

```sh
.venv/bin/python -c "import onnx; m=onnx.load('demo_project/policies/red.onnx'); print({{p.key: p.value for p in m.metadata_props}})"
```{replaced}
"""


def model_meta(path: Path) -> dict[str, str]:
    return {p.key: p.value for p in onnx.load(str(path)).metadata_props}


def ship(checkpoint: Path, dest: Path, episodes: int, seed: int, n_states: int, synthetic: bool) -> list[str]:
    """Export, evaluate, then replace the shipped pair in dest; the lines saying what it replaced."""
    payload = ex.load_payload(checkpoint)
    if ex.POLICY_KINDS[payload["format"]] != "fighter":
        raise cli.UserError(f"{checkpoint}: a tracker checkpoint; make ship replaces the fighter policies "
                            f"(export a tracker with make export)")
    if payload.get("drive", "policy") != "policy":
        raise cli.UserError(f"{checkpoint}: a policy of env.fighter_drive = {payload['drive']!r}; make ship replaces "
                            f"the PD-target fighter pair (export a commander with make export)")
    run_dir = checkpoint.parent
    if not (run_dir / "config.toml").is_file():
        raise cli.UserError(f"{checkpoint}: not in a run folder (no config.toml beside it)")
    if not dest.is_dir():
        raise cli.UserError(f"--dest {dest}: no such folder")

    # 1. Export into the run's folder (the exporter prints nothing; its report says enough).
    export_dir = ex.default_out(checkpoint)
    report = ex.export(checkpoint, export_dir, None, n_states, synthetic)
    if not report["parity_ok"]:
        raise ParityFailed(f"parity failed (max |diff| {report['torch_vs_onnxruntime_max_abs_diff']}); "
                             f"nothing shipped: {report['models']}")
    # 2. Evaluate exactly that snapshot.
    import evaluate

    policy = policy_file(checkpoint, payload, export_dir)
    evaluation = evaluate.evaluate(run_dir, episodes, seed, export_dir / "eval", True, 0.0, policy)
    meta = model_meta(export_dir / "red.onnx")
    if (evaluation["run_id"], evaluation["iteration"]) != (meta["aip/run_id"], int(meta["aip/iteration"])):
        raise cli.UserError(f"the evaluation ({evaluation['run_id']} {evaluation['iteration']}) is not of the "
                            f"exported snapshot ({meta['aip/run_id']} {meta['aip/iteration']})")

    # 3. Stage everything beside dest, then replace file by file.
    previous = None
    if (dest / "evaluation.json").is_file():
        old = json.loads((dest / "evaluation.json").read_text())
        previous = f"`{old.get('run_id')}` iteration {old.get('iteration')}"
    import tomllib

    info = json.loads((run_dir / "run.json").read_text()) | {"_dir": str(run_dir)}
    cfg = tomllib.loads((run_dir / "config.toml").read_text())
    staging = Path(tempfile.mkdtemp(prefix=".ship-", dir=dest))
    try:
        for name in SHIPPED:
            (staging / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(export_dir / name, staging / name)
        shutil.copy2(export_dir / "eval" / "eval.json", staging / "evaluation.json")
        (staging / "README.md").write_text(readme(meta, info, cfg, evaluation, policy, episodes, previous))
        return ex.install(staging, dest, replace_tracked=True)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint", type=Path, help="runs/<run>/checkpoint.pt, or a snapshot runs/<run>/policy_<iter>.pt")
    ap.add_argument("--dest", type=Path, default=DEFAULT_DEST, help="the shipped policies' folder")
    ap.add_argument("--episodes", type=int, default=32, help="arena copies of the evaluation")
    ap.add_argument("--seed", type=int, default=100_000, help="the evaluation's reset seed")
    ap.add_argument("--states", type=int, default=64, help="dataset states for the parity check")
    ap.add_argument("--synthetic-states", action="store_true", help="parity states near the stand keyframe")
    ap.add_argument("--debug", action="store_true", help="show the traceback of an error")
    args = ap.parse_args(argv)
    if args.episodes < 1 or args.states < 1:
        ap.error("--episodes and --states must be >= 1")
    try:
        lines = ship(args.checkpoint, args.dest, args.episodes, args.seed, args.states, args.synthetic_states)
    except ParityFailed as e:
        print(f"ship.py: {e}", file=sys.stderr)
        return 1
    for line in lines:
        print(line)
    print(f"shipped {args.checkpoint} to {args.dest}: red.onnx, blue.onnx, parity/, evaluation.json, README.md")
    return 0


if __name__ == "__main__":
    sys.exit(cli.run(main, errors=(ex.ExportError,)))
