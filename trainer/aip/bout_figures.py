"""Figures of bouts from the demo's start, for exported models: the watch pair against each
other, and the spar AI against the tracked player's boxer (`trainer/bout_bench.py`, `make bench`).

A bout: every copy at the `stand` keyframe with joint-velocity noise 0.05 (seeded), run until the
first fall or `seconds`. Fighters act through their ONNX models exactly as the runtime runs them
(ONNX Runtime, raw state in, ctrl out); the spar player is the trainer's tracked partner
(aip.tracked_partner: a command player on the clip player, the tracker, no help). A commanded
pair (OnnxCommander: `<fighter>_commander.onnx`, logits out) plays in an env of
`env.fighter_drive = "commanded"` on the tracker and clip library its metadata names: at each
decision step the argmax of its logits is the clip player's next command, as the runtime's
CONTROL_COMMANDED takes it. TorchPolicy runs a training run's own policies the same way.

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

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import onnxruntime as ort
import torch

from aip import features as feat
from aip import names
from aip.cli import UserError
from aip.config import load_config
from aip.demo_data import Kinematics
from aip.env import ArenaEnv, ArenaLayout, load_arena, observations
from aip.motion import exchange
from aip.motion.clip import MotionClip
from aip.motion.labels import label_clip

REPO = Path(__file__).resolve().parents[2]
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


class OnnxCommander:
    """An exported commander run per copy at batch 1, as the runtime runs it: the action is the
    argmax of its logits (the first of equal maxima), at the decision steps only; with
    sample_seed, drawn from the softmax of the logits instead (as training draws them)."""

    def __init__(self, path: Path, sample_seed: int | None = None):
        self.path = Path(path)
        self.rng = np.random.default_rng(sample_seed) if sample_seed is not None else None
        if not self.path.is_file():
            raise FileNotFoundError(f"{path}: no such commander (export/export_onnx.py of a commanded run)")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = opts.inter_op_num_threads = 1
        self.session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
        self.meta = self.session.get_modelmeta().custom_metadata_map
        if self.meta.get("aip/kind") != "commander":
            raise UserError(f"{path}: metadata aip/kind is {self.meta.get('aip/kind')!r}, expected 'commander' "
                             "(export/export_commander.py)")
        words = self.meta.get("aip/commands", "").split()
        if len(words) < 2 or words[0] != "keep":
            raise UserError(f"{path}: metadata aip/commands is {self.meta.get('aip/commands')!r}, expected 'keep' "
                             "then the clip commands")
        self.commands = words[1:]  # action k issues commands[k - 1]
        self.decision_steps = int(self.meta["aip/decision_steps"])
        # commanders exported before the key decided at every decision step
        self.commit_moves = self.meta.get("aip/commit_moves", "0") == "1"

    def logits(self, raw, f: int, c: int) -> np.ndarray:
        me = (raw.qpos[c, f], raw.qvel[c, f], raw.xpos[c, f])
        opp = (raw.qpos[c, 1 - f], raw.qvel[c, 1 - f], raw.xpos[c, 1 - f])
        feed = {k: v.numpy()[None].astype(np.float32) for k, v in zip(INPUTS, me + opp)}
        return self.session.run(["logits"], feed)[0][0]

    def __call__(self, raw, f: int) -> np.ndarray:
        out = []
        for c in range(raw.qpos.shape[0]):
            z = self.logits(raw, f, c)
            if not np.isfinite(z).all():  # the runtime stops the fighter on these
                raise ValueError(f"{self.path}: non-finite logits {z.tolist()}")
            if self.rng is None:
                out.append(int(np.argmax(z)))
                continue
            p = np.exp(z - z.max())
            out.append(int(self.rng.choice(len(z), p=p / p.sum())))
        return np.array(out, dtype=np.int64)


class TorchPolicy:
    """A run's own policies (aip.agent.AIPAgent) as bout controllers, deterministic as the
    export: ctrl from the action means, or a commander's argmax."""

    def __init__(self, agent):
        self.agent = agent

    @torch.no_grad()
    def __call__(self, raw, f: int) -> np.ndarray:
        agent = self.agent
        out = agent.actors[f](observations(agent.spec, raw)[:, f].to(agent.device)).cpu()
        if agent.commanded is not None:
            return out.argmax(-1).numpy()
        if agent.env.proposed is not None:
            return out.numpy()  # the proposal itself (aip.proposed_fighters)
        return feat.action_to_ctrl(out, agent.env.ctrl_low[f], agent.env.ctrl_high[f]).numpy()


def resolve_file(word: str, default: Path) -> Path:
    """A file a commander names (repository-relative where inside it), or default if unnamed."""
    if not word:
        return default
    p = Path(word)
    return p if p.is_absolute() else REPO / p


