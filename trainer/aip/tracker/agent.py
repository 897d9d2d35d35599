"""PPO for the tracker: one actor and one critic shared by both boxers (one character).

One iteration is three named steps, each returning metrics with stable keys:

    rollout          horizon_steps policy steps of every copy; both fighters' steps are samples
    update_policy    GAE and PPO epochs (aip.ppo.ppo_update with the fighter axis folded into
                     the batch)
    update_normalizers  the observation normalisers of actor and critic

With teachers (`tracker.teacher_data`, aip.tracker.distill), update_policy trains the critic as
PPO does and the actor by regression on the teachers' actions instead (distillation).

The agent has the interface `trainer/train.py` drives (train_iteration, state_dict,
load_state_dict, load_weights, policy_payload, iteration, env_steps).
"""

from __future__ import annotations

import time

import numpy as np
import torch

from aip import names
from aip.agent import (
    check_checkpoint,
    checkpoint_header,
    gaussian_logp,
    load_parts,
    start_agent,
    weights_origin,
)
from aip.config import TrainConfig
from aip.demo_data import load_sets
from aip.distributed import SINGLE, Ranks
from aip.env import ArenaLayout
from aip.features import RawState
from aip.networks import Actor, CentralCritic, ValueNorm
from aip.ppo import PPOHyper, gae, ppo_update
from aip.tracker import reward as rw
from aip.tracker.distill import Teachers, distill_update
from aip.tracker.env import make_tracker_env
from aip.tracker.features import tracker_observation
from aip.tracker.reference import ReferenceLibrary

CHECKPOINT_FORMAT = "aip.tracker_checkpoint/1"
POLICY_FORMAT = "aip.tracker/1"
# residual scale (rad) whose initial last layer the actor keeps; wider scales shrink it to match
INIT_RESIDUAL_RAD = 0.5


def build_library(cfg: TrainConfig, model, layout) -> ReferenceLibrary:
    single, _ = load_sets(cfg.env.data_source, cfg.run.seed)
    return ReferenceLibrary.build(model, layout, single, cfg.sim.policy_hz, cfg.tracker.mirror_clips)


