#!/usr/bin/env python3
"""Ship a commanded run (the AI through the motor layer: docs/trainer.md "Commanded fighters")
as the demo's commanded watch pair, and commit-sized weights to continue it.

    python export/ship_commanded.py runs/<commanded run>/checkpoint.pt [--policy runs/<run>/policy_<iter>.pt]
        [--dest demo_project/policies/commanded] [--weights trainer/weights/commanded] [--bouts 32] [--seconds 60]

1. exports the checkpoint's policies (or the --policy snapshot of the same run) with
   export/export_onnx.py into runs/<run>/export/commanded/: red_commander.onnx and
   blue_commander.onnx, parity checked;
2. exports the tracker they were trained with (their `aip/tracker`) beside them as tracker.onnx,
   parity checked, so that the pair plays in the game on the motor layer it learned on;
3. measures the pair's watch figures, and red's spar figures against the tracked player, from
   the demo's start (aip.bout_figures, the figures and rules of `make bench`) into
   evaluation.json;
4. replaces, in DEST: the two commanders, tracker.onnx, parity/, evaluation.json and README.md;
   in WEIGHTS: checkpoint.pt (the actors with their normalisers, critic, value normaliser,
   discriminators and the policy payload; no optimiser, replay buffer or simulator state: a new
   machine continues with `train.py --config WEIGHTS/config.toml --init-from
   WEIGHTS/checkpoint.pt`), with --policy of an earlier iteration also policy.pt (the shipped
   actors, for `--init-actors WEIGHTS/policy.pt`), config.toml, training.json and README.md.
   Every replaced file is printed; nothing changes unless every step succeeds.

The demo watches DEST with `-- --watch-pair=res://policies/commanded` (docs/demo.md).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "trainer"))
sys.path.insert(0, str(REPO / "export"))

from ship_tracker import shown, training_time  # noqa: E402

import export_onnx as ex  # noqa: E402
from aip import cli, names  # noqa: E402
from aip.runlog import atomic_save, load_checkpoint  # noqa: E402

DEFAULT_DEST = REPO / "demo_project" / "policies" / "commanded"
DEFAULT_WEIGHTS = REPO / "trainer" / "weights" / "commanded"
KEEP = ("format", "run_id", "iteration", "env_steps", "config", "config_hash", "arena_sha256",
        "actors", "critic", "value_norm", "disc_int", "disc_common", "policy")  # fmt: skip
COMMANDERS = tuple(f"{n}_commander.onnx" for n in names.FIGHTERS)


def watch_figures(pair_dir: Path, bouts: int, seconds: float, seed: int = 0) -> dict:
    """The watch figures of the commanded pair in pair_dir (make bench's, trainer/bout_bench.py)."""
    from aip import bout_figures as bf
    from aip.motion import dataset

    commanders = [bf.OnnxCommander(pair_dir / n) for n in COMMANDERS]
    pair_env = bf.commanded_env(commanders, bouts, seconds)
    data = bf.data_figures(dataset.load_pair_set(), None)
    data_self = bf.data_self_features(30.0)
    w = bf.figures(bf.run_bouts(pair_env, dict(enumerate(commanders)), seed), data_self)
    env = bf.make_env(bouts, seconds)
    stand = bf.figures(bf.run_bouts(env, {0: bf.Standing(env), 1: bf.Standing(env)}, seed), data_self)
    out = {"pair": w, "standing": stand, "data": data, "lines": bf.watch_lines(w, stand, data),
           "tracker": pair_env.cfg.env.fighter_tracker, "bouts": bouts, "seconds": seconds, "seed": seed}
    # red's commander as the spar AI against the player's tracked boxer (make bench's spar_ai_*)
    red = commanders[0]
    per = bf.spar_figures(red, lambda player: bf.commanded_env([red], bouts, seconds, player), seed)
    out["spar"] = per
    out["spar_lines"] = bf.spar_lines(per, data, "red_commander.onnx")
    return out


def readme(info: dict, policy_payload: dict, figures: dict, weights: Path) -> str:
    lines = "\n".join(f"    {line}" for line in figures["lines"])
    spar = "\n".join(f"    {line}" for line in figures["spar_lines"])
    from_shipped = "" if policy_payload.get("iteration") == info["iteration"] else f"""
or from the shipped actors (iteration {policy_payload.get('iteration')}, `policy.pt` beside the checkpoint) with that
checkpoint's critic and discriminators:

    .venv/bin/python trainer/train.py --config {shown(weights / 'config.toml')} --init-from {shown(weights / 'checkpoint.pt')} --init-actors {shown(weights / 'policy.pt')} --set run.runs_dir=runs
"""
    committed = " while its clip player plays the guard, so that a move it chose plays to its end" if (
        policy_payload["action_mapping"].get("commit_moves")) else ""
    return f"""# The commanded watch pair (the AI through the motor layer)

Run `{policy_payload.get('run_id')}`, iteration {policy_payload.get('iteration')} ({policy_payload.get('env_steps')} env
steps); the weights to continue it are those of iteration {info['iteration']}, with the runs it started from
({'; '.join(info['lineage'])}): {info['env_steps']} env steps, {info['train_hours']:.2f} h of training on a
2-core machine. Each boxer's commander (`red_commander.onnx`, `blue_commander.onnx`) chooses the next command of its
clip player every {policy_payload['action_mapping']['decision_steps']} policy steps{committed} (the argmax of its logits) and
`tracker.onnx`, the tracker it was trained with (`{shown(Path(figures['tracker']))}`), moves the boxer along the clip.

Watch it: `godot --path demo_project -- --watch-pair=res://policies/commanded`; spar its red:
`-- --mode=spar --spar-ai=res://policies/commanded/red_commander.onnx --player-drive=tracked`
(docs/demo.md). Continue it with the run's own config (its tracker and clip library included):

    .venv/bin/python trainer/train.py --config {shown(weights / 'config.toml')} --init-from {shown(weights / 'checkpoint.pt')} --set run.runs_dir=runs
{from_shipped}
Watch figures from the demo's start ({figures['bouts']} bouts of {figures['seconds']:g} s, `trainer/bout_bench.py
--commanders demo_project/policies/commanded`; `make bench` prints the shipped pair's as `watch_*`):

{lines}

Red's commander as the spar AI against the player's boxer on the same tracker (the demo's script, a
random player, a pressing player; {figures['bouts']} bouts of {figures['seconds']:g} s each, `trainer/bout_bench.py
--spar-commander demo_project/policies/commanded/red_commander.onnx`):

{spar}
"""


def ship(checkpoint: Path, policy: Path | None, dest: Path, weights: Path, bouts: int, seconds: float) -> list[str]:
    state = load_checkpoint(checkpoint)
    payload = state.get("policy", {})
    if payload.get("drive") != "commanded":
        raise cli.UserError(f"{checkpoint}: not a commanded run's checkpoint (drive {payload.get('drive', 'policy')!r}; "
                            "the PD-target pair ships with make ship)")
    source = policy or checkpoint
    snap = ex.load_payload(source)
    if snap.get("run_id") != payload.get("run_id"):
        raise cli.UserError(f"--policy {policy}: run {snap.get('run_id')}, the checkpoint's is {payload.get('run_id')}")
    run_dir = checkpoint.parent
    out = run_dir / "export" / "commanded"
    report = ex.export(source, out, None, 64, False)
    if not report["parity_ok"]:
        raise RuntimeError(f"commander parity failed ({report['torch_vs_onnxruntime_max_abs_diff']}): nothing shipped")
    tracker_pt = Path(snap["action_mapping"]["tracker"])
    tracker_pt = tracker_pt if tracker_pt.is_absolute() else REPO / tracker_pt
    with tempfile.TemporaryDirectory() as tmp:
        t_report = ex.export(tracker_pt, Path(tmp) / "tracker", None, 64, False)
        if not t_report["parity_ok"]:
            raise RuntimeError(f"tracker parity failed ({t_report['torch_vs_onnxruntime_max_abs_diff']}): nothing shipped")
        shutil.copyfile(Path(tmp) / "tracker" / "tracker.onnx", out / "tracker.onnx")
        for name in ("tracker_states.txt", "tracker_rollout.txt"):
            shutil.copyfile(Path(tmp) / "tracker" / "parity" / name, out / "parity" / name)
    figures = watch_figures(out, bouts, seconds)
    (out / "evaluation.json").write_text(json.dumps(figures, indent=2, default=float) + "\n")
    info = training_time(run_dir, int(state["iteration"]))

    replaced = []
    dest.mkdir(parents=True, exist_ok=True)
    weights.mkdir(parents=True, exist_ok=True)
    if (dest / "parity").exists():
        shutil.rmtree(dest / "parity")
    shutil.copytree(out / "parity", dest / "parity")
    replaced.append(str(dest / "parity") + "/")
    for name in (*COMMANDERS, "tracker.onnx", "evaluation.json"):
        shutil.copyfile(out / name, dest / name)
        replaced.append(str(dest / name))
    (dest / "README.md").write_text(readme(info, snap, figures, weights))
    shutil.copyfile(run_dir / "config.toml", weights / "config.toml")
    atomic_save({k: state[k] for k in KEEP}, weights / "checkpoint.pt")
    # the shipped actors beside a later checkpoint (--init-actors); none when they are its own
    if int(snap.get("iteration", -1)) != int(state["iteration"]):
        atomic_save(snap, weights / "policy.pt")
        replaced.append(str(weights / "policy.pt"))
    elif (weights / "policy.pt").exists():
        (weights / "policy.pt").unlink()
        replaced.append(str(weights / "policy.pt") + " (removed)")
    (weights / "training.json").write_text(json.dumps(info, indent=2) + "\n")
    (weights / "README.md").write_text(readme(info, snap, figures, weights))
    replaced += [str(dest / "README.md")] + [str(weights / n) for n in ("config.toml", "checkpoint.pt", "training.json", "README.md")]
    return replaced


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--policy", type=Path, default=None, help="ship this snapshot of the run (policy_<iter>.pt) instead")
    ap.add_argument("--dest", type=Path, default=DEFAULT_DEST)
    ap.add_argument("--weights", type=Path, default=DEFAULT_WEIGHTS)
    ap.add_argument("--bouts", type=int, default=32)
    ap.add_argument("--seconds", type=float, default=60.0)
    args = ap.parse_args(argv)
    for line in ship(args.checkpoint, args.policy, args.dest, args.weights, args.bouts, args.seconds):
        print(f"replaced: {line}")
    return 0


if __name__ == "__main__":
    sys.exit(cli.run(main))
