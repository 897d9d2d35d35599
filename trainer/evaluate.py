"""Evaluate a training run on held-out seeds: JSON figures and PNG plots.

    python trainer/evaluate.py RUN_DIR [--episodes 32] [--seed 100000] [--out DIR]
                               [--video SECONDS] [--policy RUN_DIR/policy_<iter>.pt]
                               [--bouts 8] [--bout-seconds 30]
    python trainer/evaluate.py TRACKER_RUN_DIR [--clip FILE.npz|FILE.bvh]   (aip.tracker.evaluation)
    python trainer/evaluate.py TRACKER_RUN_DIR --snapshots FROM_ITER        (its snapshots ranked)

Rolls out the run's latest policy.pt (deterministic: the action means) from reference-state
resets drawn with seeds the training never used, one arena copy per episode, for one episode
length (fall rate and time standing from each copy's first episode), and a standing-still
baseline (PD targets held at the guard pose of the `stand` keyframe; for commanded fighters,
env.fighter_drive = "commanded": action 0 throughout, the clip player's guard followed by the
tracker; for proposed fighters, env.fighter_drive = "proposed": the zero proposal, that guard
again) from the same resets, for scale. Prints the watch figures of trainer/bout_bench.py under
its names (aip.bout_figures: --bouts bouts of --bout-seconds from the demo's start, the run's
policies in torch, deterministic; the standing baseline and the data as the bench's). Commanded
and proposed runs have no partner figures (partners are refused with those drives). Writes to
RUN_DIR/eval/ (or --out):

    eval.json        fall rate (per fighter), mean time standing, Frechet distance of the style
                     features (self block) to the single-actor data for policy and baseline,
                     distance / facing-angle histograms against the interaction set, attack
                     rate, glove-contact rate, the run's last training figures, and time
                     standing from the demo's start (`demo_start`: every copy at the `stand`
                     keyframe, as the demo starts its bouts), and the same against a partner
                     (`against_partner`, per acting fighter: the other does not act but plays
                     single-actor clips, held up as the demo's physical puppet is, aip.partner),
                     and against a ghost partner that collides with nothing
                     (`against_ghost_partner`: what the sight of a moving opponent does alone),
                     and the watch figures (`watch`, aip.bout_figures.figures)
    curves.png       learning curves from metrics.jsonl (rewards, episode length, fall rate,
                     discriminator accuracies)
    distance.png     root distance histogram, policy vs interaction set
    facing.png       facing-angle histogram, policy vs interaction set
    summary.png      fall rate, time standing, Frechet distance, punching and hits, policy vs baseline
    bout.gif         with --video SECONDS: copy 0 rendered offscreen (MuJoCo, EGL), and
    bout_frames.png  four of its frames side by side
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering for --video (software EGL works)

import mujoco
import numpy as np
import torch

from aip import bout_figures as bf
from aip import features as feat
from aip.agent import AIPAgent
from aip.bout_figures import frechet as frechet_distance
from aip.config import load_config
from aip.env import observations, swap_fighters
from aip.runlog import read_metrics

# glove speed toward the opponent's head, relative to the own root, that counts as a punch (the
# interaction set's 99th percentile is about 2.5 m/s at 30 Hz)
ATTACK_SPEED_M_S = 1.5


def glove_speed_toward_head(
    spec, obs_t: torch.Tensor, self_t1: torch.Tensor, dt: float
) -> torch.Tensor:
    """(..., 2) speed of each hand toward the opponent's head, relative to the own root, from
    features only (o(t) and self(t+1)), so that policy and dataset are measured the same way."""
    from aip import names

    layout = spec.layout()
    k0, k1 = layout["self/key_body_pos"]
    r0, r1 = layout["rel/key_body_pos"]
    key_names = [names.KEY_BODIES[i] for i in range(len(spec.key_body_ids))]
    hands = [key_names.index(h) for h in names.HAND_BODIES]
    head = key_names.index(names.HEAD_BODY)
    key_t = obs_t[..., k0:k1].unflatten(-1, (-1, 3))
    key_t1 = self_t1[..., k0:k1].unflatten(-1, (-1, 3))
    opp_head = obs_t[..., r0:r1].unflatten(-1, (-1, 3))[..., head : head + 1, :]
    vel = (key_t1[..., hands, :] - key_t[..., hands, :]) / dt
    to_head = opp_head - key_t[..., hands, :]
    return (vel * to_head).sum(-1) / to_head.norm(dim=-1).clamp(min=1e-6)


# ---------------------------------------------------------------------------------------------
# Statistics
# ---------------------------------------------------------------------------------------------


def glove_contacts(env, data: mujoco.MjData) -> np.ndarray:
    """(N, F) whether a glove of fighter f touches any geom of the other fighter."""
    m = env.model
    fighter_of_body = np.full(m.nbody, -1)
    for f, ids in enumerate(env.layout.fighters):
        fighter_of_body[ids.body_ids] = f
    gloves = {int(g): f for f, ids in enumerate(env.layout.fighters) for g in ids.glove_geom_ids}
    out = np.zeros((env.num_envs, env.num_fighters), dtype=bool)
    for i in range(env.num_envs):
        env.batch.get_data(i, data)
        for c in data.contact[: data.ncon]:
            for g, other in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
                f = gloves.get(int(g))
                if f is not None and fighter_of_body[m.geom_bodyid[other]] == 1 - f:
                    out[i, f] = True
    return out


# ---------------------------------------------------------------------------------------------
# Rollouts
# ---------------------------------------------------------------------------------------------


class FirstEpisodes:
    """Each copy's first episode: its length in policy steps and which fighters fell in it.
    A copy still up after `steps` counts as lasting the full episode."""

    def __init__(self, copies: int, fighters: int, steps: int):
        self.steps = steps
        self.length = np.full(copies, -1)
        self.fell = np.zeros((copies, fighters), dtype=bool)

    def record(self, state) -> None:
        new = state.done.numpy() & (self.length < 0)
        self.length[new] = state.episode_steps.numpy()[new]
        self.fell[new] = state.terminated.numpy()[new]

    def all_ended(self) -> bool:
        return bool((self.length >= 0).all())

    def lengths(self) -> np.ndarray:
        return np.where(self.length < 0, self.steps, self.length)


@torch.no_grad()
def rollout(agent: AIPAgent, policy, seed: int, contacts: bool) -> dict:
    """One episode length of steps from a reset of every copy. Fall rate and time standing come
    from each copy's first episode (a fall, or the full episode): one unbiased sample per copy.
    The style, distance, facing, attack and contact figures use every step, including those of
    the episodes that started after a fall."""
    env, spec = agent.env, agent.spec
    raw = env.reset(seed=seed).raw
    data = mujoco.MjData(env.model)
    self_feats, dist, facing, contact, attack_onsets, attack_steps = [], [], [], [], 0, 0
    hits = 0
    attacking = torch.zeros(env.num_envs, env.num_fighters, 2, dtype=torch.bool)
    dt = agent.cfg.derived.policy_dt_s
    steps = agent.cfg.derived.episode_steps
    first = FirstEpisodes(env.num_envs, env.num_fighters, steps)
    for _ in range(steps):
        obs = observations(spec, raw)
        state = env.step(policy(obs.to(agent.device)))
        nxt = state.next_raw
        self_feats.append(feat.self_features(spec, nxt).reshape(-1, spec.self_size))
        opp = swap_fighters(nxt)
        dist.append(feat.root_distance(nxt, opp)[:, 0])
        facing.append(torch.rad2deg(torch.acos(feat.facing_cos(nxt, opp).clamp(-1, 1))).flatten())
        # punches: glove speed toward the opponent's head above ATTACK_SPEED_M_S (rising edges)
        toward = glove_speed_toward_head(spec, obs, feat.self_features(spec, nxt), dt)
        now = (toward > ATTACK_SPEED_M_S) & ~state.done[:, None, None]
        attack_onsets += int((now & ~attacking).sum())
        attack_steps += int(now.any(-1).sum())
        attacking = now
        hits += int(state.hits.sum())  # the rule's hits: a touch scores once, when it begins
        if contacts:
            contact.append(glove_contacts(env, data))
        first.record(state)
        raw = state.raw
    fell = first.fell
    fighter_seconds = steps * env.num_envs * env.num_fighters * dt
    return {
        "episodes": int(env.num_envs),
        "steps": steps,
        "fall_rate": float(fell.any(-1).mean()),
        "fall_rate_per_fighter": {
            n: float(fell[:, f].mean()) for f, n in enumerate(agent.fighters)
        },
        "mean_time_standing_s": float(first.lengths().mean() * dt),
        "attack_rate_per_min": attack_onsets / fighter_seconds * 60.0,
        "attack_time_frac": attack_steps * dt / fighter_seconds,
        "hit_rate_per_min": hits / fighter_seconds * 60.0,
        "glove_contact_rate": float(np.mean(np.concatenate(contact))) if contact else float("nan"),
        "_self": torch.cat(self_feats).numpy(),
        "_distance": torch.cat(dist).numpy(),
        "_facing_deg": torch.cat(facing).numpy(),
    }


def demo_start_rollout(
    agent: AIPAgent,
    policy,
    seed: int,
    qvel_noise: float = 0.05,
    partner: int | None = None,
    ghost: bool = False,
) -> dict:
    """Every copy starts from the `stand` keyframe (where the demo starts its bouts: both in
    guard, on their marks) with a little velocity noise; time until the first episode end of
    each copy (a fall, or the full episode). With partner = f, fighter f does not act but plays
    single-actor clips from its guard on, turned to face the other (aip.partner); a ghost
    partner collides with nothing (its drive holds it up), so that only the sight of it acts
    on the other fighter."""
    env = agent.env
    if ghost:
        with _ghost(env, partner):
            return demo_start_rollout(agent, policy, seed, qvel_noise, partner)
    dt = agent.cfg.derived.policy_dt_s
    raw = env.reset_to_keyframe("stand", qvel_noise, seed)
    if partner is not None:
        env.hold_as_partner(partner)
    first = FirstEpisodes(env.num_envs, env.num_fighters, agent.cfg.derived.episode_steps)
    hits = 0
    for _ in range(first.steps):
        state = env.step(policy(observations(agent.spec, raw).to(agent.device)))
        hits += int((state.hits & torch.from_numpy(first.length < 0)[:, None]).sum())
        first.record(state)
        raw = state.raw
        if first.all_ended():
            break
    return {
        "copies": env.num_envs,
        "mean_time_standing_s": float(first.lengths().mean() * dt),
        "fall_frac": float(first.fell.any(-1).mean()),
        "hit_rate_per_min": hits / (first.lengths().sum() * env.num_fighters * dt) * 60.0,
        "episode_s": agent.cfg.env.episode_s,
        # the acting fighter's balance help against a partner (the run's env.partner_assist)
        "assist": agent.cfg.env.partner_assist if partner is not None else 0.0,
    }


@contextlib.contextmanager
def _ghost(env, fighter: int):
    """Fighter's geoms collide with nothing while inside (the model is shared by all copies)."""
    m = env.model
    geoms = np.flatnonzero(np.isin(m.geom_bodyid, env._subtree[fighter]))
    saved = m.geom_contype[geoms].copy(), m.geom_conaffinity[geoms].copy()
    m.geom_contype[geoms], m.geom_conaffinity[geoms] = 0, 0
    try:
        yield
    finally:
        m.geom_contype[geoms], m.geom_conaffinity[geoms] = saved