class TrackerAgent:
    kind = "tracker"

    def __init__(self, cfg: TrainConfig, library: ReferenceLibrary | None = None, ranks: Ranks = SINGLE):
        start_agent(self, cfg, ranks)
        layout = ArenaLayout.from_model(self.model, names)
        self.library = library if library is not None else build_library(cfg, self.model, layout)
        # classic MuJoCo, or MuJoCo Warp on the run's device (sim.backend)
        self.env = make_tracker_env(cfg, self.model, self.library, self.device)
        self.spec, self.tspec = self.env.spec, self.env.tspec
        self.obs_size = self.tspec.obs_size(self.spec)
        self.summary = {
            "clips": len(self.library.names),
            "frames": int(self.library.num_frames),
            "seconds": float(self.library.num_frames / cfg.sim.policy_hz),
        }

        p, dev = cfg.ppo, self.device
        A = self.env.act_size
        self.actor = Actor(self.obs_size, A, p.actor_hidden, p.action_std).to(dev)
        # the first residuals as small in radians at any tracker.residual_scale_rad as at 0.5
        with torch.no_grad():
            self.actor.net[-1].weight.mul_(min(1.0, INIT_RESIDUAL_RAD / self.tspec.residual_scale_rad))
        self.critic = CentralCritic(self.obs_size, p.critic_hidden, 1).to(dev)
        self.value_norm = ValueNorm(1, p.value_norm_beta).to(dev)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=p.actor_lr)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=p.critic_lr)
        self.hp = PPOHyper(p.clip, p.epochs, p.minibatches, p.bound_coef, p.value_coef, p.max_grad_norm)
        # distillation (tracker.teacher_*): the actor learns the teachers' actions, not PPO's
        self.teachers, self.distill_opt = None, None
        t = cfg.tracker
        if t.teacher_data:
            sees = {"obs_size": self.obs_size, "act_size": A, "feature_spec": self.spec.to_dict(),
                    "tracker_spec": self.tspec.to_dict()}  # fmt: skip
            self.teachers = Teachers(t.teacher_data, t.teacher_commanded, sees, dev)
            self.distill_opt = torch.optim.Adam(self.actor.parameters(), lr=t.distill_lr)

        self.iteration = 0
        self.env_steps = 0
        self.run_id = ""
        state = self.env.reset(self.seed)
        self.raw, self.ref = state.raw, state.ref

    # the train.py interface shared with AIPAgent
    @property
    def data_summary(self) -> dict:
        return self.summary

    def feature_layout(self) -> dict:
        return self.tspec.layout(self.spec)

    def networks(self) -> list[torch.nn.Module]:
        """Every module whose weights and statistics all ranks share (aip.distributed)."""
        return [self.actor, self.critic, self.value_norm]

    def observe(self, raw, ref) -> torch.Tensor:
        return tracker_observation(self.spec, raw, ref).to(self.device)

    # =========================================================================================
    # Step 1: rollout
    # =========================================================================================

    @torch.no_grad()
    def act(self, obs: torch.Tensor, deterministic: bool = False):
        """Actions and log-probabilities for observations (..., O)."""
        mean = self.actor(obs)
        if deterministic:
            return mean, torch.zeros(mean.shape[:-1])
        std = torch.exp(self.actor.log_std)
        a = mean + std * torch.randn(mean.shape, generator=self.gen).to(mean.device)
        return a, gaussian_logp(a, mean, self.actor.log_std)

    @torch.no_grad()
    def values_of(self, obs: torch.Tensor) -> torch.Tensor:
        """(..., ) denormalised values of observations (..., O)."""
        return self.value_norm.denormalize(self.critic(obs.unsqueeze(-2)))[..., 0]

    @torch.no_grad()
    def rollout(self) -> tuple[dict, dict[str, float]]:
        T, env = self.cfg.ppo.horizon_steps, self.env
        keys = ("obs", "act", "logp", "reward", "term", "done", "valid")
        buf = {k: [] for k in keys + (("commanded",) if self.teachers else ())}
        final = []  # (t, done mask (N, F), observations of the pre-reset states of those rows)
        sums = {k: 0.0 for k in rw.TERMS}
        err_sum, drift_sum, n_rows = 0.0, 0.0, 0
        ep_len, ep_fell, ep_drift, ep_trunc = [], 0, 0, 0
        t0 = time.perf_counter()
        obs = self.observe(self.raw, self.ref)
        for t in range(T):
            act, logp = self.act(obs)
            if self.teachers:  # which teacher labels these rows: the episodes' kind now
                on = env.cmd.active if env.cmd is not None else np.zeros((env.num_envs, env.num_fighters), dtype=bool)
                buf["commanded"].append(torch.from_numpy(on.copy()).to(self.device))
            state = env.step(act, self.ref)  # on the run's device (the CPU backend takes it to the host)
            valid = ~state.sim_failed
            buf["obs"].append(obs)
            buf["act"].append(act)
            buf["logp"].append(logp)
            buf["reward"].append(state.reward.to(self.device))
            buf["term"].append(state.terminated.to(self.device))
            buf["done"].append(state.done.to(self.device))
            buf["valid"].append(valid.to(self.device))
            for k in rw.TERMS:
                sums[k] += float(state.terms[k][valid].mean()) if valid.any() else 0.0
            err_sum += float(state.body_error_m[valid].mean(-1).sum())
            drift_sum += float(state.root_drift_m[valid].sum())
            n_rows += int(valid.sum()) * env.num_fighters
            ended = state.done & valid[:, None]
            if ended.any():
                ep_len += state.episode_steps[ended].tolist()
                ep_fell += int((state.fell & ended).sum())
                ep_drift += int((state.terminated & ~state.fell & ended).sum())
                ep_trunc += int((state.truncated & ended).sum())
                # only the ended rows' observations; the critic takes them all at the end
                done = state.done
                next_obs = self.observe(RawState(*(x[done] for x in state.next_raw)), state.next_ref[done])
                final.append((t, done.to(self.device), next_obs))
            self.raw, self.ref = state.raw, state.ref
            obs = self.observe(self.raw, self.ref)
        elapsed = time.perf_counter() - t0

        roll = {k: torch.stack(v) for k, v in buf.items()}
        values_ext = self.values_of(torch.cat([roll["obs"], obs[None]]))  # (T + 1, N, F)
        roll["values"] = values_ext[:-1]
        next_values = values_ext[1:].clone()
        if final:  # V of the pre-reset states of the ended episodes, in one batch
            v_final = self.values_of(torch.cat([o for _, _, o in final]))
            k = 0
            for t, done, o in final:
                next_values[t][done] = v_final[k : k + len(o)]
                k += len(o)
        roll["next_values"] = next_values
        self.env_steps += T * env.num_envs * self.ranks.world_size  # every rank steps as many

        metrics = {
            "perf/rollout_s": elapsed,
            "perf/rollout_env_steps_per_s": T * env.num_envs * self.ranks.world_size / elapsed,
            "env/sim_failures": float(env.sim_failures),
            "env/pushes": float(env.pushes),
            "env/holds": float(env.holds),
            "tracking/pose_error_cm": 100.0 * err_sum / max(n_rows, 1),
            "tracking/root_drift_cm": 100.0 * drift_sum / max(n_rows, 1),
            "episode/count": float(len(ep_len)),
        }
        if env.cmd is not None:  # the fighters following command players at the rollout's end
            metrics["env/commanded_frac"] = float(env.cmd.active.mean())
        for k in rw.TERMS:
            metrics[f"reward/{k}"] = sums[k] / T
        metrics["reward/total"] = roll["reward"].mean().item()
        if ep_len:
            n = len(ep_len)
            metrics["episode/length_s"] = float(np.mean(ep_len)) / self.cfg.sim.policy_hz
            metrics["episode/fall_rate"] = ep_fell / n
            metrics["episode/drift_rate"] = ep_drift / n
            metrics["episode/truncated_rate"] = ep_trunc / n
        return roll, metrics

    # =========================================================================================
    # Step 2: PPO update (both fighters are samples of the one tracker)
    # =========================================================================================

    def update_policy(self, roll: dict) -> dict[str, float]:
        p = self.cfg.ppo
        adv, ret = gae(
            roll["reward"], roll["values"], roll["next_values"], roll["term"], roll["done"],
            p.gamma, p.gae_lambda,
        )  # fmt: skip
        valid = roll["valid"][..., None].expand_as(roll["reward"]).reshape(-1)

        def flat(x):  # (T, N, F, ...) -> (T N F, 1, ...) valid rows
            return x.reshape((-1, 1) + x.shape[3:])[valid]

        batch = {
            "obs": flat(roll["obs"]),
            "actions": flat(roll["act"]),
            "logp": flat(roll["logp"]),
            "advantages": flat(adv),
            "returns": flat(ret),
        }
        if self.ranks.min_int(batch["obs"].shape[0]) < p.minibatches:
            return {}
        if self.teachers:
            return self._distill(batch, flat(roll["commanded"])[:, 0])
        m = ppo_update(
            [self.actor], self.critic, [self.actor_opt], self.critic_opt, self.value_norm,
            batch, self.hp, ("tracker",), self.gen, self.ranks,
        )  # fmt: skip
        return m

    def _distill(self, batch: dict, commanded: torch.Tensor) -> dict[str, float]:
        """The critic's PPO value update, then the actor's regression on the teachers' actions."""
        m = ppo_update([], self.critic, [], self.critic_opt, self.value_norm, batch, self.hp, (), self.gen, self.ranks)
        obs = batch["obs"][:, 0]
        target = self.teachers.labels(obs, commanded)
        t = self.cfg.tracker
        m.update(distill_update(self.actor, self.distill_opt, obs, target, commanded, t.distill_epochs,
                                self.hp.minibatches, self.hp.max_grad_norm, self.gen, self.ranks))  # fmt: skip
        return m

    def update_normalizers(self, roll: dict) -> None:
        valid = roll["valid"][..., None].expand_as(roll["reward"]).reshape(-1)
        obs = roll["obs"].reshape(-1, self.obs_size)[valid]
        self.actor.obs_norm.update(obs, self.ranks)
        self.critic.obs_norm.update(obs, self.ranks)

    def train_iteration(self) -> dict[str, float]:
        t0 = time.perf_counter()
        roll, metrics = self.rollout()
        t1 = time.perf_counter()
        metrics.update(self.update_policy(roll))
        self.update_normalizers(roll)
        t2 = time.perf_counter()
        self.iteration += 1
        metrics["perf/ppo_update_s"] = t2 - t1
        metrics["perf/iteration_s"] = t2 - t0
        steps = roll["obs"].shape[0] * roll["obs"].shape[1] * self.ranks.world_size  # of every rank
        metrics["perf/env_steps_per_s"] = steps / (t2 - t0)
        return metrics

    # =========================================================================================
    # Checkpoints
    # =========================================================================================

    def state_dict(self) -> dict:
        return {
            **checkpoint_header(self, CHECKPOINT_FORMAT),
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "value_norm": self.value_norm.state_dict(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            **({"distill_opt": self.distill_opt.state_dict()} if self.distill_opt else {}),
            **self.local_state(),
            "policy": self.policy_payload(),
        }

    def local_state(self) -> dict:
        """What is this rank's own: its arena copies and random generators (with several ranks
        the checkpoint keeps every rank's, train.save_checkpoint)."""
        return {
            "env": self.env.state_dict(),
            "rng": {"gen": self.gen.get_state(), "torch": torch.get_rng_state(), "numpy": np.random.get_state()},
        }

    def _check_checkpoint(self, state: dict) -> None:
        check_checkpoint(state, CHECKPOINT_FORMAT, "a tracker checkpoint", self.arena_sha256)

    def load_state_dict(self, state: dict) -> None:
        self._check_checkpoint(state)
        self.iteration, self.env_steps = state["iteration"], state["env_steps"]
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.value_norm.load_state_dict(state["value_norm"])
        self.actor_opt.load_state_dict(state["actor_opt"])
        self.critic_opt.load_state_dict(state["critic_opt"])
        if self.distill_opt is not None and "distill_opt" in state:
            self.distill_opt.load_state_dict(state["distill_opt"])
        self.env.load_state_dict(state["env"])
        self.raw, self.ref = self.env.arena.gather(), self.env.reference()
        self.gen.set_state(state["rng"]["gen"])
        torch.set_rng_state(state["rng"]["torch"])
        np.random.set_state(state["rng"]["numpy"])

    def _check_action_mapping(self, theirs) -> None:
        """Weights trained for another residual scale or reference offsets drive other PD targets."""
        if theirs != self.tspec.to_dict():
            raise ValueError(f"its actor maps actions by tracker_spec {theirs}, this config's is {self.tspec.to_dict()} "
                             "(tracker.ref_offsets_steps, tracker.residual_scale_rad: start from its config.toml)")

    def load_weights(self, state: dict) -> dict:
        """Start from another tracker run's actor, critic and normalisers (same sizes and action
        mapping: an actor trained for another residual scale would drive other PD targets)."""
        self._check_checkpoint(state)
        t = state.get("config", {}).get("tracker", {})
        self._check_action_mapping({"ref_offsets": list(t.get("ref_offsets_steps", [])),
                                    "residual_scale_rad": t.get("residual_scale_rad")})
        load_parts([("actor", self.actor, state["actor"]), ("critic", self.critic, state["critic"]),
                    ("value normaliser", self.value_norm, state["value_norm"])])
        # the optimisers' moments too (their step sizes stay this config's): a fresh Adam's first
        # updates are full-size in every direction and undo part of what the weights had learned
        opts = [("actor_opt", self.actor_opt), ("critic_opt", self.critic_opt)]
        if self.distill_opt is not None:
            opts.append(("distill_opt", self.distill_opt))
        for what, opt in opts:
            if what in state:
                lrs = [g["lr"] for g in opt.param_groups]
                opt.load_state_dict(state[what])
                for g, lr in zip(opt.param_groups, lrs):
                    g["lr"] = lr
        return weights_origin(state)

    def load_actors(self, payload: dict) -> str:
        """The actor (with its observation normaliser) of a tracker policy file (policy.pt or a
        snapshot policy_<iter>.pt) of the same arena, sizes and action mapping; says which."""
        if payload.get("format") != POLICY_FORMAT:
            raise ValueError(f"not a tracker policy (format {payload.get('format')!r}, expected {POLICY_FORMAT!r})")
        if payload.get("arena_sha256") != self.arena_sha256:
            raise ValueError(f"trained on arena {str(payload.get('arena_sha256'))[:12]}, this arena is {self.arena_sha256[:12]}")
        self._check_action_mapping(payload.get("tracker_spec"))
        load_parts([("actor", self.actor, payload["actor"])])
        return f"{payload.get('run_id')} iteration {payload.get('iteration')}"

    def policy_payload(self) -> dict:
        """What the exporter and the evaluation need (small)."""
        f0 = self.env.arena.layout.fighters[0]
        return {
            "format": POLICY_FORMAT,
            "kind": "tracker",
            "run_id": self.run_id,
            "iteration": self.iteration,
            "env_steps": self.env_steps,
            "actor": {k: v.cpu() for k, v in self.actor.state_dict().items()},
            "actor_hidden": list(self.cfg.ppo.actor_hidden),
            "obs_size": self.obs_size,
            "act_size": self.env.act_size,
            "feature_spec": self.spec.to_dict(),
            "tracker_spec": self.tspec.to_dict(),
            "feature_layout": self.feature_layout(),
            "ctrl_low": f0.ctrl_low.tolist(),
            "ctrl_high": f0.ctrl_high.tolist(),
            "bodies": list(names.BODIES),
            "joints": list(names.JOINTS),
            "actuators": list(names.ACTUATORS),
            "policy_hz": self.cfg.sim.policy_hz,
            "sim_dt_s": self.cfg.sim.sim_dt_s,
            "substeps": self.cfg.derived.substeps,
            "config": self.cfg.to_dict(),
            "config_hash": self.cfg.hash(),
            "arena_sha256": self.arena_sha256,
        }