def commanded_overrides(commanders: list[OnnxCommander], hz: float) -> list[str]:
    """Config overrides of the env a commanded pair plays in: the drive, its decision steps, and
    the tracker and clip library their metadata names, each checked against its SHA-256."""
    from aip.tracked_drive import DEFAULT_CLIPS, DEFAULT_TRACKER, sha256_of

    first = commanders[0]
    for c in commanders:
        for key in ("aip/commands", "aip/decision_steps", "aip/commit_moves", "aip/tracker_sha256",
                    "aip/clips_sha256"):
            if c.meta.get(key) != first.meta.get(key):
                raise UserError(f"{c.path}: metadata {key} is {c.meta.get(key)!r}, {first.path} has "
                                 f"{first.meta.get(key)!r}: a commanded pair must share it")
        if not math.isclose(float(c.meta.get("aip/policy_hz", "nan")), hz):
            raise UserError(f"{c.path}: metadata aip/policy_hz is {c.meta.get('aip/policy_hz')!r}, "
                             f"the bouts run at {hz:g} Hz")
    files = {}
    for what, default in (("tracker", DEFAULT_TRACKER), ("clips", DEFAULT_CLIPS)):
        path = resolve_file(first.meta.get(f"aip/{what}", ""), default)
        want = first.meta.get(f"aip/{what}_sha256", "")
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no such {what} file, which {first.path} was trained with "
                                    f"(aip/{what}_sha256 {want[:12]})")
        have = sha256_of(path)
        if have != want:
            raise UserError(f"{path}: {what} file is sha256 {have[:12]}, {first.path} was trained with "
                             f"aip/{what}_sha256 {want[:12]}")
        files[what] = path
    return ['env.fighter_drive="commanded"', f"env.decision_steps={first.decision_steps}",
            f"env.commit_moves={'true' if first.commit_moves else 'false'}",
            f"env.fighter_tracker={json.dumps(str(files['tracker']))}",
            f"env.fighter_clips={json.dumps(str(files['clips']))}"]


def commanded_env(commanders: list[OnnxCommander], bouts: int, seconds: float, partner: str | None = None) -> ArenaEnv:
    """The env of a commanded pair's bouts (commanded_overrides), its commands checked; with
    partner (a command player), blue is the player's boxer on the commanders' tracker and clips."""
    over = commanded_overrides(commanders, load_config(None).sim.policy_hz)
    env = make_env(bouts, seconds, partner, more=over)
    for c in commanders:
        if c.commands != list(env.commanded.commands):
            raise UserError(f"{c.path}: metadata aip/commands {' '.join(c.commands)}, the clip library "
                             f"{env.cfg.env.fighter_clips} has {' '.join(env.commanded.commands)}")
    return env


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
    playing: np.ndarray | None = None  # commanded fighters: (T, N, F) index into moves of what each clip player plays
    moves: tuple = ()  # the clip player's commands, guard among them


def make_env(bouts: int, seconds: float, partner: str | None = None, tracker: Path | None = None,
             clips: Path | None = None, config: Path | None = None, more=()) -> ArenaEnv:
    """An env of `bouts` copies for bouts of up to `seconds`: the default config (or config) with
    the spar player as the tracked partner of blue, if asked, and the overrides `more`."""
    over = [f"env.num_envs={bouts}", f"env.episode_s={seconds}", *more]
    if partner:
        over += ["env.partner_frac=0.5", "env.partner_drive=tracked",
                 "env.partner_fighters=[\"blue\"]", f"env.partner_players=[\"{partner}\"]"]  # fmt: skip
        if tracker:  # commanded fighters' partners follow their own tracker
            over.append(f"env.partner_tracker={tracker}")
        if clips:
            over.append(f"env.partner_clips={clips}")
    cfg = load_config(config, over)
    model, _ = load_arena(cfg)
    from aip.demo_data import build_demo_data, synthetic_sets

    single, pairs = synthetic_sets(0)  # resets after a bout's end are not used
    pool = build_demo_data(model, ArenaLayout.from_model(model, names), single, pairs, cfg.sim.policy_hz).pool
    return ArenaEnv(cfg, model, pool, names)


