"""Training configuration: one typed `TrainConfig`, loaded from TOML, overridable from the CLI.

Every field carries a one-line doc (the string literal under it, read by `field_docs`) and its
unit in its name (`sim_dt_s`, `policy_hz`, `episode_s`). Derived values (substeps, steps per
episode, batch sizes) are computed once, in `Derived`.

    cfg = load_config("trainer/configs/smoke.toml", overrides=["ppo.lr=1e-4"])
    cfg.derived.substeps        # 4 for 120 Hz physics and a 30 Hz policy
"""

from __future__ import annotations

import ast
import dataclasses
import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, get_type_hints

from aip import names, rules


class ConfigError(ValueError):
    """A configuration file or override that does not fit `TrainConfig`."""


# ---------------------------------------------------------------------------------------------
# Sections
# ---------------------------------------------------------------------------------------------


@dataclass
class SimConfig:
    sim_dt_s: float = 1.0 / 120.0
    """physics time step; must equal the arena model's `opt.timestep`"""
    policy_hz: float = 30.0
    """policy (control) rate; 1 / (sim_dt_s * policy_hz) must be a whole number of substeps"""
    num_threads: int = 2
    """threads of the batched MuJoCo stepper (mujoco.batch.Batch)"""
    pipeline_groups: int = 1
    """groups of arena copies; one group's physics runs on a worker thread while the policy acts for the next (1: none; pays only with spare cores)"""
    arena_xml: str = ""
    """arena MJCF path; empty: the committed trainer/aip/assets/arena.xml (the file the runtime ships)"""
    backend: str = "cpu"
    """'cpu': classic MuJoCo (mujoco.batch, sim.num_threads threads); 'warp': MuJoCo Warp, the arena copies and the rules on run.device (aip.warp_env, for GPUs)"""
    warp_nconmax: int = 0
    """MuJoCo Warp contacts per arena copy (pooled over the copies); 0: sized from the arena (aip.warp_env.capacities)"""
    warp_njmax: int = 0
    """MuJoCo Warp constraint rows per arena copy; 0: sized from the arena (aip.warp_env.capacities)"""


