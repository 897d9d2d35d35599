"""Evaluation of a tracker: how well it follows the clips, how often it loses them, how hard a
push it takes. `trainer/evaluate.py RUN_DIR` calls this for runs of `run.kind = "tracker"`.

    tracking    every clip of the library tracked from its first frame to its last, 3 times, each
                time beside other clips and from another start (5 min of the set), the two
                boxers 4 m apart, no pushes, the deterministic policy: body-position error (each
                body relative to its root, cm, mean and p95 over bodies and steps), root drift
                (cm), and lost tracks per minute: falls (a non-foot body on the floor) and drifts
                (a body farther than max_body_error_m from the reference); after either, the
                fighter restarts at the frame where it was lost, so the whole set is covered
    falls       the same tracking with the drift rule off, as the runtime plays a clip (nothing
                restarts a boxer that strays): falls per minute, a fallen fighter restarting at
                the frame where it fell. A drift restart would put a boxer back on its feet before
                it fell, so falls are not counted under the drift rule
    pushes      trials tracking drawn clip frames: 1 s in, one horizontal impulse on the torso
                over one policy step, from 8 directions, then 2 s more; survived = no fall (the
                drift rule is off here). The figure is the largest impulse of the ladder that every
                direction survives in at least 90% of its trials (and every smaller one too); 40
                trials a direction, so that no single trial decides it
    commanded   both boxers on the demo's script through the runtime's clip player (stand-keyframe
                start, blends, auto-face), 4 arenas x 60 s: lost tracks per minute (the trainer's
                counterpart of spar_bench's tracked_player_falls_per_min)
    runtime     the same policy exported to ONNX and run by the runtime's own core
                (build/<target>/spar_bench --player-only, where built): the player's boxer alone
                on the tracked drive under the demo's script, a random and the pressing player,
                4 x 60 s each: falls per minute (`make bench`'s tracked_player_falls_per_min)
    sheet       tracked (red) beside the reference played kinematically (blue, 1.2 m to its
                side), frames of a few clips, as a PNG contact sheet
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import mujoco
import numpy as np
import torch

from aip.tracker.env import TrackerEnv

REPO = Path(__file__).resolve().parents[3]
RUNTIME_PLAYERS = {"script": [], "random": ["--player", "random:1"], "pressing": ["--player", "pressing"]}
PUSH_LADDER_NS = (0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 50.0, 60.0)
PUSH_DIRECTIONS = 8
PUSH_SURVIVE_FRAC = 0.9
PUSH_TRIALS_PER_DIRECTION = 40
NO_DRIFT_RULE_M = 1e3
"""max_body_error_m where only falls end a track"""


def eval_env(agent, lib, num_envs: int, distance_m: float, max_body_error_m: float | None = None) -> TrackerEnv:
    cfg = copy.deepcopy(agent.cfg)
    cfg.env.num_envs = num_envs
    cfg.env.episode_s = 1e6  # clips end episodes, not the clock
    cfg.tracker.opponent_distance_m = [distance_m, distance_m]
    cfg.tracker.push_prob = 0.0
    cfg.tracker.start_qvel_noise = 0.0
    cfg.tracker.command_frac = 0.0  # the data clips only (track_commanded does the rest)
    if max_body_error_m is not None:
        cfg.tracker.max_body_error_m = max_body_error_m
    return TrackerEnv(cfg, agent.model, lib)


def act(agent, state) -> torch.Tensor:
    obs = agent.observe(state.raw, state.ref)
    return agent.act(obs, deterministic=True)[0].cpu()


# how a run's policy is judged: classic MuJoCo (the runtime's physics) whichever backend trained
# it, two copies, no distillation teachers
JUDGING_OVERRIDES = ["env.num_envs=2", "sim.backend=cpu", 'tracker.teacher_data=""', 'tracker.teacher_commanded=""']


def track_set(agent, lib=None, loops: int | tuple[int, ...] = 3, drift_rule: bool = True) -> dict:
    """Every clip `loops` times (or on the loops numbered in a tuple), start to end, each loop
    beside other clips and from its own start (see the module doc); without `drift_rule` only
    falls end a track."""
    lib = lib or agent.library
    parts = [_track_set_once(agent, lib, k, drift_rule) for k in (range(loops) if isinstance(loops, int) else loops)]
    steps = sum(p["steps"] for p in parts)
    err = np.concatenate([p["errors"] for p in parts]) * 100.0
    drift = np.concatenate([p["drifts"] for p in parts]) * 100.0
    falls, lost = sum(p["falls"] for p in parts), sum(p["lost"] for p in parts)
    by_clip = sum(p["lost_by_clip"] for p in parts)
    worst = np.argsort(-by_clip, kind="stable")
    minutes = steps / agent.cfg.sim.policy_hz / 60.0
    return {
        "clips": len(lib.names),
        "loops": loops,
        "tracked_minutes": minutes,
        "body_error_cm_mean": float(err.mean()),
        "body_error_cm_p95": float(np.percentile(err, 95)),
        "root_drift_cm_mean": float(drift.mean()),
        "root_drift_cm_p95": float(np.percentile(drift, 95)),
        "falls": falls,
        "drifts": lost,
        "falls_per_min": falls / minutes,
        "lost_per_min": (falls + lost) / minutes,
        # lost tracks (falls and drifts) of each clip that lost any, most first
        "lost_by_clip": {lib.names[c]: int(by_clip[c]) for c in worst if by_clip[c] > 0},
    }


def _track_set_once(agent, lib, loop: int, drift_rule: bool = True) -> dict:
    C = len(lib.names)
    N = math.ceil(C / 2)
    env = eval_env(agent, lib, N, 4.0, max_body_error_m=None if drift_rule else NO_DRIFT_RULE_M)
    state = env.reset(seed=loop)
    # fighter f of copy e plays clip 2e + f, turned by `loop` places (the last copy's blue
    # replays a clip if C is odd: not counted)
    clip = (2 * np.arange(N)[:, None] + np.arange(2)[None] + loop) % C
    counted = np.ones((N, 2), dtype=bool)
    counted[-1, 1] = C % 2 == 0
    start = lib.clip_start[clip]
    for f in (1, 0):
        env.reset_fighters(np.arange(N), np.full(N, f), start[:, f])
    state.raw, state.ref = env.arena.gather(), env.reference()
    finished = ~counted
    errors, drifts = [], []
    falls = lost = 0
    steps = 0
    by_clip = np.zeros(C, dtype=np.int64)
    while not finished.all():
        frame_next = env.frame.copy()
        frame_next += lib.remaining(frame_next.reshape(-1)).reshape(N, 2) > 0
        state = env.step(act(agent, state), state.ref)
        live = ~finished & ~state.sim_failed.numpy()[:, None]
        errors.append(state.body_error_m.numpy()[live].ravel())
        drifts.append(state.root_drift_m.numpy()[live])
        steps += int(live.sum())
        term = state.terminated.numpy() & live
        falls += int((term & state.fell.numpy()).sum())
        lost += int((term & ~state.fell.numpy()).sum())
        np.add.at(by_clip, clip[term], 1)
        ended = state.done.numpy()
        finished |= ended & ~term  # truncated: the clip is over
        # lost tracks restart where they were lost; finished ones replay their clip (ignored)
        again = np.argwhere(ended)
        if len(again):
            e, f = again[:, 0], again[:, 1]
            frames = np.where(term[e, f], np.minimum(frame_next[e, f], lib.clip_start[clip[e, f]]
                                                     + lib.clip_len[clip[e, f]] - 2), start[e, f])
            env.reset_fighters(e, f, frames)
            state.raw, state.ref = env.arena.gather(), env.reference()
    return {"steps": steps, "errors": np.concatenate(errors), "drifts": np.concatenate(drifts),
            "falls": falls, "lost": lost, "lost_by_clip": by_clip}


def _falls_only(r: dict) -> dict:
    keys = ("clips", "loops", "tracked_minutes", "falls", "falls_per_min", "lost_by_clip")
    return {k: r[k] for k in keys}


def track_commanded(agent, players=("script",), copies: int = 4, seconds: float = 60.0, seed: int = 3) -> dict:
    """Both boxers of `copies` arenas on command players (the player's boxer of spar mode: the
    stand keyframe, the clip player's blends and turns, auto-face), 2 m apart, no pushes, for
    `seconds`: lost tracks per minute (falls and drifts), each lost boxer restarting at once."""
    cfg = copy.deepcopy(agent.cfg)
    cfg.env.num_envs = copies
    cfg.env.episode_s = seconds + 1.0
    cfg.tracker.opponent_distance_m = [2.0, 2.0]
    cfg.tracker.push_prob = 0.0
    cfg.tracker.start_qvel_noise = 0.0
    cfg.tracker.command_frac = 1.0
    cfg.tracker.command_players = list(players)
    env = TrackerEnv(cfg, agent.model, agent.library)
    state = env.reset(seed=seed)
    steps = int(round(seconds * cfg.sim.policy_hz))
    falls = drifts = 0
    errors = []
    for _ in range(steps):
        state = env.step(act(agent, state), state.ref)
        live = ~state.sim_failed.numpy()[:, None]
        term = state.terminated.numpy() & live
        falls += int((term & state.fell.numpy()).sum())
        drifts += int((term & ~state.fell.numpy()).sum())
        errors.append(state.body_error_m.numpy()[np.broadcast_to(live, term.shape)].ravel())
    minutes = copies * 2 * seconds / 60.0
    err = np.concatenate(errors) * 100.0
    return {
        "players": list(players),
        "tracked_minutes": minutes,
        "falls": falls,
        "drifts": drifts,
        "lost_per_min": (falls + drifts) / minutes,
        "falls_per_min": falls / minutes,
        "body_error_cm_mean": float(err.mean()),
    }


def push_trials(agent, lib=None, trials_per_direction: int = PUSH_TRIALS_PER_DIRECTION, seed: int = 7) -> dict:
    """Survival per impulse and direction (see the module doc)."""
    lib = lib or agent.library
    hz, dt = agent.cfg.sim.policy_hz, agent.cfg.derived.policy_dt_s
    warm, after = round(1.0 * hz), round(2.0 * hz)
    n_trials = PUSH_DIRECTIONS * trials_per_direction
    N = n_trials // 2
    need = min(warm + after + 1, int(lib.clip_len.max()) - 1)
    ok = np.flatnonzero(lib.remaining(np.arange(lib.num_frames)) >= need)
    rng = np.random.default_rng(seed)
    frames = rng.choice(ok, (N, 2))
    direction = (np.arange(n_trials) % PUSH_DIRECTIONS).reshape(N, 2)
    angle = 2 * np.pi * direction / PUSH_DIRECTIONS
    table = {}
    for impulse in PUSH_LADDER_NS:
        env = eval_env(agent, lib, N, 4.0, max_body_error_m=NO_DRIFT_RULE_M)
        state = env.reset(seed=seed)
        for f in (1, 0):
            env.reset_fighters(np.arange(N), np.full(N, f), frames[:, f])
        state.raw, state.ref = env.arena.gather(), env.reference()
        # the push's direction is taken in the fighter's own heading frame at the push
        alive = np.ones((N, 2), dtype=bool)
        for t in range(warm + after):
            force = None
            if t == warm:
                heading = np.arctan2(*_heading_sin_cos(env.arena.qpos[:, env.arena._qpos_idx[:, 3:7]]))
                a = heading + angle
                force = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], -1) * (impulse / dt)
            state = env.step(act(agent, state), state.ref, torso_force=force)
            fell = (state.terminated.numpy() & state.fell.numpy()) | state.sim_failed.numpy()[:, None]
            alive &= ~fell
        per_dir = [float(alive.ravel()[direction.ravel() == k].mean()) for k in range(PUSH_DIRECTIONS)]
        table[f"{impulse:g}"] = per_dir
    survived = 0.0
    for impulse in PUSH_LADDER_NS:
        if min(table[f"{impulse:g}"]) < PUSH_SURVIVE_FRAC:
            break
        survived = impulse
    return {
        "survived_ns": survived,
        "ladder_ns": list(PUSH_LADDER_NS),
        "survival_by_direction": table,
        "trials_per_direction": trials_per_direction,
    }


def _heading_sin_cos(quat: np.ndarray):
    w, x, y, z = (quat[..., i] for i in range(4))
    return 2 * (x * y + w * z), 1 - 2 * (y * y + z * z)


def contact_sheet(agent, path: Path, lib=None, clips: int = 3, per_clip: int = 6, size=(240, 320)) -> Path:
    """Tracked (red) beside its reference (blue, kinematic, 1.2 m to the side): per_clip frames
    of the longest clips, one row each."""
    import imageio.v3 as iio

    lib = lib or agent.library
    order = np.argsort(-lib.clip_len)[: 2 * clips : 2]  # skip mirrors of the same clip
    env = eval_env(agent, lib, len(order), 4.0)
    state = env.reset(seed=0)
    env.reset_fighters(np.arange(len(order)), np.zeros(len(order), dtype=int), lib.clip_start[order])
    state.raw, state.ref = env.arena.gather(), env.reference()
    model = agent.model
    data = mujoco.MjData(model)
    renderer = mujoco.Renderer(model, *size)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance, cam.elevation = 3.6, -10.0
    T = int(lib.clip_len[order].min()) - 2
    picks = set(np.linspace(0, T - 1, per_clip).round().astype(int).tolist())
    rows = [[] for _ in order]
    a = env.arena
    for t in range(T):
        state = env.step(act(agent, state), state.ref)
        if t not in picks:
            continue
        ref = env.reference_now(np.arange(len(order))).qpos.reshape(len(order), 2, -1)[:, 0]
        for i in range(len(order)):
            a.batch.get_data(i, data)
            q = ref[i].copy()
            yaw = math.atan2(*_heading_sin_cos(q[3:7]))
            q[0] += 1.2 * math.sin(yaw)  # the ghost stands 1.2 m to the tracked boxer's right
            q[1] -= 1.2 * math.cos(yaw)
            data.qpos[a._qpos_idx[1]] = q
            data.qvel[a._qvel_idx[1]] = 0.0
            mujoco.mj_kinematics(model, data)
            mid = (data.qpos[a._qpos_idx[0][:3]] + q[:3]) / 2
            cam.lookat[:] = [mid[0], mid[1], 0.9]
            cam.azimuth = math.degrees(yaw) + 180.0
            renderer.update_scene(data, cam)
            rows[i].append(renderer.render().copy())
    renderer.close()
    sheet = np.concatenate([np.concatenate(r, 1) for r in rows], 0)
    iio.imwrite(path, sheet)
    return path


# ---------------------------------------------------------------------------------------------
# A run, or a clip a user brings
# ---------------------------------------------------------------------------------------------


def load_clip(path: Path, fps: float):
    """A clip file (.npz of aip.motion) or a BVH, imported and retargeted by the data package."""
    from aip.motion.clip import MotionClip

    if path.suffix == ".npz":
        return MotionClip.load(path)
    if path.suffix.lower() == ".bvh":
        from aip.motion import dataset

        entry = {"name": path.stem, "file": path.name, "format": "bvh"}
        return dataset.import_single(entry, path.parent, fps)
    raise ValueError(f"{path}: a clip must be an aip.motion .npz or a .bvh, not {path.suffix!r}")


CURVES = (
    ("reward/total", "reward per step"),
    ("episode/length_s", "episode length (s)"),
    ("episode/drift_rate", "episodes ended by drift"),
    ("tracking/pose_error_cm", "body-position error (cm)"),
    ("tracking/root_drift_cm", "root drift (cm)"),
    ("ppo/tracker/approx_kl", "PPO approx. KL"),
)


def plot_curves(run_dir: Path, path: Path, smooth: int = 25) -> Path:
    """Learning curves of a tracker run against env steps (moving averages of `smooth` iterations)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from aip.runlog import read_metrics

    rows = read_metrics(run_dir)
    steps = np.array([r["env_steps"] for r in rows], dtype=float)
    fig, axes = plt.subplots(2, 3, figsize=(12, 6.5))
    for ax, (key, title) in zip(axes.ravel(), CURVES):
        v = np.array([r.get(key, np.nan) for r in rows], dtype=float)
        ok = np.isfinite(v)
        if ok.sum() >= smooth:
            v_s = np.convolve(v[ok], np.ones(smooth) / smooth, "valid")
            ax.plot(steps[ok][smooth - 1:] / 1e6, v_s, lw=1.2)
        ax.set_title(title, fontsize=11)
        ax.set_xlabel("env steps (M)")
        ax.grid(alpha=0.3)
    fig.suptitle(f"{run_dir.name}: {len(rows)} iterations, {steps[-1] / 1e6:.2f} M env steps" if rows else run_dir.name)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


HELD_OUT_LOOPS = tuple(range(3, 9))
"""loops of the set (starts and seeds) that track_set's 3 loops never use: 10 min of tracking"""


def rank_snapshots(run_dir: Path, out: Path, loops=HELD_OUT_LOOPS, first: int = 0) -> dict:
    """Every policy snapshot of a tracker run (policy_<iteration>.pt from iteration `first`)
    tracking the set on `loops` with the drift rule off (a track runs until a fall): falls per
    minute, body error, and the run's own measured training hours to each. Picking a snapshot here
    and judging it by evaluate_run keeps the pick off the data it is judged on."""
    import json

    from aip.cli import UserError
    from aip.config import load_config
    from aip.runlog import read_metrics
    from aip.tracker.agent import TrackerAgent

    snapshots = sorted(p for p in run_dir.glob("policy_*.pt") if int(p.stem.split("_")[1]) >= first)
    if not snapshots:
        raise UserError(f"{run_dir}: no policy_<iteration>.pt snapshots from iteration {first} "
                        "(run.snapshot_every_iters writes them)")
    cfg = load_config(run_dir / "config.toml", JUDGING_OVERRIDES)
    agent = TrackerAgent(cfg)
    iteration_s = {int(r["iter"]): float(r.get("perf/iteration_s", 0.0)) for r in read_metrics(run_dir)}
    rows = []
    for path in snapshots:
        payload = torch.load(path, map_location="cpu", weights_only=False)
        try:  # another arena or action mapping is refused with the reason
            agent.load_actors(payload)
        except ValueError as e:
            raise UserError(f"{path}: {e}") from None
        t = track_set(agent, loops=tuple(loops), drift_rule=False)
        it = int(payload["iteration"])
        rows.append({"policy": path.name, "iteration": it, "env_steps": int(payload["env_steps"]),
                     "train_hours": sum(v for k, v in iteration_s.items() if k <= it) / 3600.0,
                     **{k: t[k] for k in ("falls", "tracked_minutes", "falls_per_min", "body_error_cm_mean",
                                          "body_error_cm_p95")}})  # fmt: skip
    report = {"run_dir": str(run_dir), "loops": list(loops), "drift_rule": False, "snapshots": rows}
    out.mkdir(parents=True, exist_ok=True)
    (out / "snapshots.json").write_text(json.dumps(report, indent=2) + "\n")
    report["plot"] = str(_plot_snapshots(rows, run_dir.name, out / "snapshots.png"))
    return report


def _plot_snapshots(rows: list[dict], title: str, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    it = [r["iteration"] for r in rows]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    a.plot(it, [r["falls_per_min"] for r in rows], "o-")
    a.set_title("falls per minute (held-out loops, drift rule off)", fontsize=10)
    b.plot(it, [r["body_error_cm_mean"] for r in rows], "o-", label="mean")
    b.plot(it, [r["body_error_cm_p95"] for r in rows], "s-", label="p95")
    b.set_title("body-position error (cm)", fontsize=10)
    b.legend()
    for ax in (a, b):
        ax.set_xlabel("iteration")
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def train_hours(run_dir: Path) -> float | None:
    """Measured training hours of a run folder (metrics.jsonl) or a shipped one (training.json)."""
    import json

    from aip.runlog import read_metrics

    if (run_dir / "training.json").is_file():
        return float(json.loads((run_dir / "training.json").read_text())["train_hours"])
    rows = read_metrics(run_dir)
    return sum(float(r.get("perf/iteration_s", 0.0)) for r in rows) / 3600.0 if rows else None


def runtime_player_falls(policy: Path, seconds: float = 60.0, seeds: int = 4) -> dict:
    """The tracked player's falls per minute in the runtime's core, per player (RUNTIME_PLAYERS):
    `policy` exported to ONNX in a temporary folder, then spar_bench --player-only. Skipped, with
    the reason, where the benchmark is not built."""
    import re
    import subprocess
    import sys
    import tempfile

    bench = next((b for b in (REPO / "build" / t / "spar_bench" for t in ("template_debug", "template_release"))
                  if b.is_file()), None)
    clips = REPO / "demo_project" / "puppet" / "clips.txt"
    if bench is None or not clips.is_file():
        return {"skipped": "build/<target>/spar_bench or the puppet clips missing (make build puppet)"}
    out: dict = {"bench": str(bench), "seconds_per_player": seconds * seeds}
    with tempfile.TemporaryDirectory() as tmp:
        done = subprocess.run([sys.executable, str(REPO / "export" / "export_onnx.py"), str(policy), "-o", tmp],
                              capture_output=True, text=True)
        if done.returncode != 0:
            return {"skipped": f"export of {policy} failed: {done.stderr.strip().splitlines()[-1:]}"}
        for name, extra in RUNTIME_PLAYERS.items():
            cmd = [str(bench), str(REPO / "trainer" / "aip" / "assets" / "arena.xml"),
                   str(REPO / "demo_project" / "policies"), str(clips), f"{seconds:g}", str(seeds),
                   "--tracker", str(Path(tmp) / "tracker.onnx"), "--player-only", *extra]
            text = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
            found = re.search(r"^tracked_player_falls_per_min: ([0-9.]+)", text, re.M)
            out[name] = float(found.group(1)) if found else float("nan")
    return out


PUNCH_COMMANDS = ("jab", "cross", "hook")


def tracked_punches(policy: Path, copies: int = 4, seconds: float = 20.0, every_s: float = 1.0, seed: int = 0,
                    clips: Path | None = None) -> dict:
    """Do the tracker's punches land as punches? Both boxers of `copies` arenas (4 m apart, the
    clip player of the commanded fighters, aip.tracked_drive, on this tracker) issue jab, cross and
    hook in turn every `every_s`; the labels' rule (aip.motion.labels, the bout figures' attack
    onsets) runs on the clip player's poses and on the tracked bodies: `punch_frac` is the tracked
    onsets over the reference's; `by_command` counts, per punch command, the punches issued and the
    onsets of each (an onset is the punch issued last before it). clips: another clip library
    (default the puppet's)."""
    from aip import names
    from aip.bout_figures import make_env
    from aip.motion import exchange
    from aip.motion.clip import MotionClip
    from aip.motion.labels import label_clip

    env = make_env(copies, seconds + 1.0, more=["env.fighter_drive=commanded", f"env.fighter_tracker={policy}",
                                               "env.decision_steps=1", "env.rsi_distance_m=[4.0, 4.0]",
                                               *([f"env.fighter_clips={clips}"] if clips else [])])  # fmt: skip
    cfg = env.cfg
    actions = ["keep", *env.commanded.commands]
    env.reset_to_keyframe(names.STAND_KEY, 0.05, seed)
    hz, F = cfg.sim.policy_hz, env.num_fighters
    steps, period = int(round(seconds * hz)), int(round(every_s * hz))
    body, ref = [], []
    for t in range(steps):
        a = torch.zeros(copies, F, dtype=torch.long)
        if t % period == 0:
            a[:] = actions.index(PUNCH_COMMANDS[(t // period) % len(PUNCH_COMMANDS)])
        state = env.step(a)
        if state.done.any():
            break
        body.append(state.raw.qpos.numpy().astype(np.float64))
        ref.append(np.array([[env.commanded.clip_player[c][f].pose for f in range(F)] for c in range(copies)]))
    body, ref = np.array(body), np.array(ref)
    # each onset is the punch's issued last before it (a command every `period` policy steps)
    by_command = {c: {"issued": 0, "reference": 0, "tracked": 0} for c in PUNCH_COMMANDS}
    for t in range(0, len(body), period):
        by_command[PUNCH_COMMANDS[(t // period) % len(PUNCH_COMMANDS)]]["issued"] += copies * F
    for key, poses in (("tracked", body), ("reference", ref)):
        for c in range(copies):
            for f in range(F):
                for o in exchange.attack_onsets(label_clip(MotionClip("punches", hz, poses[:, c, f]))):
                    by_command[PUNCH_COMMANDS[(int(o) // period) % len(PUNCH_COMMANDS)]][key] += 1
    tracked = sum(v["tracked"] for v in by_command.values())
    reference = sum(v["reference"] for v in by_command.values())
    return {"tracked_onsets": tracked, "reference_onsets": reference, "punch_frac": tracked / max(reference, 1),
            "by_command": by_command, "seconds": len(body) / hz, "boxers": copies * F, "every_s": every_s}


def evaluate_run(run_dir: Path, out: Path, policy: Path | None = None, clip: Path | None = None,
                 trials_per_direction: int = PUSH_TRIALS_PER_DIRECTION, sheet: bool = True, loops: int = 3,
                 commanded_s: float = 60.0, runtime_s: float = 60.0) -> dict:
    """tracking, pushes and the contact sheet of a tracker run's policy -> out/eval.json (+ PNG)."""
    import json

    from aip import names
    from aip.config import load_config
    from aip.env import ArenaLayout
    from aip.tracker.agent import TrackerAgent
    from aip.tracker.reference import ReferenceLibrary

    cfg = load_config(run_dir / "config.toml", JUDGING_OVERRIDES)
    policy = policy or run_dir / "policy.pt"
    payload = torch.load(policy, map_location="cpu", weights_only=False)
    if payload.get("format") != "aip.tracker/1":
        raise ValueError(f"{policy}: not a tracker policy (format {payload.get('format')!r})")
    lib = None
    if clip is not None:
        from aip.env import load_arena

        model, _ = load_arena(cfg)
        one = load_clip(clip, cfg.sim.policy_hz)
        lib = ReferenceLibrary.build(model, ArenaLayout.from_model(model, names), [(one, 1.0)],
                                     cfg.sim.policy_hz, mirror=False)
    agent = TrackerAgent(cfg, lib)
    agent.actor.load_state_dict(payload["actor"])
    out.mkdir(parents=True, exist_ok=True)
    report = {
        "run_id": payload.get("run_id"),
        "iteration": payload.get("iteration"),
        "env_steps": payload.get("env_steps"),
        "policy": str(policy),
        "max_body_error_m": cfg.tracker.max_body_error_m,
        "clips": str(clip) if clip else "the single-actor set and mirrors",
        "tracking": track_set(agent, loops=loops),
        "falls": _falls_only(track_set(agent, loops=loops, drift_rule=False)),
        "pushes": push_trials(agent, trials_per_direction=trials_per_direction),
        "commanded": track_commanded(agent, seconds=commanded_s),
        "runtime": runtime_player_falls(policy, seconds=runtime_s),
        "punches": tracked_punches(policy, seconds=min(20.0, commanded_s)),
    }
    if sheet:
        report["sheet"] = str(contact_sheet(agent, out / "tracking_sheet.png"))
    if (run_dir / "metrics.jsonl").is_file():
        report["curves"] = str(plot_curves(run_dir, out / "curves.png"))
    (out / "eval.json").write_text(json.dumps(report, indent=2) + "\n")
    return report