@torch.no_grad()
def run_bouts(env: ArenaEnv, controllers: dict[int, object], seed: int) -> Bouts:
    """Bouts from the demo's start; controllers: fighter index -> controller (the others are
    the tracked partner). A controller gives ctrl (n, A), or on commanded fighters action indices
    (n,), asked only for the copies that decide at the step."""
    N, F = env.num_envs, env.num_fighters
    raw = env.reset_to_keyframe(names.STAND_KEY, 0.05, seed)
    partner = [f for f in range(F) if f not in controllers]
    if partner:
        env.hold_as_partner(partner[0])
    steps = env.episode_steps_max
    qpos, selfs, hits, playing = [], [], [], []
    batch = env.commanded.drive.batch if env.commanded is not None else None
    moves = tuple(batch.names) if batch is not None else ()
    length = np.full(N, -1)
    fell = np.zeros((N, F), dtype=bool)
    last_hit = np.full((N, F), -10**9)
    touching = np.zeros((N, F), dtype=bool)
    spec = env.spec
    for t in range(steps):
        if env.commanded is not None:
            actions = torch.zeros(N, F, dtype=torch.long)  # 0 where nobody decides: nothing issued
            deciding = env.commanded.decides(np.arange(N))  # per fighter: with committed moves they differ
            for f, ctl in controllers.items():
                rows = np.flatnonzero(deciding[:, f])
                if len(rows):
                    sub = feat.RawState(*(a[rows] for a in raw))
                    actions[rows, f] = torch.from_numpy(np.asarray(ctl(sub, f), dtype=np.int64))
        else:
            actions = torch.zeros(N, F, env.act_size)
            for f, ctl in controllers.items():
                out = torch.from_numpy(np.asarray(ctl(raw, f))).float()
                # proposed fighters' controllers give the proposal, the others ctrl
                actions[:, f] = out if env.proposed is not None else feat.ctrl_to_action(out, env.ctrl_low[f], env.ctrl_high[f])
        qpos.append(raw.qpos.numpy().copy())
        selfs.append(feat.self_features(spec, raw).numpy())
        if batch is not None:
            playing.append(batch.current_commands(np.arange(N * F)).reshape(N, F))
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
    return Bouts(np.stack(qpos), selfs, np.stack(hits), length, fell, last_hit, env.cfg.sim.policy_hz,
                 np.stack(playing) if batch is not None else None, moves)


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
    if b.playing is not None:  # what the commanders play: the share of fighter-steps in each move
        live = np.arange(b.playing.shape[0])[:, None] < b.length[None, :]
        played = b.playing[:, :, list(fighters)][live]
        out["move_share"] = {m: float((played == k).mean()) for k, m in enumerate(b.moves)}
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


def data_self_features(hz: float) -> np.ndarray:
    """Self features of the single-actor set at hz (the style figure's reference)."""
    from aip.motion import dataset

    model, _ = load_arena(load_config(None))
    layout = ArenaLayout.from_model(model, names)
    kin = Kinematics(model, layout)
    out = []
    for clip, _ in dataset.load_single_set():
        c = clip.resample(hz) if abs(clip.fps - hz) > 1e-9 else clip
        raw = kin.raw(c.qpos[:, None], c.qvel()[:, None])
        out.append(feat.self_features(layout.spec, feat.RawState(*(t[:, 0] for t in raw))).numpy())
    return np.concatenate(out)


SPAR_PLAYERS = ("script", "random", "pressing")


def spar_figures(ai, make_env_for, seed: int) -> dict[str, dict]:
    """The spar AI's figures (red, `ai` a controller) against the tracked player's boxer under
    each player of SPAR_PLAYERS; make_env_for(player) gives the env of that player's bouts."""
    return {p: figures(run_bouts(make_env_for(p), {0: ai}, seed), None, fighters=(0,)) for p in SPAR_PLAYERS}


def spar_lines(per: dict[str, dict], data: dict, who: str) -> list[str]:
    """`make bench`'s spar_ai_* lines of spar_figures (who: the AI, named in the first line)."""
    kd = {p: per[p]["knockdowns_unhit_per_min"] for p in per}
    rate = float(np.mean([per[p]["attack_rate_per_min"] for p in per]))
    within = sum(per[p]["attacks_within_reach"] for p in per)
    met = sum(per[p]["response_frac"] * per[p]["attacks_within_reach"] for p in per if per[p]["attacks_within_reach"])
    frac = met / within if within else float("nan")
    return [
        f"spar_ai_knockdowns_unhit_per_min: {max(kd.values()):.2f} (worst of: "
        + ", ".join(f"{p} {v:.2f}" for p, v in kd.items()) + f"; {who}, no help)",
        f"spar_ai_attack_rate_over_data: {rate / data['attack_rate_per_min']:.2f} ({rate:.1f} onsets per minute)",
        f"spar_ai_response_frac: {frac:.2f} ({within} player attacks within reach)",
    ]


def watch_lines(w: dict, stand: dict | None, data: dict) -> list[str]:
    """The watch figures as `name: value` lines: a pair's figures w, the standing baseline's
    stand (for the style; None, or w without a style figure: no style line) and the data's (for
    the attack rate)."""
    case = f"({w['bouts']} bouts, {w['seconds'] / w['bouts']:.1f} s each on average)"
    style = [] if stand is None or "style_frechet" not in w else [
        f"watch_style_over_standing: {w['style_frechet'] / stand['style_frechet']:.2f} "
        f"(Frechet {w['style_frechet']:.0f}, standing {stand['style_frechet']:.0f})"]
    return [
        f"watch_both_standing_frac: {w['both_standing_frac']:.2f} {case}",
        f"watch_distance_median_m: {w['distance_median_m']:.2f}",
        f"watch_attack_rate_over_data: {w['attack_rate_per_min'] / data['attack_rate_per_min']:.2f} "
        f"({w['attack_rate_per_min']:.1f} onsets per fighter-minute)",
        f"watch_response_frac: {w['response_frac']:.2f} ({w['attacks_within_reach']} attacks within reach)",
        f"watch_contacts_per_min: {w['contacts_per_min']:.1f}",
        *style,
        *([] if "move_share" not in w else [
            "watch_move_share: " + ", ".join(f"{m} {v:.2f}" for m, v in
                                             sorted(w["move_share"].items(), key=lambda kv: -kv[1]))]),
    ]