@dataclass
class EnvConfig:
    num_envs: int = 64
    """parallel arena copies (each holds both fighters)"""
    episode_s: float = 15.0
    """episode length before truncation"""
    rsi_interaction_frac: float = 0.5
    """fraction of resets drawn from one frame of the interaction set (both fighters)"""
    rsi_distance_m: list[float] = field(default_factory=lambda: [1.0, 2.0])
    """[min, max] root distance of fighters placed face to face from the single-actor set"""
    rsi_root_height_offset_m: float = 0.0
    """added to the root height of every reference-state reset (to avoid initial floor contact)"""
    rsi_keyframe_frac: float = 0.0
    """fraction of resets from the arena's 'stand' keyframe (both in guard on their marks, where the demo starts its bouts)"""
    rsi_keyframe_qvel_noise: float = 0.05
    """std of the Gaussian joint-velocity noise of keyframe resets"""
    fall_contact_margin_m: float = rules.FALL_MARGIN_M
    """a non-foot geom whose lowest point is below this height touches the floor: the bout ends"""
    task_w_facing: float = 0.0
    """weight of the optional task term: cosine of the angle between heading and opponent"""
    task_w_distance: float = 0.0
    """weight of the optional task term: exp(-(d - task_distance_m)^2 / 0.25) of root distance"""
    task_distance_m: float = 1.2
    """preferred root distance of the distance task term"""
    task_w_strike: float = 0.0
    """weight of the optional strike term: a glove's speed toward the opponent's head relative to the own root, over task_strike_speed_m_s (at most 1), faded beyond task_strike_reach_m (aip.strikes)"""
    task_strike_speed_m_s: float = 4.0
    """glove speed at which the strike term saturates"""
    task_strike_reach_m: float = 0.8
    """glove-to-head distance beyond which the strike term fades (Gaussian, 0.3 m)"""
    task_w_hit: float = 0.0
    """weight of the optional hit term: 1 in a step where a glove of the fighter lands on the opponent's head or torso (aip.strikes)"""
    task_w_hit_taken: float = 0.0
    """weight of the optional penalty for a hit taken"""
    task_hit_onset_only: bool = False
    """pay the hit terms only in the first step of a touch, as the demo counts hits (else in every touching step)"""
    hit_speed_m_s: float = rules.HIT_SPEED_M_S
    """closing speed at which a new touch of a glove on head or torso is a hit (aip.rules, the runtime's; docs/rules.md)"""
    partner_frac: float = 0.0
    """fraction of episodes in which one fighter, drawn at random, does not act but plays single-actor clips, held up like the demo's physical puppet and turned to face the opponent (aip.partner)"""
    partner_fighters: list[str] = field(default_factory=lambda: ["red", "blue"])
    """the fighters that may be a partner (drawn among these): ["blue"] trains only red against partners, as the demo's spar mode needs"""
    partner_task_scale: float = 1.0
    """the strike and hit terms of the acting fighter of a partner episode are multiplied by this"""
    partner_drive: str = "physical"
    """how a partner follows its clips: 'physical' (clips of the single-actor set, gravity cancelled, a root spring: aip.partner) or 'tracked' (the runtime's tracked drive: a command player on the puppet clip player and the tracker of env.partner_tracker, no help: aip.tracked_partner; with commanded fighters, their own drive and tracker: aip.commanded_fighters)"""
    partner_tracker: str = ""
    """tracker file (policy.pt or checkpoint.pt of a tracker run) that moves tracked partners"""
    partner_clips: str = ""
    """clip library of tracked partners (the runtime's puppet clip file); empty: demo_project/puppet/clips.txt (`make puppet`)"""
    partner_players: list[str] = field(default_factory=lambda: ["script", "random", "pressing"])
    """command players of tracked partners, one drawn per episode: 'script' (the demo's autoplay), 'random', 'pressing'"""
    partner_assist: float = 0.0
    """balance assist strength (aip.assist, the runtime's BalanceAssist) for the acting fighter of a partner episode: the help the demo's spar mode gives the AI (0: none)"""
    data_source: str = "dataset"
    """'dataset': aip.motion.dataset sets (built if the cache is empty); 'synthetic': made-up clips"""
    fighter_drive: str = "policy"
    """how the AIP fighters move: 'policy' (each policy's Gaussian actions are the PD targets of its actuators) , 'commanded' (each policy chooses clip-player commands, and the tracker of env.fighter_tracker makes its boxer follow its own clip player: aip.commanded_fighters) or 'proposed' (each policy's Gaussian actions compose the reference that tracker follows: a hinge residual and a root velocity on its clip player's guard, aip.proposed_fighters)"""
    proposal_hinge_rad: float = 0.5
    """proposed fighters: the hinge residual on the reference at action 1 (aip.proposed_fighters)"""
    proposal_root_mps: float = 1.0
    """proposed fighters: the reference root's planar speed at action 1, in its heading frame"""
    fighter_tracker: str = ""
    """tracker file (policy.pt or checkpoint.pt of a tracker run) of commanded or proposed fighters; empty: the shipped trainer/weights/tracker/policy.pt"""
    fighter_clips: str = ""
    """clip library of commanded fighters (the runtime's puppet clip file); empty: demo_project/puppet/clips.txt (`make puppet`)"""
    decision_steps: int = 1
    """policy steps from one decision of a commanded fighter to its next (in between its clip player plays on)"""
    commit_moves: bool = False
    """commanded fighters decide only while their clip player plays the looping guard, so that a move they chose (punch, step, dodge) plays to its end; false: at every decision step (a move chosen again restarts, so a policy can hold a punch's first frames by repeating it)"""
    fighter_keep_logit: float = 0.0
    """initial logit of a commanded fighter's action 0 (no new command) over the commands' 0, so that a fresh policy does not restart clips at every decision"""


@dataclass
class DiscConfig:
    hidden: list[int] = field(default_factory=lambda: [1024, 512])
    """hidden layer widths of every discriminator MLP (ReLU)"""
    lr: float = 1e-5
    """Adam learning rate of the discriminators"""
    reward_form: str = "bce"
    """'bce': r = -log(1 - sigmoid(logit)) clipped; 'lsgan': r = max(0, 1 - 0.25 (logit - 1)^2)"""
    reward_max: float = 10.0
    """clip of the BCE reward form (unused by lsgan)"""
    w_gp: float = 5.0
    """gradient penalty weight on dataset samples (AMP: 5 for BCE, 10 for LSGAN)"""
    w_logit_reg: float = 0.01
    """weight of the squared weights of the logit layer"""
    w_weight_decay: float = 1e-4
    """weight of the squared weights of all hidden layers"""
    replay_size: int = 200_000
    """agent transitions kept per discriminator for its 'fake' batches"""
    batch_size: int = 512
    """dataset samples (and as many agent samples) per discriminator minibatch"""
    updates_per_iter: int = 16
    """discriminator minibatch steps per training iteration"""
    w_int: float = 0.5
    """weight of the interaction discriminator's reward"""
    w_style: float = 0.5
    """weight of the common motion prior's reward"""


