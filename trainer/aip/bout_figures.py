"""Figures of bouts from the demo's start, for exported models: the watch pair against each
other, and the spar AI against the tracked player's boxer (`trainer/bout_bench.py`, `make bench`).

A bout: every copy at the `stand` keyframe with joint-velocity noise 0.05 (seeded), run until the
first fall or `seconds`. Fighters act through their ONNX models exactly as the runtime runs them
(ONNX Runtime, raw state in, ctrl out); the spar player is the trainer's tracked partner
(aip.tracked_partner: a command player on the clip player, the tracker, no help).

Figures (the rules of aip.motion.exchange and aip.motion.labels, on the simulated motion):
    both_standing_frac     bouts in which nobody fell
    distance_median_m      root distance, median over all frames
    attack_rate_per_min    attack onsets (punch-label onsets) per fighter-minute
    response_frac          attack onsets within reach met within 0.5 s (exchange.meets)
    contacts_per_min       hit onsets (a glove on head or torso faster than 2 m/s) per fighter-minute
    style_frechet          Frechet distance of the self features to the single-actor set's
    knockdowns_unhit_per_min  falls of a fighter not within 1 s of a hit it took, per its minute
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import onnxruntime as ort
import torch

from aip import features as feat
from aip import names
from aip.config import load_config
from aip.env import ArenaEnv, ArenaLayout, load_arena
from aip.motion import exchange
from aip.motion.clip import MotionClip
from aip.motion.labels import label_clip

AFTER_HIT_S = 1.0
INPUTS = ("self_qpos", "self_qvel", "self_xpos", "opp_qpos", "opp_qvel", "opp_xpos")


class OnnxFighter:
    """An exported fighter policy run per copy at batch 1, as the runtime runs it."""

    def __init__(self, path: Path):
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = opts.inter_op_num_threads = 1
        self.session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])

    def __call__(self, raw, f: int) -> np.ndarray:
        out = []
        for c in range(raw.qpos.shape[0]):
            me = (raw.qpos[c, f], raw.qvel[c, f], raw.xpos[c, f])
            opp = (raw.qpos[c, 1 - f], raw.qvel[c, 1 - f], raw.xpos[c, 1 - f])
            feed = {k: v.numpy()[None].astype(np.float32) for k, v in zip(INPUTS, me + opp)}
            out.append(self.session.run(["ctrl"], feed)[0][0])
        return np.stack(out)


class Standing:
    """PD targets held at the stand keyframe (the baseline of the style figure)."""

    def __init__(self, env: ArenaEnv):
        key = env.model.key_qpos[env.model.key(names.STAND_KEY).id]
        self.ctrl = [key[f.qpos_idx[feat.QPOS_JOINTS_START:]] for f in env.layout.fighters]

    def __call__(self, raw, f: int) -> np.ndarray:
        return np.repeat(self.ctrl[f][None], raw.qpos.shape[0], 0)


@dataclass
class Bouts:
    qpos: np.ndarray  # (T, N, F, 35)
    xpos_self: list  # per step (N, F, S) self features
    hits: np.ndarray  # (T, N, F) hit onsets landed
    length: np.ndarray  # (N,) steps until the first end
    fell: np.ndarray  # (N, F) who fell at the first end
    last_hit_taken: np.ndarray  # (N, F) step of the last hit taken before the first end (-1: none)
    hz: float


def make_env(bouts: int, seconds: float, partner: str | None = None, tracker: Path | None = None,
             clips: Path | None = None) -> ArenaEnv:
    over = [f"env.num_envs={bouts}", f"env.episode_s={seconds}"]
    if partner:
        over += ["env.partner_frac=0.5", "env.partner_drive=tracked", f"env.partner_tracker={tracker}",
                 "env.partner_fighters=[\"blue\"]", f"env.partner_players=[\"{partner}\"]"]  # fmt: skip
        if clips:
            over.append(f"env.partner_clips={clips}")
    cfg = load_config(None, over)
    model, _ = load_arena(cfg)
    from aip.demo_data import build_demo_data, synthetic_sets

    single, pairs = synthetic_sets(0)  # resets after a bout's end are not used
    pool = build_demo_data(model, ArenaLayout.from_model(model, names), single, pairs, cfg.sim.policy_hz).pool
    return ArenaEnv(cfg, model, pool, names)


@torch.no_grad()
def run_bouts(env: ArenaEnv, controllers: dict[int, object], seed: int) -> Bouts:
    """Bouts from the demo's start; controllers: fighter index -> controller (the others are
    the tracked partner)."""
    N, F = env.num_envs, env.num_fighters
    raw = env.reset_to_keyframe(names.STAND_KEY, 0.05, seed)
    partner = [f for f in range(F) if f not in controllers]
    if partner:
        env.hold_as_partner(partner[0])
    steps = env.episode_steps_max
    qpos, selfs, hits = [], [], []
    length = np.full(N, -1)
    fell = np.zeros((N, F), dtype=bool)
    last_hit = np.full((N, F), -10**9)
    touching = np.zeros((N, F), dtype=bool)
    spec = env.spec
    for t in range(steps):
        actions = torch.zeros(N, F, env.act_size)
        for f, ctl in controllers.items():
            ctrl = torch.from_numpy(np.asarray(ctl(raw, f))).float()
            actions[:, f] = feat.ctrl_to_action(ctrl, env.ctrl_low[f], env.ctrl_high[f])
        qpos.append(raw.qpos.numpy().copy())
        selfs.append(feat.self_features(spec, raw).numpy())
        state = env.step(actions)
        landed = state.hits.numpy()
        onset = landed & ~touching
        touching = landed
        live = length < 0
        hits.append(onset & live[:, None])
        taken = onset[:, ::-1]
        last_hit = np.where(taken & live[:, None], t, last_hit)
        ended = state.done.numpy() & live
        length[ended] = t + 1
        fell[ended] = state.terminated.numpy()[ended]
        raw = state.raw
        if (length >= 0).all():
            break
    length[length < 0] = len(qpos)
    return Bouts(np.stack(qpos), selfs, np.stack(hits), length, fell, last_hit, env.cfg.sim.policy_hz)


def frechet(a: np.ndarray, b: np.ndarray) -> float:
    """Frechet distance between Gaussians fitted to samples a (n, d) and b (m, d)."""
    mu_a, mu_b = a.mean(0), b.mean(0)
    ca, cb = np.cov(a, rowvar=False), np.cov(b, rowvar=False)
    w, v = np.linalg.eigh(ca)
    sqrt_a = (v * np.sqrt(np.clip(w, 0, None))) @ v.T
    m = sqrt_a @ cb @ sqrt_a
    tr_sqrt = np.sqrt(np.clip(np.linalg.eigvalsh((m + m.T) / 2), 0, None)).sum()
    return float(((mu_a - mu_b) ** 2).sum() + np.trace(ca) + np.trace(cb) - 2 * tr_sqrt)


def figures(b: Bouts, data_self: np.ndarray | None = None, fighters=(0, 1)) -> dict:
    """The figures of the module doc over `fighters` (their attacks, responses, knockdowns)."""
    N = b.length.shape[0]
    hz = b.hz
    dist, onsets, found, selfs = [], 0, [], []
    minutes = 0.0
    contacts = 0
    for c in range(N):
        T = int(b.length[c])
        q = b.qpos[:T, c]
        d = np.hypot(*(q[:, 1, 0:2] - q[:, 0, 0:2]).T)
        dist.append(d)
        if T < 3:
            continue
        labels = tuple(label_clip(MotionClip("bout", hz, q[:, f].astype(np.float64))) for f in (0, 1))
        ex = exchange.exchanges(labels, d, hz)
        found += [e for e in ex if (1 - e.attacker) in fighters]  # attacks met by `fighters`
        onsets += sum(len(exchange.attack_onsets(labels[f])) for f in fighters)
        minutes += T / hz / 60.0
        contacts += int(b.hits[:T, c][:, list(fighters)].sum())
        selfs += [np.stack([s[c, f] for s in b.xpos_self[:T]]) for f in fighters]
    fighter_minutes = minutes * len(fighters)
    unhit = 0
    for c in range(N):
        for f in fighters:
            if b.fell[c, f] and b.length[c] - 1 - b.last_hit_taken[c, f] > AFTER_HIT_S * hz:
                unhit += 1
    attacks_met = [e for e in found]
    out = {
        "bouts": N,
        "seconds": float(b.length.sum() / hz),
        "both_standing_frac": float((~b.fell.any(-1)).mean()),
        "distance_median_m": float(np.median(np.concatenate(dist))),
        "attack_rate_per_min": onsets / max(fighter_minutes, 1e-9),
        "response_frac": exchange.response_stats(attacks_met)["response_frac"],
        "attacks_within_reach": exchange.response_stats(attacks_met)["within_reach"],
        "contacts_per_min": contacts / max(fighter_minutes, 1e-9),
        "knockdowns_unhit_per_min": unhit / max(fighter_minutes, 1e-9),
    }
    if data_self is not None and selfs:
        out["style_frechet"] = frechet(np.concatenate(selfs), data_self)
    return out


def data_figures(pairs, single) -> dict:
    """The same figures on the data: the interaction set's pairs (labels saved with the clips)
    and the single-actor set's self features (for the style baseline)."""
    from aip.motion.quality import facing_errors

    onsets, minutes, found, dist = 0, 0.0, [], []
    for pair, _ in pairs:
        d, _ = facing_errors(pair)
        dist.append(d)
        labels = tuple(a.labels for a in pair.actors)
        onsets += sum(len(exchange.attack_onsets(lab)) for lab in labels)
        minutes += pair.duration_s / 60.0
        found += exchange.exchanges(labels, d, pair.fps)
    return {
        "distance_median_m": float(np.median(np.concatenate(dist))),
        "attack_rate_per_min": onsets / (2 * minutes),
        "response_frac": exchange.response_stats(found)["response_frac"],
    }
