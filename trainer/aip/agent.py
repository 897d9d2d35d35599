"""The AIP agent: MAPPO plus per-fighter interaction discriminators and a common motion prior.

One training iteration is four named steps, each returning a metrics dict with stable keys
(keyed by fighter, e.g. `reward/int/red`, `disc/int_red/acc_real`):

    rollout              horizon_steps policy steps of every arena copy (both fighters)
    disc_rewards         r = w_int * r_int(D_f) + w_style * r_style(D_common) + task terms
    update_discriminators  agent transitions into the replay buffers, then minibatch steps of
                         every discriminator (dataset vs replay) with gradient penalty
    update_policies      GAE and MAPPO epochs (actors per fighter, centralised critic)

followed by the update of the observation normalisers (after PPO, so that the policy that
collected a rollout is the one the ratios are measured against).
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass

import mujoco
import numpy as np
import torch

from aip import features as feat
from aip import names
from aip.config import TrainConfig
from aip.demo_data import DemoData, build_demo_data, load_sets
from aip.discriminator import Discriminator, disc_loss, style_reward
from aip.distributed import SINGLE, Ranks
from aip.env import ArenaLayout, load_arena, make_env, observations
from aip.features import RawState
from aip.networks import Actor, CentralCritic, CommandActor, ValueNorm
from aip.ppo import PPOHyper, gae, ppo_update
from aip.replay import ReplayBuffer

CHECKPOINT_FORMAT = "aip.checkpoint/1"
POLICY_FORMAT = "aip.policy/1"


def pick_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise RuntimeError("run.device is 'cuda' but CUDA is not available")
    return torch.device(name)


def start_agent(agent, cfg: TrainConfig, ranks: Ranks = SINGLE) -> None:
    """What every agent does first: its config, ranks (aip.distributed), device, seeds (torch,
    numpy, its own generator, the arena's resets: run.seed + rank, so that each rank of a
    torchrun run draws its own) and the arena model with the SHA-256 of its file (AIPAgent and
    TrackerAgent)."""
    agent.cfg = cfg
    agent.ranks = ranks
    agent.device = pick_device(cfg.run.device)
    if agent.device.type == "cuda":
        agent.device = ranks.cuda_device()
    agent.seed = cfg.run.seed + ranks.rank
    torch.manual_seed(agent.seed)
    np.random.seed(agent.seed)
    agent.gen = torch.Generator().manual_seed(agent.seed + 1)
    agent.model, arena_bytes = load_arena(cfg)
    agent.arena_sha256 = hashlib.sha256(arena_bytes).hexdigest()


def checkpoint_header(agent, fmt: str) -> dict:
    """What every checkpoint of the project starts with: its format, run, counters, config and
    the arena it trained on (AIPAgent and TrackerAgent)."""
    return {
        "format": fmt,
        "run_id": agent.run_id,
        "iteration": agent.iteration,
        "env_steps": agent.env_steps,
        "config": agent.cfg.to_dict(),
        "config_hash": agent.cfg.hash(),
        "arena_sha256": agent.arena_sha256,
    }


def check_checkpoint(state: dict, fmt: str, what: str, arena_sha256: str) -> None:
    """Refuse what is not a checkpoint of format fmt (`what`: its name for people), or one trained
    on another arena."""
    if state.get("format") != fmt:
        raise ValueError(f"not {what}: format {state.get('format')!r}, expected {fmt!r}")
    if state["arena_sha256"] != arena_sha256:
        raise ValueError(
            f"the checkpoint was trained on arena {state['arena_sha256'][:12]}, this arena is {arena_sha256[:12]}"
        )


def load_parts(parts) -> None:
    """Load (name, module, state dict) parts of another run, each refused in one line naming the
    part when its sizes do not fit this config's (--init-from)."""
    for what, module, s in parts:
        try:
            module.load_state_dict(s)
        except RuntimeError as err:
            first = " ".join(str(err).strip().splitlines()[:3])
            raise ValueError(
                f"the checkpoint's {what} does not fit this config's (network sizes must match): {first}"
            ) from None


def weights_origin(state: dict) -> dict:
    """Where --init-from weights came from (for run.json)."""
    return {
        "run_id": state.get("run_id"),
        "iteration": int(state["iteration"]),
        "env_steps": int(state["env_steps"]),
        "config_hash": state.get("config_hash"),
    }