@dataclass
class PPOConfig:
    actor_hidden: list[int] = field(default_factory=lambda: [1024, 512])
    """hidden layer widths of each fighter's actor MLP (ReLU)"""
    critic_hidden: list[int] = field(default_factory=lambda: [1024, 512])
    """hidden layer widths of the centralised critic MLP (ReLU)"""
    init_stand_pose: bool = True
    """start each actor's mean action at the 'stand' keyframe's PD targets (last-layer bias)"""
    bc_pretrain_iters: int = 0
    """gradient steps of behaviour cloning from the motion data before RL starts (0: off): each
    actor learns to output, as PD targets, the joint angles the data reaches one policy step later"""
    bc_lr: float = 1e-3
    """Adam learning rate of the behaviour-cloning warm start"""
    bc_batch: int = 1024
    """minibatch size of the behaviour-cloning warm start"""
    action_std: float = 0.055
    """fixed standard deviation of the Gaussian policy, in normalised action units"""
    actor_lr: float = 2e-5
    """Adam learning rate of the actors"""
    critic_lr: float = 1e-4
    """Adam learning rate of the critic"""
    horizon_steps: int = 32
    """policy steps per env collected per iteration"""
    epochs: int = 5
    """passes over each rollout"""
    minibatches: int = 4
    """minibatches per epoch"""
    gamma: float = 0.99
    """discount per policy step"""
    gae_lambda: float = 0.95
    """GAE lambda"""
    clip: float = 0.2
    """PPO ratio clip"""
    value_coef: float = 1.0
    """weight of the critic loss (the critic has its own optimiser; kept for the log scale)"""
    bound_coef: float = 10.0
    """weight of the penalty on action means outside [-1, 1]"""
    max_grad_norm: float = 1.0
    """gradient norm clip of actors and critic"""
    entropy_coef: float = 0.0
    """weight of the entropy bonus of commanded fighters' categorical policies (the Gaussian policies' is constant: unused)"""
    value_norm_beta: float = 0.995
    """decay of the running return mean/variance of the value normaliser"""