def watch_figures(agent: AIPAgent, config: Path, bouts: int, seconds: float, seed: int) -> dict:
    """trainer/bout_bench.py's watch figures of the run's own policies (aip.bout_figures): bouts
    from the demo's start in an env of the run's config; the standing baseline (PD targets held)
    in that config on PD targets; the data's figures from the interaction set, as the bench's."""
    from aip.motion import dataset

    over = ["env.partner_frac=0", "sim.backend=cpu"]
    data_self = bf.data_self_features(agent.cfg.sim.policy_hz)
    env = bf.make_env(bouts, seconds, config=config, more=over)
    pair = bf.figures(bf.run_bouts(env, {0: bf.TorchPolicy(agent), 1: bf.TorchPolicy(agent)}, seed), data_self)
    held = bf.make_env(bouts, seconds, config=config, more=[*over, 'env.fighter_drive="policy"'])
    stand = bf.figures(bf.run_bouts(held, {0: bf.Standing(held), 1: bf.Standing(held)}, seed), data_self)
    return {"pair": pair, "standing": stand, "data": bf.data_figures(dataset.load_pair_set(), None)}


def policy_fn(agent: AIPAgent):
    return lambda obs: agent.act(obs, deterministic=True)[0]


def standing_fn(agent: AIPAgent):
    """Hold the PD targets at the stand keyframe's hinge angles (commanded fighters: issue no
    command, so that the clip player's guard plays on and the tracker holds it; proposed
    fighters: propose nothing, the same guard)."""
    env = agent.env
    if agent.commanded is not None:
        return lambda obs: torch.zeros(obs.shape[0], obs.shape[1], dtype=torch.long)
    if env.proposed is not None:
        return lambda obs: torch.zeros(obs.shape[0], obs.shape[1], env.act_size)
    key = env.model.key_qpos[env.model.key("stand").id] if env.model.nkey else env.model.qpos0
    hinge = torch.tensor(
        np.stack([key[f.qpos_idx[feat.QPOS_JOINTS_START :]] for f in env.layout.fighters]),
        dtype=torch.float32,
    )
    action = feat.ctrl_to_action(hinge, env.ctrl_low, env.ctrl_high)
    return lambda obs: action.expand(obs.shape[0], -1, -1)


