"""MAPPO: one actor per fighter, a centralised critic, GAE, clipped surrogate, value normalisation.

Rollout tensors are time-major and keyed by fighter on the third axis:
    obs (T, N, F, O), actions (T, N, F, A), logp (T, N, F), values / next_values (T, N, F)
    rewards (T, N, F), terminated (T, N, F), done (T, N)
where `values` and `next_values` are denormalised critic outputs at s_t and at s_{t+1} (the
state the step reached, before any reset), `terminated` is 1 where fighter f's episode ended
in a failure state (no bootstrap) and `done` is 1 where the episode ended for any reason
(the advantage recursion stops there).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from aip.distributed import SINGLE, Ranks
from aip.networks import Actor, CentralCritic, ValueNorm

# ---------------------------------------------------------------------------------------------
# Generalised advantage estimation
# ---------------------------------------------------------------------------------------------


def gae(
    rewards: torch.Tensor,
    values: torch.Tensor,
    next_values: torch.Tensor,
    terminated: torch.Tensor,
    done: torch.Tensor,
    gamma: float,
    lam: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Advantages and returns, (T, ...) each.

    delta_t = r_t + gamma * (1 - terminated_t) * V(s_{t+1}) - V(s_t)
    A_t     = delta_t + gamma * lam * (1 - done_t) * A_{t+1}
    `done` broadcasts against rewards (e.g. (T, N, 1) against (T, N, F)).
    """
    T = rewards.shape[0]
    not_term = 1.0 - terminated.to(rewards.dtype)
    not_done = 1.0 - done.to(rewards.dtype)
    adv = torch.zeros_like(rewards)
    last = torch.zeros_like(rewards[0])
    for t in reversed(range(T)):
        delta = rewards[t] + gamma * not_term[t] * next_values[t] - values[t]
        last = delta + gamma * lam * not_done[t] * last
        adv[t] = last
    return adv, adv + values


# ---------------------------------------------------------------------------------------------
# The update
# ---------------------------------------------------------------------------------------------


@dataclass
class PPOHyper:
    clip: float
    epochs: int
    minibatches: int
    bound_coef: float
    value_coef: float
    max_grad_norm: float
    entropy_coef: float = 0.0  # categorical policies only (commanded fighters)


def minibatch_indices(rows: int, minibatches: int, generator: torch.Generator) -> list[torch.Tensor]:
    """One epoch's minibatches: a random partition of the rows into `minibatches` parts of
    rows // minibatches (the remainder sits the epoch out)."""
    perm = torch.randperm(rows, generator=generator)
    mb = rows // minibatches
    return [perm[k * mb : (k + 1) * mb] for k in range(minibatches)]


def action_bound_loss(mean: torch.Tensor, bound: float = 1.0) -> torch.Tensor:
    """Penalty on action means outside [-bound, bound] (AMP), per sample (...,)."""
    over = torch.clamp(mean - bound, min=0.0) ** 2
    under = torch.clamp(mean + bound, max=0.0) ** 2
    return (over + under).sum(-1)