@dataclass
class TrackerConfig:
    ref_offsets_steps: list[int] = field(default_factory=lambda: [1, 2, 8])
    """policy steps ahead of each reference frame the tracker sees; the first one's hinges carry the residual"""
    residual_scale_rad: float = 0.5
    """PD-target residual on the reference's hinge angles at a normalised action of 1"""
    mirror_clips: bool = True
    """also track the mirror of every single-actor clip the set does not already mirror"""
    reset_weighting: str = "duration"
    """how resets draw frames: 'duration' (every second of the data as likely as any other: long clips by their length, as the evaluation tracks the set) or 'clip' (each clip as likely as its weight)"""
    hard_start_frac: float = 0.0
    """share of data-clip resets drawn toward the windows of the clips after which tracks are lost (losses per visit, fading; aip.tracker.starts); 0: every reset by reset_weighting"""
    hard_start_lead_s: float = 1.0
    """length of those windows; a loss is charged to the window before the one it happens in"""
    min_frames_left: int = 10
    """a reset starts at a frame with at least this many frames left in its clip"""
    start_qvel_noise: float = 0.1
    """std of the Gaussian noise added to every velocity of a reference-state reset"""
    opponent_distance_m: list[float] = field(default_factory=lambda: [1.2, 3.0])
    """[min, max] root distance at which a fighter starts from the other, facing it (both track; their gloves may land)"""
    push_prob: float = 0.01
    """chance per policy step that a fighter's torso or pelvis is pushed"""
    push_impulse_ns: list[float] = field(default_factory=lambda: [5.0, 35.0])
    """[min, max] horizontal impulse of a push, delivered over one policy step"""
    hold_within_m: float = 0.25
    """a reference root farther than this from the body's is moved toward it, as the runtime's clip player holds its clip within reach of a pushed body (aip.partner.MAX_LAG_M); 0: off"""
    max_body_error_m: float = 0.5
    """a body farther than this from the reference's ends the fighter's episode"""
    command_frac: float = 0.0
    """share of episodes that follow the runtime's clip player driven by a command player (the player's boxer of spar mode: stand-keyframe start, blends, guard loops, auto-face turns; aip.tracker.commanded) instead of a data clip"""
    command_players: list[str] = field(default_factory=lambda: ["script", "random", "pressing"])
    """command players of those episodes, drawn evenly: 'script' (the demo's), 'random', 'pressing'"""
    command_loss: str = "world"
    """what ends a commanded episode besides a fall: 'world' (a body farther than max_body_error_m from the reference's, the data clips' rule) or 'pose' (a body farther than that from the reference's relative to their roots: the runtime has no drift rule, and the clip's hold bounds the root)"""
    command_clips: str = ""
    """clip library of the command players (the runtime's format); empty: demo_project/puppet/clips.txt (`make puppet`)"""
    teacher_data: str = ""
    """tracker file (policy.pt or checkpoint.pt of a tracker run) whose actions the actor learns on the data clips' episodes instead of PPO's (distillation: aip.tracker.distill); empty: PPO"""
    teacher_commanded: str = ""
    """the same for the commanded episodes (the clip player's references); empty: teacher_data's there too"""
    distill_epochs: int = 4
    """passes over each rollout of the distillation's regression (its minibatches: ppo.minibatches)"""
    distill_lr: float = 1e-4
    """step size of the actor's distillation updates"""
    w_pose: float = 0.5
    """weight of the hinge-angle term"""
    w_vel: float = 0.05
    """weight of the hinge-rate term"""
    w_end: float = 0.15
    """weight of the end-effector term (head, gloves, feet relative to the root)"""
    w_root: float = 0.15
    """weight of the root position and orientation term"""
    w_com: float = 0.15
    """weight of the centre-of-mass term"""
    k_pose: float = 2.0
    """scale of the hinge-angle error (per rad^2, summed over hinges)"""
    k_vel: float = 0.1
    """scale of the hinge-rate error (per (rad/s)^2)"""
    k_end: float = 40.0
    """scale of the end-effector error (per m^2, summed over the key bodies)"""
    k_root_pos: float = 10.0
    """scale of the root position error (per m^2)"""
    k_root_rot: float = 2.0
    """scale of the root orientation error (per rad^2)"""
    k_com: float = 10.0
    """scale of the centre-of-mass error (per m^2)"""


@dataclass
class RunConfig:
    kind: str = "aip"
    """'aip': the two boxers' AIP policies (MAPPO + discriminators); 'tracker': the motor layer (aip.tracker), one tracker shared by both boxers"""
    name: str = "run"
    """run name; the run folder is runs/<name>-<timestamp>/"""
    runs_dir: str = "runs"
    """parent folder of run folders"""
    seed: int = 0
    """seed of torch, numpy and the environment's resets"""
    device: str = "auto"
    """'cpu', 'cuda' or 'auto' (CUDA when present); the simulator runs on the CPU unless sim.backend = 'warp' (then on this device)"""
    torch_threads: int = 1
    """torch intra-op threads (1: small networks on shared cores stall badly with more)"""
    iterations: int = 1000
    """training iterations (rollout + discriminator update + PPO update)"""
    checkpoint_every_iters: int = 50
    """iterations between atomic checkpoints (one is also written at the end)"""
    snapshot_every_iters: int = 0
    """iterations between kept policy snapshots policy_<iter>.pt; 0: none"""
    log_every_iters: int = 1
    """iterations between TensorBoard writes"""
    progress_bar: bool = True
    """show a tqdm progress bar"""


SECTIONS: dict[str, type] = {
    "sim": SimConfig,
    "env": EnvConfig,
    "disc": DiscConfig,
    "ppo": PPOConfig,
    "tracker": TrackerConfig,
    "run": RunConfig,
}