@torch.no_grad()
def render_bout(agent: AIPAgent, path: Path, seconds: float, seed: int, size=(360, 640)) -> int:
    """A GIF of copy 0 driven by the deterministic policy (episodes restart as in training)."""
    import imageio.v3 as iio

    env, spec = agent.env, agent.spec
    raw = env.reset(seed=seed).raw
    renderer = mujoco.Renderer(env.model, *size)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance, cam.elevation = 4.0, -12.0
    data = mujoco.MjData(env.model)
    frames = []
    for _ in range(round(seconds * agent.cfg.sim.policy_hz)):
        raw = env.step(
            agent.act(observations(spec, raw).to(agent.device), deterministic=True)[0]
        ).raw
        env.batch.get_data(0, data)
        mid = raw.qpos[0, :, 0:3].mean(0).numpy()
        d = (raw.qpos[0, 1, 0:2] - raw.qpos[0, 0, 0:2]).numpy()
        cam.lookat[:] = [mid[0], mid[1], 0.9]
        cam.azimuth = math.degrees(math.atan2(d[1], d[0])) + 90.0
        renderer.update_scene(data, cam)
        frames.append(renderer.render().copy())
    renderer.close()
    iio.imwrite(path, np.stack(frames), duration=round(1000 / agent.cfg.sim.policy_hz), loop=0)
    # a strip of 4 frames, small enough for docs
    picks = np.linspace(0, len(frames) - 1, 4).round().astype(int)
    iio.imwrite(
        path.with_name(path.stem + "_frames.png"),
        np.concatenate([frames[i][::2, ::2] for i in picks], 1),
    )
    return len(frames)