LOG_SQRT_2PI = 0.5 * float(np.log(2 * np.pi))


def gaussian_logp(a: torch.Tensor, mean: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """Log-density of a diagonal Gaussian, summed over the last axis."""
    z = (a - mean) * torch.exp(-log_std)
    return (-0.5 * z * z - log_std - LOG_SQRT_2PI).sum(-1)


@dataclass
class Rollout:
    obs: torch.Tensor  # (T, N, F, O)
    actions: torch.Tensor  # (T, N, F, A); commanded fighters: (T, N, F) action indices
    logp: torch.Tensor  # (T, N, F)
    values: torch.Tensor  # (T, N, F) denormalised
    next_values: torch.Tensor  # (T, N, F) denormalised V(s_{t+1}) before reset
    task: torch.Tensor  # (T, N, F)
    terminated: torch.Tensor  # (T, N, F)
    done: torch.Tensor  # (T, N)
    valid: torch.Tensor  # (T, N) False where the simulation failed (not used as data)
    acting: torch.Tensor  # (T, N, F) False for partners (aip.partner): not the fighter's own data
    disc_int: list[torch.Tensor]  # per fighter (T, N, disc_int_size)
    disc_common: torch.Tensor  # (T, N, F, disc_common_size)
    decides: torch.Tensor | None = None  # (T, N, F) commanded fighters: the action was issued


class AIPAgent:
    def __init__(self, cfg: TrainConfig, demo: DemoData | None = None, ranks: Ranks = SINGLE):
        start_agent(self, cfg, ranks)

        # --- arena, data, environment -------------------------------------------------------
        self.fighters = tuple(names.FIGHTERS)
        layout = ArenaLayout.from_model(self.model, names)
        if demo is None:
            single, pairs = load_sets(cfg.env.data_source, cfg.run.seed)
            demo = build_demo_data(self.model, layout, single, pairs, cfg.sim.policy_hz)
        self.demo = demo
        self.env = make_env(cfg, self.model, demo.pool, names, self.device)
        self.spec = self.env.spec
        F, A, obs_size = self.env.num_fighters, self.env.act_size, self.spec.obs_size

        # --- networks -----------------------------------------------------------------------
        dev, p, d = self.device, cfg.ppo, cfg.disc
        # commanded fighters choose among K clip-player commands (aip.commanded_fighters)
        self.commanded = self.env.commanded
        if self.commanded is not None:
            K, keep = self.commanded.num_actions, cfg.env.fighter_keep_logit
            self.actors = [CommandActor(obs_size, K, p.actor_hidden, keep).to(dev) for _ in range(F)]
        else:
            self.actors = [Actor(obs_size, A, p.actor_hidden, p.action_std).to(dev) for _ in range(F)]
            if p.init_stand_pose and self.env.proposed is None:  # a proposal's zero is the guard already
                self._init_stand_pose()
        self.critic = CentralCritic(obs_size, p.critic_hidden, F).to(dev)
        self.value_norm = ValueNorm(F, p.value_norm_beta).to(dev)
        self.disc_int = [Discriminator(self.spec.disc_int_size, d.hidden).to(dev) for _ in range(F)]
        self.disc_common = Discriminator(self.spec.disc_common_size, d.hidden).to(dev)
        for f in range(F):
            self.disc_int[f].set_input_stats(demo.interaction[f].to(dev))
        self.disc_common.set_input_stats(demo.common.to(dev))

        self.actor_opts = [torch.optim.Adam(a.parameters(), lr=p.actor_lr) for a in self.actors]
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=p.critic_lr)
        self.disc_opts = [
            torch.optim.Adam(m.parameters(), lr=d.lr) for m in self.disc_int + [self.disc_common]
        ]

        self.replay_int = [ReplayBuffer(d.replay_size, self.spec.disc_int_size) for _ in range(F)]
        self.replay_common = ReplayBuffer(d.replay_size, self.spec.disc_common_size)
        self.hp = PPOHyper(
            p.clip, p.epochs, p.minibatches, p.bound_coef, p.value_coef, p.max_grad_norm, p.entropy_coef
        )

        # --- state ---------------------------------------------------------------------------
        self.iteration = 0
        self.env_steps = 0
        self.run_id = ""  # the run folder's name, set by train.py
        self.raw = self.env.reset(self.seed).raw

    @torch.no_grad()
    def _init_stand_pose(self) -> None:
        """Bias each actor's output so that its first mean actions hold the 'stand' keyframe's
        PD targets (a mid-range crouch otherwise); the action mapping itself is unchanged."""
        model = self.model
        if model.nkey == 0:
            return
        key = max(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, names.STAND_KEY), 0)
        for f, actor in enumerate(self.actors):
            ids = self.env.layout.fighters[f]
            ctrl = torch.tensor(model.key_ctrl[key][ids.actuator_ids], dtype=torch.float32)
            action = feat.ctrl_to_action(ctrl, self.env.ctrl_low[f], self.env.ctrl_high[f])
            actor.net[-1].bias.copy_(action.clamp(-0.95, 0.95).to(actor.net[-1].bias.device))

    def pretrain_actors(self) -> dict[str, float]:
        """Behaviour-cloning warm start (`ppo.bc_pretrain_iters` steps): each actor's mean action
        regresses the normalised next-frame joint angles of the motion data. The observation
        normalisers first take the data's statistics. Returns the final loss per fighter."""
        p, dev = self.cfg.ppo, self.device
        if self.commanded is not None:
            raise ValueError("ppo.bc_pretrain_iters: behaviour cloning of PD targets needs env.fighter_drive = 'policy'")
        obs = self.demo.bc_obs.to(dev)
        results = {}
        for f, actor in enumerate(self.actors):
            target = feat.ctrl_to_action(
                self.demo.bc_target.to(dev),
                self.env.ctrl_low[f].to(dev),
                self.env.ctrl_high[f].to(dev),
            ).clamp(-1.0, 1.0)
            actor.obs_norm.update(obs)
            opt = torch.optim.Adam(actor.net.parameters(), lr=p.bc_lr)
            loss = torch.zeros(())
            for _ in range(p.bc_pretrain_iters):
                idx = torch.randint(len(obs), (p.bc_batch,), generator=self.gen).to(dev)
                loss = torch.mean((actor(obs[idx]) - target[idx]) ** 2)
                opt.zero_grad()
                loss.backward()
                opt.step()
            results[f"bc/loss/{self.fighters[f]}"] = loss.item()
        return results

    # the train.py interface shared with the tracker's agent
    @property
    def data_summary(self) -> dict:
        return self.demo.summary

    def feature_layout(self) -> dict:
        return self.spec.layout()

    @property
    def disc_names(self) -> list[str]:
        return [f"int_{f}" for f in self.fighters] + ["common"]

    def networks(self) -> list[torch.nn.Module]:
        """Every module whose weights and statistics all ranks share (aip.distributed)."""
        return [*self.actors, self.critic, self.value_norm, *self.disc_int, self.disc_common]

    # =========================================================================================
    # Step 1: rollout
    # =========================================================================================

    @torch.no_grad()
    def act(
        self, obs: torch.Tensor, deterministic: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Actions and log-probabilities (N, F, A), (N, F) for observations (N, F, O)."""
        if self.commanded is not None:
            return self._act_commanded(obs, deterministic)
        actions, logps = [], []
        for f, actor in enumerate(self.actors):
            mean = actor(obs[:, f])
            std = torch.exp(actor.log_std)
            if deterministic:
                a = mean
            else:
                a = mean + std * torch.randn(mean.shape, generator=self.gen).to(mean.device)
            logps.append(gaussian_logp(a, mean, actor.log_std))
            actions.append(a)
        return torch.stack(actions, 1), torch.stack(logps, 1)

    def _act_commanded(self, obs: torch.Tensor, deterministic: bool) -> tuple[torch.Tensor, torch.Tensor]:
        """Action indices and log-probabilities (N, F), (N, F) of commanded fighters."""
        actions, logps = [], []
        for f, actor in enumerate(self.actors):
            logp_all = torch.log_softmax(actor(obs[:, f]), -1)
            if deterministic:
                a = logp_all.argmax(-1)
            else:
                probs = logp_all.exp().cpu()
                a = torch.multinomial(probs, 1, generator=self.gen).squeeze(-1).to(logp_all.device)
            logps.append(logp_all.gather(-1, a[:, None]).squeeze(-1))
            actions.append(a)
        return torch.stack(actions, 1), torch.stack(logps, 1)

    @torch.no_grad()
    def values_of(self, obs: torch.Tensor) -> torch.Tensor:
        return self.value_norm.denormalize(self.critic(obs))

    @torch.no_grad()
    def rollout(self) -> tuple[Rollout, dict[str, float]]:
        """Collect horizon_steps steps of every copy; the critic is evaluated afterwards in one
        batch.

        The copies are split into `sim.pipeline_groups` groups: while the physics of one group
        runs on the environment's worker thread, the policy acts for the next group and the
        previous group's step is post-processed (features, falls, bookkeeping). Each copy's
        trajectory is still strictly sequential (act on s_t, step, observe s_{t+1}).
        """
        cfg, spec, dev, env = self.cfg, self.spec, self.device, self.env
        T, N, F = cfg.ppo.horizon_steps, env.num_envs, env.num_fighters
        G = cfg.sim.pipeline_groups
        groups = np.array_split(np.arange(N), G)
        keys = ("obs", "act", "logp", "task", "term", "done", "valid", "acting", "di", "dc", "decides")
        buf = [{k: [] for k in keys} for _ in range(G)]  # per group, per step
        final_obs, final_at = [], []  # pre-reset observations of ended episodes, (t, env ids)
        ep_len, ep_fell, ep_fell_f, ep_trunc = [], 0, torch.zeros(F), 0
        ep_partnered, ep_partnered_fell = 0, 0  # episodes with a partner; those its opponent fell in
        t0 = time.perf_counter()
        obs = [observations(spec, RawState(*(x[ids] for x in self.raw))).to(dev) for ids in groups]
        raws = [RawState(*(x[ids] for x in self.raw)) for ids in groups]
        acts: list = [None] * G
        handle = [None]

        def launch(g: int, act) -> None:
            acts[g] = act
            handle[0] = env.step_async(act[0], groups[g], inline=G == 1)

        launch(0, self.act(obs[0]))
        for t in range(T):
            for g in range(G):
                nxt = (g + 1) % G
                has_next = not (t == T - 1 and nxt == 0)
                then = None
                if G > 1 and has_next:
                    pre = self.act(obs[nxt])  # overlaps the physics of group g

                    def then(nxt=nxt, pre=pre):
                        launch(nxt, pre)

                state = env.step_wait(handle[0], then)
                # --- post-process group g's step t (overlaps the physics of group nxt) ----
                next_obs = observations(spec, state.next_raw).to(dev)
                o, (a, lp), b = obs[g], acts[g], buf[g]
                b["obs"].append(o)
                b["act"].append(a)
                b["logp"].append(lp)
                b["task"].append(state.task.to(dev))
                b["term"].append(state.terminated.to(dev))
                b["done"].append(state.done.to(dev))
                b["valid"].append(~state.sim_failed.to(dev))
                acting = state.acting
                if acting is None:
                    acting = torch.ones(len(state.done), F, dtype=torch.bool)
                b["acting"].append(acting.to(dev))
                if state.decided is not None:
                    b["decides"].append(state.decided.to(dev))
                b["di"].append(
                    [feat.disc_int_input(spec, o[:, f], next_obs[:, f]) for f in range(F)]
                )
                b["dc"].append(feat.disc_common_input(spec, o, next_obs))
                raws[g] = state.raw
                finished = state.done.nonzero().flatten()
                if len(finished):
                    final_obs.append(next_obs[finished.to(dev)])
                    # the episode counts on the host (the warp backend's state is on its device)
                    final_at.append((t, torch.from_numpy(groups[g])[finished.cpu()]))
                    ep_len += state.episode_steps[finished].tolist()
                    ep_fell += int(state.terminated[finished].any(-1).sum())
                    ep_fell_f += state.terminated[finished].float().sum(0).cpu()
                    ep_trunc += int(state.truncated[finished].sum())
                    partnered = ~acting[finished].all(-1)
                    ep_partnered += int(partnered.sum())
                    fell_acting = (state.terminated[finished] & acting[finished]).any(-1)
                    ep_partnered_fell += int((fell_acting & partnered).sum())
                    next_obs = next_obs.clone()
                    reset_raw = RawState(*(x[finished] for x in state.raw))
                    next_obs[finished.to(dev)] = observations(spec, reset_raw).to(dev)
                obs[g] = next_obs
                if G == 1 and has_next:
                    launch(0, self.act(obs[0]))
        elapsed = time.perf_counter() - t0
        self.raw = RawState(*(torch.cat([r[i] for r in raws]) for i in range(3)))
        obs_last = torch.cat(obs)

        # (T, N, ...) tensors: stack over steps, concatenate the groups along the env axis
        def cat(key):
            return torch.cat([torch.stack(b[key]) for b in buf], dim=1)

        obs_all = cat("obs")
        di = [
            torch.cat([torch.stack([x[f] for x in b["di"]]) for b in buf], dim=1) for f in range(F)
        ]

        # critic in one batch: V(s_t), and V(s_{t+1}) = V(s_{t+1 of the next step}) unless the
        # episode ended at t (then the value of the pre-reset state)
        t1 = time.perf_counter()
        values_ext = self.values_of(torch.cat([obs_all, obs_last[None]]))  # (T + 1, N, F)
        values = values_ext[:-1]
        next_values = values_ext[1:].clone()
        if final_obs:
            v_final = self.values_of(torch.cat(final_obs))
            k = 0
            for t, ids in final_at:
                next_values[t, ids.to(dev)] = v_final[k : k + len(ids)]
                k += len(ids)
        t_critic = time.perf_counter() - t1

        roll = Rollout(
            obs=obs_all,
            actions=cat("act"),
            logp=cat("logp"),
            values=values,
            next_values=next_values,
            task=cat("task"),
            terminated=cat("term"),
            done=cat("done"),
            valid=cat("valid"),
            acting=cat("acting"),
            disc_int=di,
            disc_common=cat("dc"),
            decides=cat("decides") if self.commanded is not None else None,
        )
        self.env_steps += T * N * self.ranks.world_size  # every rank steps as many
        n_ep = len(ep_len)
        metrics = {
            "perf/rollout_s": elapsed,
            "perf/critic_s": t_critic,
            "perf/rollout_env_steps_per_s": T * N * self.ranks.world_size / elapsed,
            "episode/count": float(n_ep),
            "env/sim_failures": float(self.env.sim_failures),
        }
        if n_ep:
            metrics["episode/length_s"] = float(np.mean(ep_len)) / cfg.sim.policy_hz
            metrics["episode/fall_rate"] = ep_fell / n_ep
            metrics["episode/truncated_rate"] = ep_trunc / n_ep
            for f, name in enumerate(self.fighters):
                metrics[f"episode/fall_rate/{name}"] = float(ep_fell_f[f]) / n_ep
        if ep_partnered:
            metrics["episode/partnered_fall_rate"] = ep_partnered_fell / ep_partnered
        return roll, metrics

    # =========================================================================================
    # Step 2: discriminator rewards
    # =========================================================================================

    @torch.no_grad()
    def disc_rewards(self, roll: Rollout) -> tuple[torch.Tensor, dict[str, float]]:
        """(T, N, F) total rewards of a rollout and the per-term means."""
        d = self.cfg.disc
        r_int = torch.stack(
            [
                style_reward(self.disc_int[f](roll.disc_int[f]), d.reward_form, d.reward_max)
                for f in range(len(self.fighters))
            ],
            -1,
        )
        r_style = style_reward(self.disc_common(roll.disc_common), d.reward_form, d.reward_max)
        total = d.w_int * r_int + d.w_style * r_style + roll.task
        metrics = {}
        for f, name in enumerate(self.fighters):
            metrics[f"reward/int/{name}"] = r_int[..., f].mean().item()
            metrics[f"reward/style/{name}"] = r_style[..., f].mean().item()
            metrics[f"reward/task/{name}"] = roll.task[..., f].mean().item()
            metrics[f"reward/total/{name}"] = total[..., f].mean().item()
        return total, metrics

    # =========================================================================================
    # Step 3: discriminator updates (dataset vs replay of agent transitions)
    # =========================================================================================

    def update_discriminators(self, roll: Rollout) -> dict[str, float]:
        """With several ranks every rank's new transitions go into every rank's replay buffers,
        and each step's gradients are averaged over the ranks' minibatches."""
        d, dev, ranks = self.cfg.disc, self.device, self.ranks
        F = len(self.fighters)
        own = (roll.valid[..., None] & roll.acting).reshape(-1, F)  # the fighters' own steps
        for f in range(F):
            rows = roll.disc_int[f].reshape(-1, self.spec.disc_int_size)[own[:, f]]
            self.replay_int[f].add(ranks.gather_rows(rows))
        common = roll.disc_common.reshape(-1, F, self.spec.disc_common_size)
        self.replay_common.add(ranks.gather_rows(common[own]))

        discs = self.disc_int + [self.disc_common]
        replays = self.replay_int + [self.replay_common]
        sums: dict[str, float] = {}
        for _ in range(d.updates_per_iter):
            for k, (disc, opt, replay, name) in enumerate(
                zip(discs, self.disc_opts, replays, self.disc_names)
            ):
                if k < len(self.fighters):
                    real = self.demo.sample_interaction(k, d.batch_size, self.gen)
                else:
                    real = self.demo.sample_common(d.batch_size, self.gen)
                fake = replay.sample(d.batch_size, self.gen)
                m = self.disc_step(disc, opt, real.to(dev), fake.to(dev))
                for key, v in m.items():
                    sums[f"disc/{name}/{key}"] = sums.get(f"disc/{name}/{key}", 0.0) + v.item()
        return {k: v / d.updates_per_iter for k, v in sums.items()}

    def disc_step(self, disc: Discriminator, opt, real: torch.Tensor, fake: torch.Tensor) -> dict:
        """One optimiser step of a discriminator on a minibatch of dataset (real) and agent
        (fake) inputs; its metrics. Every rank's batch is as large, so the ranks' mean gradient
        is the gradient of the union of their minibatches."""
        d = self.cfg.disc
        loss, m = disc_loss(disc, real, fake, d.reward_form, d.w_gp, d.w_logit_reg, d.w_weight_decay)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        self.ranks.average_grads(disc)
        opt.step()
        return m

    # =========================================================================================
    # Step 4: MAPPO update
    # =========================================================================================

    def update_policies(self, roll: Rollout, rewards: torch.Tensor) -> dict[str, float]:
        p = self.cfg.ppo
        adv, ret = gae(
            rewards,
            roll.values,
            roll.next_values,
            roll.terminated,
            roll.done[..., None],
            p.gamma,
            p.gae_lambda,
        )
        valid = roll.valid.reshape(-1)

        def flat(x):
            return x.reshape((-1,) + x.shape[2:])[valid]

        batch = {
            "obs": flat(roll.obs),
            "actions": flat(roll.actions),
            "logp": flat(roll.logp),
            "advantages": flat(adv),
            "returns": flat(ret),
            "acting": flat(roll.acting),
        }
        if roll.decides is not None:
            batch["decides"] = flat(roll.decides)
        if self.ranks.min_int(batch["obs"].shape[0]) < p.minibatches:
            return {}
        return ppo_update(
            self.actors,
            self.critic,
            self.actor_opts,
            self.critic_opt,
            self.value_norm,
            batch,
            self.hp,
            self.fighters,
            self.gen,
            self.ranks,
        )

    def update_normalizers(self, roll: Rollout) -> None:
        """The observation normalisers take in the rollout (of every rank, with several)."""
        valid = roll.valid.reshape(-1)
        obs = roll.obs.reshape(-1, len(self.fighters), self.spec.obs_size)[valid]
        acting = roll.acting.reshape(-1, len(self.fighters))[valid]
        for f, actor in enumerate(self.actors):
            actor.obs_norm.update(obs[acting[:, f], f], self.ranks)
        self.critic.obs_norm.update(obs.reshape(-1, self.spec.obs_size), self.ranks)

    # =========================================================================================
    # One iteration
    # =========================================================================================

    def train_iteration(self) -> dict[str, float]:
        t0 = time.perf_counter()
        roll, metrics = self.rollout()
        rewards, m = self.disc_rewards(roll)
        metrics.update(m)
        t1 = time.perf_counter()
        metrics.update(self.update_discriminators(roll))
        t2 = time.perf_counter()
        metrics.update(self.update_policies(roll, rewards))
        self.update_normalizers(roll)
        t3 = time.perf_counter()
        self.iteration += 1
        total = t3 - t0
        metrics["perf/disc_update_s"] = t2 - t1
        metrics["perf/ppo_update_s"] = t3 - t2
        metrics["perf/iteration_s"] = total
        steps = roll.obs.shape[0] * roll.obs.shape[1] * self.ranks.world_size  # of every rank
        metrics["perf/env_steps_per_s"] = steps / total
        return metrics

    # =========================================================================================
    # Checkpoints
    # =========================================================================================

    def state_dict(self) -> dict:
        return {
            **checkpoint_header(self, CHECKPOINT_FORMAT),
            "actors": [a.state_dict() for a in self.actors],
            "critic": self.critic.state_dict(),
            "value_norm": self.value_norm.state_dict(),
            "disc_int": [m.state_dict() for m in self.disc_int],
            "disc_common": self.disc_common.state_dict(),
            "actor_opts": [o.state_dict() for o in self.actor_opts],
            "critic_opt": self.critic_opt.state_dict(),
            "disc_opts": [o.state_dict() for o in self.disc_opts],
            "replay_int": [r.state_dict() for r in self.replay_int],
            "replay_common": self.replay_common.state_dict(),
            **self.local_state(),
            "policy": self.policy_payload(),
        }

    def local_state(self) -> dict:
        """What is this rank's own: its arena copies and random generators (with several ranks
        the checkpoint keeps every rank's, train.save_checkpoint)."""
        return {
            "env": self.env.state_dict(),
            "rng": {
                "gen": self.gen.get_state(),
                "torch": torch.get_rng_state(),
                "numpy": np.random.get_state(),
            },
        }

    def _check_checkpoint(self, state: dict) -> None:
        check_checkpoint(state, CHECKPOINT_FORMAT, "an AIP checkpoint", self.arena_sha256)

    def load_state_dict(self, state: dict) -> None:
        self._check_checkpoint(state)
        self.iteration = state["iteration"]
        self.env_steps = state["env_steps"]
        for a, s in zip(self.actors, state["actors"]):
            a.load_state_dict(s)
        self.critic.load_state_dict(state["critic"])
        self.value_norm.load_state_dict(state["value_norm"])
        for m, s in zip(self.disc_int, state["disc_int"]):
            m.load_state_dict(s)
        self.disc_common.load_state_dict(state["disc_common"])
        for o, s in zip(self.actor_opts, state["actor_opts"]):
            o.load_state_dict(s)
        self.critic_opt.load_state_dict(state["critic_opt"])
        for o, s in zip(self.disc_opts, state["disc_opts"]):
            o.load_state_dict(s)
        for r, s in zip(self.replay_int, state["replay_int"]):
            r.load_state_dict(s)
        self.replay_common.load_state_dict(state["replay_common"])
        self.env.load_state_dict(state["env"])
        self.raw = self.env.gather()
        self.gen.set_state(state["rng"]["gen"])
        torch.set_rng_state(state["rng"]["torch"])
        np.random.set_state(state["rng"]["numpy"])

    def load_weights(self, state: dict) -> dict:
        """Start from another run's networks: actors (with their observation normalisers),
        critic, value normaliser, discriminators and their replay buffers, from a checkpoint of
        the same arena and network sizes. Optimisers, simulator, RNG and counters stay fresh, so
        the config may differ in anything else (e.g. task terms added for fine-tuning). Returns
        where the weights came from (for run.json). Actors of another drive (a commanded run's
        for proposed fighters) do not fit: only their observation normalisers carry over."""
        self._check_checkpoint(state)
        theirs = state.get("policy", {}).get("drive", "policy")
        same_drive = theirs == self.cfg.env.fighter_drive
        if same_drive:
            actors = [("actor " + n, m, s) for n, m, s in zip(self.fighters, self.actors, state["actors"])]
        else:
            actors = [(f"actor {n}'s observation normaliser (its actor drove {theirs!r})", m.obs_norm,
                       {k[len("obs_norm."):]: v for k, v in s.items() if k.startswith("obs_norm.")})
                      for n, m, s in zip(self.fighters, self.actors, state["actors"])]  # fmt: skip
        parts = [
            *actors,
            ("critic", self.critic, state["critic"]),
            ("value normaliser", self.value_norm, state["value_norm"]),
            *(
                ("interaction discriminator " + n, m, s)
                for n, m, s in zip(self.fighters, self.disc_int, state["disc_int"])
            ),
            ("motion prior", self.disc_common, state["disc_common"]),
        ]
        load_parts(parts)
        # the source's agent transitions seed the replay buffers (the newest rows if they are
        # smaller); committed weights carry none, and the buffers fill from the first rollouts
        if "replay_int" in state:
            for r, s in zip([*self.replay_int, self.replay_common], [*state["replay_int"], state["replay_common"]]):
                r.add(s["data"])
        return weights_origin(state) | ({} if same_drive else {"actors": f"fresh (the checkpoint's drove {theirs!r})"})

    def load_actors(self, payload: dict) -> str:
        """The actors (with their observation normalisers) of a policy file (policy.pt or a
        snapshot policy_<iter>.pt) of the same arena, drive and sizes; says which."""
        if payload.get("arena_sha256") != self.arena_sha256:
            raise ValueError(f"trained on arena {str(payload.get('arena_sha256'))[:12]}, this arena is {self.arena_sha256[:12]}")
        drive = payload.get("drive", "policy")
        if drive != self.cfg.env.fighter_drive:
            raise ValueError(f"its actors drove {drive!r}, this config's env.fighter_drive is {self.cfg.env.fighter_drive!r}")
        load_parts([("actor " + n, m, s) for n, m, s in zip(self.fighters, self.actors, payload["actors"])])
        return f"{payload.get('run_id')} iteration {payload.get('iteration')}"

    def policy_payload(self) -> dict:
        """Everything the exporter needs, and nothing to train with (small)."""
        L = self.env.layout
        if self.commanded is not None:
            # index 0: no new command, k: commands[k - 1] (aip.commanded_fighters), the tracker
            # and clip library it was trained with
            mapping = {"function": "aip.commanded_fighters.CommandedFighters.issue", **self.commanded.describe()}
            act_size = self.commanded.num_actions
        elif self.env.proposed is not None:
            # a hinge residual and a root velocity on the clip player's guard, followed by the tracker
            mapping = {"function": "aip.proposed_fighters.ProposedFighters.propose", **self.env.proposed.describe()}
            act_size = self.env.act_size
        else:
            mapping = {
                "function": "aip.features.action_to_ctrl",
                "ctrl_low": {f.name: f.ctrl_low.tolist() for f in L.fighters},
                "ctrl_high": {f.name: f.ctrl_high.tolist() for f in L.fighters},
                "actuators": list(names.ACTUATORS),
            }
            act_size = self.env.act_size
        return {
            "format": POLICY_FORMAT,
            "drive": self.cfg.env.fighter_drive,
            "commands": None if self.commanded is None else list(self.commanded.commands),
            "run_id": self.run_id,
            "fighters": list(self.fighters),
            "iteration": self.iteration,
            "env_steps": self.env_steps,
            "actors": [{k: v.cpu() for k, v in a.state_dict().items()} for a in self.actors],
            "actor_hidden": list(self.cfg.ppo.actor_hidden),
            "obs_size": self.spec.obs_size,
            "act_size": act_size,
            "feature_spec": self.spec.to_dict(),
            "feature_layout": self.spec.layout(),
            "raw_layout": {
                f.name: {
                    "qpos_idx": f.qpos_idx.tolist(),
                    "qvel_idx": f.qvel_idx.tolist(),
                    "body_ids": f.body_ids.tolist(),
                    "actuator_ids": f.actuator_ids.tolist(),
                }
                for f in L.fighters
            },
            "action_mapping": mapping,
            "bodies": list(names.BODIES),
            "joints": list(names.JOINTS),
            "policy_hz": self.cfg.sim.policy_hz,
            "sim_dt_s": self.cfg.sim.sim_dt_s,
            "substeps": self.cfg.derived.substeps,
            "reward_form": self.cfg.disc.reward_form,
            "config": self.cfg.to_dict(),
            "config_hash": self.cfg.hash(),
            "arena_sha256": self.arena_sha256,
        }