# ---------------------------------------------------------------------------------------------
# Derived values, computed once
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Derived:
    substeps: int
    """physics steps per policy step"""
    policy_dt_s: float
    """policy step length"""
    episode_steps: int
    """policy steps per episode before truncation"""
    batch_env_steps: int
    """env steps per iteration (num_envs * horizon_steps); each holds both fighters"""
    minibatch_env_steps: int
    """env steps per PPO minibatch"""


@dataclass
class TrainConfig:
    sim: SimConfig = field(default_factory=SimConfig)
    env: EnvConfig = field(default_factory=EnvConfig)
    disc: DiscConfig = field(default_factory=DiscConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    run: RunConfig = field(default_factory=RunConfig)

    @property
    def derived(self) -> Derived:
        ratio = 1.0 / (self.sim.sim_dt_s * self.sim.policy_hz)
        substeps = round(ratio)
        batch = self.env.num_envs * self.ppo.horizon_steps
        return Derived(
            substeps=substeps,
            policy_dt_s=substeps * self.sim.sim_dt_s,
            episode_steps=max(1, round(self.env.episode_s * self.sim.policy_hz)),
            batch_env_steps=batch,
            minibatch_env_steps=batch // self.ppo.minibatches,
        )

    def to_dict(self) -> dict[str, dict[str, Any]]:
        return dataclasses.asdict(self)

    def hash(self) -> str:
        """sha256 (first 16 hex digits) of the resolved config, as canonical JSON."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


# ---------------------------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------------------------


# What each numeric field may hold: (allowed, as the error message says it; the test). Every
# float, in a list or not, must also be finite (NaN and infinity are refused everywhere).
_POSITIVE = ("> 0", lambda v: v > 0)
_NON_NEGATIVE = (">= 0", lambda v: v >= 0)
_COUNT = ("a whole number >= 1", lambda v: v >= 1)
_COUNT_OR_ZERO = ("a whole number >= 0", lambda v: v >= 0)
_FRACTION = ("in [0, 1]", lambda v: 0 <= v <= 1)
_DISCOUNT = ("in (0, 1]", lambda v: 0 < v <= 1)
_WIDTHS = ("a non-empty list of layer widths >= 1", lambda v: len(v) > 0 and all(w >= 1 for w in v))
RANGES: dict[str, tuple[str, Any]] = {
    "sim.sim_dt_s": _POSITIVE,
    "sim.policy_hz": _POSITIVE,
    "sim.num_threads": _COUNT,
    "sim.pipeline_groups": _COUNT,
    "sim.warp_nconmax": _COUNT_OR_ZERO,
    "sim.warp_njmax": _COUNT_OR_ZERO,
    "env.num_envs": _COUNT,
    "env.episode_s": _POSITIVE,
    "env.rsi_interaction_frac": _FRACTION,
    "env.rsi_keyframe_frac": _FRACTION,
    "env.rsi_keyframe_qvel_noise": _NON_NEGATIVE,
    "env.task_distance_m": _NON_NEGATIVE,
    "env.task_strike_speed_m_s": _POSITIVE,
    "env.task_strike_reach_m": _POSITIVE,
    "env.hit_speed_m_s": _NON_NEGATIVE,
    "env.partner_frac": ("in [0, 1)", lambda v: 0 <= v < 1),
    "env.partner_task_scale": _NON_NEGATIVE,
    "env.partner_assist": _FRACTION,
    "env.decision_steps": _COUNT,
    "env.proposal_hinge_rad": _POSITIVE,
    "env.proposal_root_mps": _NON_NEGATIVE,
    "disc.hidden": _WIDTHS,
    "disc.lr": _POSITIVE,
    "disc.reward_max": _POSITIVE,
    "disc.w_gp": _NON_NEGATIVE,
    "disc.w_logit_reg": _NON_NEGATIVE,
    "disc.w_weight_decay": _NON_NEGATIVE,
    "disc.replay_size": _COUNT,
    "disc.batch_size": _COUNT,
    "disc.updates_per_iter": _COUNT,
    "disc.w_int": _NON_NEGATIVE,
    "disc.w_style": _NON_NEGATIVE,
    "ppo.actor_hidden": _WIDTHS,
    "ppo.critic_hidden": _WIDTHS,
    "ppo.bc_pretrain_iters": _COUNT_OR_ZERO,
    "ppo.bc_lr": _POSITIVE,
    "ppo.bc_batch": _COUNT,
    "ppo.action_std": _POSITIVE,
    "ppo.actor_lr": _POSITIVE,
    "ppo.critic_lr": _POSITIVE,
    "ppo.horizon_steps": _COUNT,
    "ppo.epochs": _COUNT,
    "ppo.minibatches": _COUNT,
    "ppo.gamma": _DISCOUNT,
    "ppo.gae_lambda": _FRACTION,
    "ppo.clip": _POSITIVE,
    "ppo.value_coef": _NON_NEGATIVE,
    "ppo.bound_coef": _NON_NEGATIVE,
    "ppo.max_grad_norm": _POSITIVE,
    "ppo.entropy_coef": _NON_NEGATIVE,
    "ppo.value_norm_beta": _DISCOUNT,
    "tracker.ref_offsets_steps": ("a non-empty list of steps >= 1", lambda v: len(v) > 0 and min(v) >= 1),
    "tracker.residual_scale_rad": _POSITIVE,
    "tracker.min_frames_left": _COUNT,
    "tracker.start_qvel_noise": _NON_NEGATIVE,
    "tracker.push_prob": _FRACTION,
    "tracker.max_body_error_m": _POSITIVE,
    "tracker.hold_within_m": _NON_NEGATIVE,
    "tracker.command_frac": _FRACTION,
    "tracker.hard_start_frac": _FRACTION,
    "tracker.hard_start_lead_s": _POSITIVE,
    "tracker.distill_epochs": _COUNT,
    "tracker.distill_lr": _POSITIVE,
    **{f"tracker.{w}": _NON_NEGATIVE for w in ("w_pose", "w_vel", "w_end", "w_root", "w_com")},
    **{f"tracker.{k}": _POSITIVE for k in ("k_pose", "k_vel", "k_end", "k_root_pos", "k_root_rot", "k_com")},
    "run.seed": _COUNT_OR_ZERO,
    "run.torch_threads": _COUNT,
    "run.iterations": _COUNT,
    "run.checkpoint_every_iters": _COUNT,
    "run.snapshot_every_iters": _COUNT_OR_ZERO,
    "run.log_every_iters": _COUNT,
}
CHOICES: dict[str, tuple[str, ...]] = {
    "disc.reward_form": ("bce", "lsgan"),
    "sim.backend": ("cpu", "warp"),
    "env.data_source": ("dataset", "synthetic"),
    "run.kind": ("aip", "tracker"),
    "env.partner_drive": ("physical", "tracked"),
    "env.fighter_drive": ("policy", "commanded", "proposed"),
    "tracker.reset_weighting": ("duration", "clip"),
    "tracker.command_loss": ("world", "pose"),
    "run.device": ("cpu", "cuda", "auto"),
}


def _fail(key: str, value: Any, allowed: str) -> ConfigError:
    return ConfigError(f"{key} = {_toml_value(value)}: must be {allowed}")


def validate(cfg: TrainConfig) -> None:
    """Raise ConfigError, naming the key, its value and what is allowed, on a value out of its
    range (RANGES, CHOICES) or values that cannot work together."""
    for section_name in SECTIONS:
        section = getattr(cfg, section_name)
        for f in dataclasses.fields(section):
            key, value = f"{section_name}.{f.name}", getattr(section, f.name)
            items = value if isinstance(value, list) else [value]
            if any(isinstance(v, float) and not math.isfinite(v) for v in items):
                raise _fail(key, value, "finite (NaN and infinity are refused)")
            if key in RANGES and not RANGES[key][1](value):
                raise _fail(key, value, RANGES[key][0])
            if key in CHOICES and value not in CHOICES[key]:
                raise _fail(key, value, "one of " + ", ".join(repr(c) for c in CHOICES[key]))
    ratio = 1.0 / (cfg.sim.sim_dt_s * cfg.sim.policy_hz)
    if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
        raise ConfigError(
            f"1 / (sim.sim_dt_s * sim.policy_hz) must be a whole number of substeps, got {ratio:.4f}"
        )
    t = cfg.tracker
    if t.teacher_commanded and not t.teacher_data:
        raise _fail("tracker.teacher_data", "", "a tracker file when tracker.teacher_commanded is set (the data clips' teacher)")
    if t.teacher_data and cfg.run.kind != "tracker":
        raise _fail("tracker.teacher_data", t.teacher_data, "empty unless run.kind = 'tracker' (a tracker learns from teachers)")
    for key in ("opponent_distance_m", "push_impulse_ns"):
        pair = getattr(t, key)
        if len(pair) != 2 or not 0 <= pair[0] <= pair[1]:
            raise _fail(f"tracker.{key}", pair, "[min, max] with 0 <= min <= max")
    lo, hi = cfg.env.rsi_distance_m if len(cfg.env.rsi_distance_m) == 2 else (None, None)
    if lo is None or not 0 < lo <= hi:
        raise _fail("env.rsi_distance_m", cfg.env.rsi_distance_m, "[min, max] with 0 < min <= max")
    if not cfg.env.partner_fighters or not set(cfg.env.partner_fighters) <= set(names.FIGHTERS):
        raise _fail(
            "env.partner_fighters", cfg.env.partner_fighters, f"a non-empty list of {list(names.FIGHTERS)}"
        )
    players = ("script", "random", "pressing")
    if not cfg.env.partner_players or not set(cfg.env.partner_players) <= set(players):
        raise _fail("env.partner_players", cfg.env.partner_players, f"a non-empty list of {list(players)}")
    if not cfg.tracker.command_players or not set(cfg.tracker.command_players) <= set(players):
        raise _fail("tracker.command_players", cfg.tracker.command_players, f"a non-empty list of {list(players)}")
    if (cfg.env.partner_drive == "tracked" and cfg.env.partner_frac > 0 and not cfg.env.partner_tracker
            and cfg.env.fighter_drive != "commanded"):
        raise _fail("env.partner_tracker", "", "a tracker run's policy.pt when env.partner_drive = 'tracked'")
    if cfg.env.fighter_drive in ("commanded", "proposed"):
        # both fighters act through their own clip players: no cloning of PD targets
        why = f"when env.fighter_drive = '{cfg.env.fighter_drive}'"
        if cfg.env.fighter_drive == "proposed" and cfg.env.partner_frac > 0:
            raise _fail("env.partner_frac", cfg.env.partner_frac, f"0 {why} (aip.proposed_fighters: no partners yet)")
        if cfg.env.partner_frac > 0:
            # the partner is the player's boxer on the commanded fighters' own drive
            if cfg.env.partner_drive != "tracked":
                raise _fail("env.partner_drive", cfg.env.partner_drive, f"'tracked' {why} and env.partner_frac > 0")
            for key in ("partner_tracker", "partner_clips"):
                if getattr(cfg.env, key):
                    raise _fail(f"env.{key}", getattr(cfg.env, key), f"'' {why}: the partner follows "
                                "env.fighter_tracker on env.fighter_clips, as the commanded fighters")
            if cfg.env.partner_assist > 0:
                raise _fail("env.partner_assist", cfg.env.partner_assist, f"0 {why} (the tracked drive applies no help)")
        if cfg.ppo.bc_pretrain_iters > 0:
            raise _fail("ppo.bc_pretrain_iters", cfg.ppo.bc_pretrain_iters, f"0 {why} (it clones PD targets)")
        if cfg.run.kind != "aip":
            raise _fail("run.kind", cfg.run.kind, f"'aip' {why}")
    if cfg.sim.backend == "warp":
        # the warp backend steps every copy at once: every fighter drive and partner drive
        # (aip.warp_env, the tracked drive's clip players on the host: aip.warp_drive) and
        # tracker runs (aip.tracker.warp)
        if cfg.sim.pipeline_groups != 1:
            raise _fail("sim.pipeline_groups", cfg.sim.pipeline_groups, "1 when sim.backend = 'warp' (one step of every copy)")
    if cfg.sim.pipeline_groups > cfg.env.num_envs:
        raise _fail(
            "sim.pipeline_groups",
            cfg.sim.pipeline_groups,
            f"in [1, env.num_envs = {cfg.env.num_envs}] (a group holds at least one copy)",
        )
    batch = cfg.env.num_envs * cfg.ppo.horizon_steps
    if batch % cfg.ppo.minibatches:
        raise ConfigError(
            f"env.num_envs * ppo.horizon_steps ({batch}) must divide into ppo.minibatches "
            f"({cfg.ppo.minibatches}) equal minibatches"
        )


# ---------------------------------------------------------------------------------------------
# Loading: TOML file, then --set overrides
# ---------------------------------------------------------------------------------------------


def field_docs(section_cls: type) -> dict[str, str]:
    """The one-line doc strings under the fields of a section dataclass."""
    import inspect

    tree = ast.parse(inspect.getsource(section_cls))
    docs: dict[str, str] = {}
    body = tree.body[0].body  # type: ignore[attr-defined]
    for node, nxt in itertools.pairwise(body):
        is_doc = isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)
        if isinstance(node, ast.AnnAssign) and is_doc and isinstance(nxt.value.value, str):
            docs[node.target.id] = nxt.value.value  # type: ignore[union-attr]
    return docs


def _valid_keys() -> list[str]:
    return [f"{s}.{f.name}" for s, cls in SECTIONS.items() for f in dataclasses.fields(cls)]


def _coerce(key: str, value: Any, hint: Any) -> Any:
    """Check (and widen int to float) a value against the field's type hint."""
    origin = getattr(hint, "__origin__", None)
    if hint is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if origin is list:
        (item,) = hint.__args__
        if not isinstance(value, list):
            raise ConfigError(f"{key} = {value!r}: must be a list of {item.__name__}")
        return [_coerce(f"{key}[]", v, item) for v in value]
    if hint in (int, float, str, bool):
        if isinstance(value, bool) != (hint is bool) or not isinstance(value, hint):
            raise ConfigError(f"{key} = {value!r}: must be {hint.__name__}")
        return value
    raise ConfigError(f"{key}: unsupported type {hint}")


def _apply(cfg: TrainConfig, key: str, value: Any, where: str) -> None:
    section_name, _, name = key.partition(".")
    section = getattr(cfg, section_name, None) if section_name in SECTIONS else None
    if section is None or not name or name not in {f.name for f in dataclasses.fields(section)}:
        raise ConfigError(
            f"unknown config key {key!r} ({where}); valid keys: {', '.join(_valid_keys())}"
        )
    hint = get_type_hints(type(section))[name]
    setattr(section, name, _coerce(key, value, hint))


def parse_override(text: str) -> tuple[str, Any]:
    """'ppo.lr=1e-4' -> ('ppo.lr', 1e-4); the value is read as TOML, else as a bare string."""
    key, sep, raw = text.partition("=")
    if not sep:
        raise ConfigError(f"--set expects key=value, got {text!r}")
    key, raw = key.strip(), raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def config_from_dict(data: dict[str, Any], where: str = "dict") -> TrainConfig:
    cfg = TrainConfig()
    for section_name, section in data.items():
        if not isinstance(section, dict):
            raise ConfigError(
                f"top-level key {section_name!r} ({where}) must be a section; "
                f"valid sections: {', '.join(SECTIONS)}"
            )
        for name, value in section.items():
            _apply(cfg, f"{section_name}.{name}", value, where)
    return cfg


def load_config(path: str | Path | None, overrides: list[str] = ()) -> TrainConfig:
    """Defaults, then the TOML file (if any), then `key=value` overrides; validated."""
    data: dict[str, Any] = {}
    if path is not None:
        try:
            with open(path, "rb") as f:
                data = tomllib.load(f)
        except OSError as e:
            raise ConfigError(f"config file {path}: {e.strerror or e}") from e
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
            raise ConfigError(f"config file {path}: not valid TOML ({e})") from e
    cfg = config_from_dict(data, where=str(path))
    for text in overrides:
        key, value = parse_override(text)
        _apply(cfg, key, value, where=f"--set {text}")
    validate(cfg)
    return cfg


# ---------------------------------------------------------------------------------------------
# Writing the resolved config (TOML, with the docs as comments)
# ---------------------------------------------------------------------------------------------


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")


def to_toml(cfg: TrainConfig) -> str:
    lines = [f"# resolved TrainConfig, hash {cfg.hash()}"]
    for section_name, cls in SECTIONS.items():
        docs = field_docs(cls)
        lines.append(f"\n[{section_name}]")
        for f in dataclasses.fields(cls):
            doc = docs.get(f.name, "")
            lines += [f"# {line.strip()}" for line in doc.splitlines() or [""]]
            lines.append(f"{f.name} = {_toml_value(getattr(getattr(cfg, section_name), f.name))}")
    return "\n".join(lines) + "\n"


def write_config(cfg: TrainConfig, path: str | Path) -> None:
    Path(path).write_text(to_toml(cfg))