def ppo_update(
    actors: list[Actor],
    critic: CentralCritic,
    actor_opts: list[torch.optim.Optimizer],
    critic_opt: torch.optim.Optimizer,
    value_norm: ValueNorm,
    batch: dict[str, torch.Tensor],
    hp: PPOHyper,
    fighters: tuple[str, ...],
    generator: torch.Generator,
    ranks: Ranks = SINGLE,
) -> dict[str, float]:
    """Epochs of minibatch updates on a flattened rollout.

    batch holds (B, F, ...) tensors: obs, actions, logp, advantages, returns (denormalised),
    and optionally acting (B, F) bool: rows where fighter f did not act (a partner, aip.partner)
    are left out of f's policy and value losses, and decides (B, F) bool: rows where f's action
    was not issued (commanded fighters between decisions) are left out of its policy loss.
    Actors whose dist is Categorical (aip.networks.CommandActor) take integer actions (B, F),
    have no bound loss and get the entropy bonus hp.entropy_coef.
    Returns metrics keyed `ppo/<fighter>/<name>` and `ppo/critic/<name>`, averaged over steps.

    With several ranks (aip.distributed) each holds its own batch, and the update is the one of
    the union of the batches: advantage and return statistics are taken over all of them, and
    minibatch k is the union of the ranks' minibatches k (each rank shuffles its own rows), its
    gradients combined so that the step is the one of the mean loss over the union's rows.
    The metrics are this rank's.
    """
    B = batch["obs"].shape[0]
    acting = batch.get("acting")
    acting = torch.ones_like(batch["logp"], dtype=torch.bool) if acting is None else acting
    decides = batch.get("decides")
    n = acting.sum(0).float()
    adv = torch.where(acting, batch["advantages"], 0.0)
    adv_sum = adv.sum(0)
    ranks.sum_(n, adv_sum)
    n = n.clamp(min=1)
    mean = adv_sum / n
    sq = (torch.where(acting, adv - mean, 0.0) ** 2).sum(0)
    ranks.sum_(sq)
    std = sq.div((n - 1).clamp(min=1.0)).sqrt()
    adv = (adv - mean) / (std + 1e-8)  # per fighter, over its own steps (of every rank)
    value_norm.update(batch["returns"], ranks)
    returns_n = value_norm.normalize(batch["returns"])

    sums: dict[str, float] = {}
    steps = 0
    for _ in range(hp.epochs):
        for idx in minibatch_indices(B, hp.minibatches, generator):
            idx = idx.to(batch["obs"].device)
            obs = batch["obs"][idx]
            own = acting[idx]
            # the policy loss's rows: the critic still learns from steps between decisions
            pi_own = own if decides is None else own & decides[idx]
            for f, (actor, opt) in enumerate(zip(actors, actor_opts)):
                dist = actor.dist(obs[:, f])
                categorical = isinstance(dist, torch.distributions.Categorical)
                if categorical:
                    logp = dist.log_prob(batch["actions"][idx, f])
                else:
                    logp = dist.log_prob(batch["actions"][idx, f]).sum(-1)
                # rows f did not act in: ratio 1 and no weight (masked before exp, so that
                # nothing there can reach the gradient as 0 * inf)
                ratio = torch.exp(torch.where(pi_own[:, f], logp - batch["logp"][idx, f], 0.0))
                a = adv[idx, f]
                surrogate = torch.min(ratio * a, torch.clamp(ratio, 1 - hp.clip, 1 + hp.clip) * a)
                nf = pi_own[:, f].sum().clamp(min=1)
                policy_loss = -torch.where(pi_own[:, f], surrogate, 0.0).sum() / nf
                if categorical:
                    bound = torch.zeros(())
                    entropy = torch.where(pi_own[:, f], dist.entropy(), 0.0).sum() / nf
                    loss = policy_loss - hp.entropy_coef * entropy
                else:
                    bound = torch.where(pi_own[:, f], action_bound_loss(dist.mean), 0.0).sum() / nf
                    loss = policy_loss + hp.bound_coef * bound
                opt.zero_grad(set_to_none=True)
                (loss * ranks.share(pi_own[:, f].sum())).backward()
                ranks.average_grads(actor)
                grad_norm = nn.utils.clip_grad_norm_(actor.parameters(), hp.max_grad_norm)
                opt.step()
                with torch.no_grad():
                    log_ratio = ratio.log()
                    stats = {
                        f"ppo/{fighters[f]}/policy_loss": policy_loss.item(),
                        f"ppo/{fighters[f]}/bound_loss": bound.item(),
                        f"ppo/{fighters[f]}/clip_frac": ((ratio - 1).abs() > hp.clip)
                        .float()
                        .mean()
                        .item(),
                        f"ppo/{fighters[f]}/approx_kl": ((ratio - 1) - log_ratio).mean().item(),
                        f"ppo/{fighters[f]}/grad_norm": grad_norm.item(),
                    }
                    if categorical:
                        stats[f"ppo/{fighters[f]}/entropy"] = entropy.item()
                for key, v in stats.items():
                    sums[key] = sums.get(key, 0.0) + v

            v_pred = critic(obs)
            v_err = torch.where(own, v_pred - returns_n[idx], 0.0)
            value_loss = 0.5 * (v_err**2).sum() / own.sum().clamp(min=1)
            critic_opt.zero_grad(set_to_none=True)
            (hp.value_coef * value_loss * ranks.share(own.sum())).backward()
            ranks.average_grads(critic)
            grad_norm = nn.utils.clip_grad_norm_(critic.parameters(), hp.max_grad_norm)
            critic_opt.step()
            sums["ppo/critic/value_loss"] = (
                sums.get("ppo/critic/value_loss", 0.0) + value_loss.item()
            )
            sums["ppo/critic/grad_norm"] = sums.get("ppo/critic/grad_norm", 0.0) + grad_norm.item()
            steps += 1
    metrics = {k: v / steps for k, v in sums.items()}
    for f, name in enumerate(fighters):
        metrics[f"ppo/{name}/return_mean"] = batch["returns"][:, f].mean().item()
        metrics[f"ppo/{name}/adv_raw_std"] = batch["advantages"][:, f].std().item()
    return metrics