# ---------------------------------------------------------------------------------------------
# Plots
# ---------------------------------------------------------------------------------------------


def plot_all(out: Path, report: dict, pol: dict, base: dict, demo, rows: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def hist(name, policy_vals, data_vals, xlabel, bins):
        fig, ax = plt.subplots(figsize=(6, 3.5))
        ax.hist(data_vals, bins=bins, density=True, alpha=0.5, label="interaction set")
        ax.hist(policy_vals, bins=bins, density=True, alpha=0.5, label="policy")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("density")
        ax.legend()
        fig.tight_layout()
        fig.savefig(out / name, dpi=100)
        plt.close(fig)

    hist(
        "distance.png",
        pol["_distance"],
        demo.pair_distance_m,
        "root distance (m)",
        np.linspace(0, 4, 41),
    )
    data_facing = np.rad2deg(np.arccos(np.clip(demo.pair_facing_cos.reshape(-1), -1, 1)))
    hist(
        "facing.png",
        pol["_facing_deg"],
        data_facing,
        "facing angle to opponent (deg)",
        np.linspace(0, 180, 37),
    )

    # a 2 x 4 grid a person can read: titles, y-axis units, values on the bars, the episode
    # length as a reference line on the time panels
    fig, axes = plt.subplots(2, 4, figsize=(12, 6.5))
    axes = axes.ravel()
    episode_s = float(report["policy"].get("demo_start", {}).get("episode_s", 0.0)) or None
    panels = (
        ("fall_rate", "fall rate", "fraction of episodes"),
        ("mean_time_standing_s", "time standing", "s"),
        ("demo_start", "time standing from the demo's start", "s"),
        ("frechet_style", "Frechet distance of the style", "to the data (lower is closer)"),
        ("attack_time_frac", "time punching", "fraction of steps"),
        ("hit_rate_per_min", "hits", "per fighter-minute"),
    )
    for ax, (key, title, unit) in zip(axes, panels):
        vals = [report["policy"][key], report["standing_baseline"][key]]
        labels, colors = ["policy", "standing"], ["tab:blue", "tab:gray"]
        if key == "demo_start":
            vals = [v["mean_time_standing_s"] for v in vals]
        if key == "attack_time_frac":
            vals.append(report["interaction_set"]["attack_time_frac"])
            labels.append("data")
            colors.append("tab:green")
        ax.bar_label(ax.bar(labels, vals, color=colors), fmt="%.2f", fontsize=9)
        ax.set_title(title, fontsize=11)
        ax.set_ylabel(unit)
        ax.set_ylim(0, max(max(vals), 1e-3) * 1.15)
        if unit == "s" and episode_s:
            ax.axhline(episode_s, color="k", ls="--", lw=0.8)
            ax.set_ylim(0, episode_s * 1.1)
    partnered = report["policy"]["against_partner"]
    if not partnered:
        axes[6].axis("off")
    bars = axes[6].bar(list(partnered), [r["mean_time_standing_s"] for r in partnered.values()],
                       color=["tab:red", "tab:blue"][: len(partnered)])
    axes[6].bar_label(bars, fmt="%.2f", fontsize=9)
    axes[6].set_title("standing against a partner\nplaying clips (demo's start)", fontsize=11)
    axes[6].set_ylabel("s")
    axes[6].margins(y=0.15)
    ghosts = report["policy"].get("against_ghost_partner", {})
    if ghosts:
        bars = axes[7].bar(list(ghosts), [r["mean_time_standing_s"] for r in ghosts.values()],
                           color=["tab:red", "tab:blue"][: len(ghosts)])
        axes[7].bar_label(bars, fmt="%.2f", fontsize=9)
        axes[7].margins(y=0.15)
        axes[7].set_title("standing against a ghost\npartner (no contact)", fontsize=11)
        axes[7].set_ylabel("s")
    else:
        axes[7].axis("off")
    fig.suptitle(f"{report['run_id']}, iteration {report['iteration']}, {int(report['env_steps']):,} env steps")
    fig.tight_layout()
    fig.savefig(out / "summary.png", dpi=110)
    plt.close(fig)

    if rows:
        panels = [
            (
                "reward",
                ["reward/int/red", "reward/int/blue", "reward/style/red", "reward/style/blue"],
            ),
            ("task reward", ["reward/task/red", "reward/task/blue"]),
            ("episode length (s)", ["episode/length_s"]),
            ("fall rate", ["episode/fall_rate"]),
            (
                "disc accuracy",
                [
                    "disc/int_red/acc_real",
                    "disc/int_red/acc_fake",
                    "disc/common/acc_real",
                    "disc/common/acc_fake",
                ],
            ),
        ]
        fig, axes = plt.subplots(1, len(panels), figsize=(15, 3.2))
        for ax, (title, keys) in zip(axes, panels):
            for k in keys:
                pts = [(r["env_steps"], r[k]) for r in rows if k in r]
                if pts:
                    x, y = zip(*pts)
                    w = max(1, len(y) // 50)
                    y = np.convolve(y, np.ones(w) / w, mode="valid")
                    ax.plot(x[w - 1 :], y, label=k.split("/", 1)[1])
            ax.set_title(title)
            ax.set_xlabel("env steps")
            ax.legend(fontsize=6)
        fig.tight_layout()
        fig.savefig(out / "curves.png", dpi=100)
        plt.close(fig)


# ---------------------------------------------------------------------------------------------
# Main
# ---------------------------------------------------------------------------------------------


def evaluate(
    run_dir: Path,
    episodes: int,
    seed: int,
    out: Path | None = None,
    contacts: bool = True,
    video_s: float = 0.0,
    policy_path: Path | None = None,
    bouts: int = 0,
    bout_s: float = 30.0,
) -> dict:
    """The report of the module doc; bouts = 0 skips the watch figures."""
    run_dir = Path(run_dir)
    out = Path(out) if out else run_dir / "eval"
    out.mkdir(parents=True, exist_ok=True)
    cfg = load_config(
        run_dir / "config.toml",
        # the two policies against each other (watch mode): no partners; on classic MuJoCo, the
        # runtime's physics, whichever backend trained them
        [f"env.num_envs={episodes}", "disc.replay_size=1", f"run.seed={seed}", "env.partner_frac=0", "sim.backend=cpu"],
    )
    torch.set_num_threads(cfg.run.torch_threads)
    policy_path = Path(policy_path) if policy_path else run_dir / "policy.pt"
    payload = torch.load(policy_path, map_location="cpu", weights_only=False)
    agent = AIPAgent(cfg)
    if payload["arena_sha256"] != agent.arena_sha256:
        raise SystemExit(
            f"{run_dir}: trained on arena {payload['arena_sha256'][:12]}, this arena is {agent.arena_sha256[:12]}"
        )
    for actor, state in zip(agent.actors, payload["actors"]):
        actor.load_state_dict(state)

    pol = rollout(agent, policy_fn(agent), seed, contacts)
    base = rollout(agent, standing_fn(agent), seed, contacts)
    pol["demo_start"] = demo_start_rollout(agent, policy_fn(agent), seed + 7)
    base["demo_start"] = demo_start_rollout(agent, standing_fn(agent), seed + 7)
    # partners are refused with commanded and proposed fighters: none to stand against
    partnered = agent.env.clip_fighters is None
    pol["against_partner"] = {
        name: demo_start_rollout(agent, policy_fn(agent), seed + 11, partner=1 - f)
        for f, name in enumerate(agent.fighters) if partnered
    }
    pol["against_ghost_partner"] = {
        name: demo_start_rollout(agent, policy_fn(agent), seed + 11, partner=1 - f, ghost=True)
        for f, name in enumerate(agent.fighters) if partnered
    }
    pol["watch"] = watch_figures(agent, run_dir / "config.toml", bouts, bout_s, seed + 13) if bouts else {}
    data_self = agent.demo.single_self.numpy()
    if len(data_self) < 2:  # no single-actor clips: the pair actors' self blocks
        data_self = agent.demo.common[:, : agent.spec.self_size].numpy()
    for r in (pol, base):
        r["frechet_style"] = frechet_distance(r["_self"], data_self)
        r["mean_distance_m"] = float(r["_distance"].mean())
        r["mean_facing_deg"] = float(r["_facing_deg"].mean())

    # the interaction set measured the same way: o_f(t) | self_f(t+1) are its D_f samples
    spec, dt = agent.spec, agent.cfg.derived.policy_dt_s
    data_attack = []
    for real in agent.demo.interaction:
        toward = glove_speed_toward_head(
            spec, real[:, : spec.obs_size], real[:, spec.obs_size :], dt
        )
        data_attack.append((toward > ATTACK_SPEED_M_S).any(-1).float().mean().item())

    rows = read_metrics(run_dir)
    last = rows[-1] if rows else {}

    def clean(r):
        return {k: v for k, v in r.items() if not k.startswith("_")}

    data_facing = np.rad2deg(np.arccos(np.clip(agent.demo.pair_facing_cos.reshape(-1), -1, 1)))
    report = {
        "run_id": payload.get("run_id", run_dir.name),
        "policy_file": policy_path.name,
        "iteration": payload["iteration"],
        "env_steps": payload["env_steps"],
        "seed": seed,
        "reward_form": payload["reward_form"],
        "drive": payload.get("drive", "policy"),
        "policy": clean(pol),
        "standing_baseline": clean(base),
        "interaction_set": {
            "mean_distance_m": float(agent.demo.pair_distance_m.mean()),
            "mean_facing_deg": float(data_facing.mean()),
            "attack_time_frac": float(np.mean(data_attack)),
        },
        "histograms": {
            "distance_bins_m": np.linspace(0, 4, 41).tolist(),
            "distance_policy": np.histogram(pol["_distance"], np.linspace(0, 4, 41), density=True)[
                0
            ].tolist(),
            "distance_data": np.histogram(
                agent.demo.pair_distance_m, np.linspace(0, 4, 41), density=True
            )[0].tolist(),
            "facing_bins_deg": np.linspace(0, 180, 37).tolist(),
            "facing_policy": np.histogram(
                pol["_facing_deg"], np.linspace(0, 180, 37), density=True
            )[0].tolist(),
            "facing_data": np.histogram(data_facing, np.linspace(0, 180, 37), density=True)[
                0
            ].tolist(),
        },
        "training_last": {
            k: v for k, v in last.items() if k.startswith(("reward/", "disc/", "episode/"))
        },
    }
    (out / "eval.json").write_text(
        json.dumps(
            report,
            indent=2,
            default=lambda x: None if isinstance(x, float) and math.isnan(x) else x,
        )
        + "\n"
    )
    plot_all(out, report, pol, base, agent.demo, rows)
    if video_s > 0:
        render_bout(agent, out / "bout.gif", video_s, seed + 1)
    return report


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("run_dir", type=Path)
    ap.add_argument(
        "--episodes",
        type=int,
        default=32,
        help="arena copies, each rolled out for one episode length (per policy)",
    )
    ap.add_argument(
        "--seed", type=int, default=100_000, help="reset seed, away from training seeds"
    )
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument(
        "--no-contacts", action="store_true", help="skip the glove-contact rate (faster)"
    )
    ap.add_argument(
        "--video", type=float, default=0.0, metavar="SECONDS", help="also write bout.gif"
    )
    ap.add_argument(
        "--policy",
        type=Path,
        default=None,
        help="a policy file of the run (e.g. RUN_DIR/policy_001000.pt) instead of its policy.pt",
    )
    ap.add_argument("--bouts", type=int, default=8, help="bouts of the watch figures (0: skip them)")
    ap.add_argument("--bout-seconds", type=float, default=30.0, help="length of a watch figures' bout")
    ap.add_argument(
        "--clip",
        type=Path,
        default=None,
        help="tracker runs: evaluate on this clip (.npz of aip.motion, or a BVH) instead of the set",
    )
    ap.add_argument(
        "--snapshots",
        type=int,
        default=None,
        metavar="FROM_ITER",
        help="tracker runs: rank the run's policy snapshots from this iteration on loops of the set "
        "the evaluation does not use (falls, body error, hours), to pick one to evaluate",
    )
    args = ap.parse_args()
    kind = load_config(args.run_dir / "config.toml").run.kind
    if args.snapshots is not None and kind != "tracker":
        ap.error(f"--snapshots ranks the snapshots of tracker runs; {args.run_dir} is a run of run.kind {kind!r}")
    if kind == "tracker":
        main_snapshots(args) if args.snapshots is not None else main_tracker(args)
        return
    report = evaluate(
        args.run_dir,
        args.episodes,
        args.seed,
        args.out,
        not args.no_contacts,
        args.video,
        args.policy,
        args.bouts,
        args.bout_seconds,
    )
    p, b = report["policy"], report["standing_baseline"]
    print(
        f"eval of {report['run_id']} at iteration {report['iteration']} ({report['env_steps']} env steps)"
    )
    for key in (
        "fall_rate",
        "mean_time_standing_s",
        "frechet_style",
        "attack_rate_per_min",
        "attack_time_frac",
        "hit_rate_per_min",
        "glove_contact_rate",
        "mean_distance_m",
        "mean_facing_deg",
    ):
        print(f"{key}: policy {p[key]:.3f}  standing {b[key]:.3f}")
    pd, bd = p["demo_start"], b["demo_start"]
    print(
        f"from the demo's start ({pd['copies']} copies, {pd['episode_s']:.0f} s): time standing "
        f"policy {pd['mean_time_standing_s']:.2f} s  standing {bd['mean_time_standing_s']:.2f} s; "
        f"hits per fighter-minute policy {pd['hit_rate_per_min']:.2f}"
    )
    for name, r in p["against_partner"].items():
        ghost = p["against_ghost_partner"][name]
        print(
            f"from the demo's start against a partner playing clips (balance assist "
            f"{r['assist']:.2f}): {name} stands "
            f"{r['mean_time_standing_s']:.2f} s (falls in {r['fall_frac']:.2f} of the copies), "
            f"hits per fighter-minute {r['hit_rate_per_min']:.2f}; against a ghost partner "
            f"(no contact) {ghost['mean_time_standing_s']:.2f} s"
        )
    if not p["against_partner"]:
        print(f"against a partner: not measured (partners are refused with env.fighter_drive = '{report.get('drive')}')")
    print(f"interaction set: attack_time_frac {report['interaction_set']['attack_time_frac']:.3f}")
    w = p["watch"]
    if w:
        drive = "commanded, argmax" if report.get("drive") == "commanded" else "deterministic"
        print(f"watch_pair: the run's {report['policy_file']} in torch ({drive})")
        for line in bf.watch_lines(w["pair"], w["standing"], w["data"]):
            print(line)
    print(f"written to {args.out or args.run_dir / 'eval'}")


def main_snapshots(args) -> None:
    """The snapshots of a tracker run side by side (aip.tracker.evaluation.rank_snapshots)."""
    from aip.tracker import evaluation

    out = args.out or args.run_dir / "eval"
    r = evaluation.rank_snapshots(args.run_dir, out, first=args.snapshots)
    print(f"snapshots of {args.run_dir.name} on loops {r['loops']} of the set, the drift rule off "
          "(run h: this run's measured training hours to each)")
    print(f"{'policy':>18} {'iteration':>9} {'run h':>6} {'falls/min':>9} {'error mean':>10} {'p95':>6}")
    for s in r["snapshots"]:
        print(f"{s['policy']:>18} {s['iteration']:>9} {s['train_hours']:>6.2f} {s['falls_per_min']:>9.2f} "
              f"{s['body_error_cm_mean']:>10.2f} {s['body_error_cm_p95']:>6.2f}")
    print(f"written to {out / 'snapshots.json'} and {r['plot']}")


def main_tracker(args) -> None:
    """A tracker run (the motor layer): aip.tracker.evaluation."""
    from aip.tracker import evaluation

    out = args.out or args.run_dir / "eval"
    r = evaluation.evaluate_run(args.run_dir, out, args.policy, args.clip)
    t, p = r["tracking"], r["pushes"]
    print(f"tracker eval of {r['run_id']} at iteration {r['iteration']} ({r['env_steps']} env steps), {r['clips']}")
    print(f"tracker_body_error_cm_mean: {t['body_error_cm_mean']:.2f}")
    print(f"tracker_body_error_cm_p95: {t['body_error_cm_p95']:.2f}")
    print(f"tracker_root_drift_cm_mean: {t['root_drift_cm_mean']:.2f}")
    fa = r["falls"]
    print(f"tracker_falls_per_min: {fa['falls_per_min']:.2f}  (falls {fa['falls']} in {fa['tracked_minutes']:.2f} min, "
          "the set looped with the drift rule off)")
    if fa.get("lost_by_clip"):
        print("  fell most on: " + ", ".join(f"{k} {v}" for k, v in list(fa["lost_by_clip"].items())[:5]))
    print(f"tracker_lost_per_min: {t['lost_per_min']:.2f}  (falls {t['falls']}, drifts {t['drifts']} in "
          f"{t['tracked_minutes']:.2f} min, the drift rule on: a body past {r['max_body_error_m']:g} m restarts the clip)")
    if t.get("lost_by_clip"):
        worst = ", ".join(f"{k} {v}" for k, v in list(t["lost_by_clip"].items())[:5])
        print(f"  lost most on: {worst}")
    print(f"tracker_push_survived_ns: {p['survived_ns']:g}  ({p['trials_per_direction']} trials a direction)")
    rt = r.get("runtime", {})
    if "skipped" in rt:
        print(f"tracked_player_falls_per_min: skipped ({rt['skipped']})")
    elif rt:
        print("tracked_player_falls_per_min: " + ", ".join(f"{k} {rt[k]:.2f}" for k in evaluation.RUNTIME_PLAYERS)
              + f"  (the runtime's core, alone, {rt['seconds_per_player']:.0f} s each)")
    if "commanded" in r:
        c = r["commanded"]
        print(f"tracker_commanded_lost_per_min: {c['lost_per_min']:.2f}  (falls {c['falls']}, drifts {c['drifts']} "
              f"in {c['tracked_minutes']:.1f} min on the demo's script, both boxers)")
    if "punches" in r:
        pu = r["punches"]
        print(f"tracker_punch_frac: {pu['punch_frac']:.2f}  ({pu['tracked_onsets']} tracked punch onsets by the labels' rule "
              f"of {pu['reference_onsets']} in the clip player's poses, {pu['boxers']} boxers, {pu['seconds']:.1f} s)")
        if "by_command" in pu:
            print("tracker_punches_by_command: " + ", ".join(
                f"{c} {v['tracked']}/{v['reference']} of {v['issued']} issued" for c, v in pu["by_command"].items())
                + "  (tracked / clip player onsets)")
    hours = evaluation.train_hours(args.run_dir)
    if hours is not None:
        print(f"tracker_train_hours: {hours:.2f}  (measured wall time of the run's iterations to this snapshot)")
    print(f"written to {out}")


if __name__ == "__main__":
    import sys

    from aip import cli

    sys.exit(cli.run(main))  # a mistake in the input: one line, exit 2 (--debug: the traceback)
