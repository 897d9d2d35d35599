"""Networks: MLPs, running normalisers, the per-fighter actor and the centralised critic."""

from __future__ import annotations

import torch
from torch import nn

from aip.distributed import SINGLE, Ranks


def mlp(in_size: int, hidden: list[int], out_size: int) -> nn.Sequential:
    """Linear-ReLU stack: in -> hidden[0] -> ... -> hidden[-1] -> out (no output activation)."""
    layers: list[nn.Module] = []
    last = in_size
    for width in hidden:
        layers += [nn.Linear(last, width), nn.ReLU()]
        last = width
    layers.append(nn.Linear(last, out_size))
    return nn.Sequential(*layers)


# ---------------------------------------------------------------------------------------------
# Running normalisers
# ---------------------------------------------------------------------------------------------


class RunningNorm(nn.Module):
    """Per-feature running mean and variance (parallel Welford); normalise and clip.

    The statistics are buffers, so they are saved in the state dict and travel with the actor
    into the exported graph.
    """

    def __init__(self, size: int, clip: float = 5.0, eps: float = 1e-5):
        super().__init__()
        self.register_buffer("mean", torch.zeros(size, dtype=torch.float64))
        self.register_buffer("var", torch.ones(size, dtype=torch.float64))
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))
        self.clip = clip
        self.eps = eps

    @torch.no_grad()
    def update(self, x: torch.Tensor, ranks: Ranks = SINGLE) -> None:
        """Take in the rows of x (..., size): of every rank's x together when there are several."""
        x = x.reshape(-1, x.shape[-1]).to(torch.float64)
        n, batch_mean, batch_var = ranks.moments(x)
        if n == 0:
            return
        total = self.count + n
        delta = batch_mean - self.mean
        self.mean += delta * n / total
        m2 = self.var * self.count + batch_var * n + delta**2 * self.count * n / total
        self.var.copy_(m2 / total)
        self.count.copy_(total)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        mean = self.mean.to(x.dtype)
        std = torch.sqrt(self.var.to(x.dtype) + self.eps)
        return torch.clamp((x - mean) / std, -self.clip, self.clip)


class ValueNorm(nn.Module):
    """Running (EMA) mean and variance of the returns per fighter, for value normalisation."""

    def __init__(self, size: int, beta: float = 0.995, eps: float = 1e-5):
        super().__init__()
        self.register_buffer("mean", torch.zeros(size, dtype=torch.float64))
        self.register_buffer("mean_sq", torch.zeros(size, dtype=torch.float64))
        self.register_buffer("debias", torch.zeros((), dtype=torch.float64))
        self.beta = beta
        self.eps = eps

    @torch.no_grad()
    def update(self, x: torch.Tensor, ranks: Ranks = SINGLE) -> None:
        """One EMA step with the returns x (..., size): of every rank's x together when there
        are several."""
        x = x.reshape(-1, x.shape[-1]).to(torch.float64)
        mean, mean_sq = ranks.row_means(x, x**2)
        self.mean.mul_(self.beta).add_(mean * (1 - self.beta))
        self.mean_sq.mul_(self.beta).add_(mean_sq * (1 - self.beta))
        self.debias.mul_(self.beta).add_(1 - self.beta)

    def stats(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Debiased mean and std; (0, 1) before the first update."""
        if float(self.debias) == 0.0:
            return torch.zeros_like(self.mean).float(), torch.ones_like(self.mean).float()
        d = torch.clamp(self.debias, min=self.eps)
        mean = self.mean / d
        var = torch.clamp(self.mean_sq / d - mean**2, min=1e-2)
        return mean.float(), torch.sqrt(var).float()

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        mean, std = self.stats()
        return (x - mean) / std

    def denormalize(self, x: torch.Tensor) -> torch.Tensor:
        mean, std = self.stats()
        return x * std + mean


# ---------------------------------------------------------------------------------------------
# Actor (one per fighter) and centralised critic
# ---------------------------------------------------------------------------------------------


class Actor(nn.Module):
    """Gaussian policy with a fixed standard deviation (AMP style): mean = MLP(norm(obs))."""

    def __init__(self, obs_size: int, act_size: int, hidden: list[int], action_std: float):
        super().__init__()
        self.obs_norm = RunningNorm(obs_size)
        self.net = mlp(obs_size, hidden, act_size)
        # small last layer so that the first actions stay near the middle of the joint ranges
        nn.init.uniform_(self.net[-1].weight, -0.01, 0.01)
        nn.init.zeros_(self.net[-1].bias)
        self.register_buffer(
            "log_std", torch.full((act_size,), float(torch.log(torch.tensor(action_std))))
        )

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """The action mean (deterministic policy): what the exporter puts into the graph."""
        return self.net(self.obs_norm(obs))

    def dist(self, obs: torch.Tensor) -> torch.distributions.Normal:
        mean = self(obs)
        return torch.distributions.Normal(mean, torch.exp(self.log_std).expand_as(mean))


class CommandActor(nn.Module):
    """Categorical policy of a commanded fighter (aip.commanded_fighters): logits over its K
    actions (0: no new command, k: command k - 1) = MLP(norm(obs))."""

    def __init__(self, obs_size: int, num_actions: int, hidden: list[int], keep_logit: float = 0.0):
        super().__init__()
        self.obs_norm = RunningNorm(obs_size)
        self.net = mlp(obs_size, hidden, num_actions)
        # small last layer: the first policy is near its initial preference, keep_logit for action 0
        nn.init.uniform_(self.net[-1].weight, -0.01, 0.01)
        nn.init.zeros_(self.net[-1].bias)
        with torch.no_grad():
            self.net[-1].bias[0] = keep_logit

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """The logits (..., K)."""
        return self.net(self.obs_norm(obs))

    def dist(self, obs: torch.Tensor) -> torch.distributions.Categorical:
        return torch.distributions.Categorical(logits=self(obs))


class CentralCritic(nn.Module):
    """MAPPO critic: sees both fighters' observations, outputs one (normalised) value each.

    For fighter i its input is [o_i, o_-i] (own observation first), and one shared MLP serves
    both fighters, so the critic is symmetric in the roles; a role flag tells them apart.
    """

    def __init__(self, obs_size: int, hidden: list[int], num_fighters: int = 2):
        super().__init__()
        self.num_fighters = num_fighters
        self.obs_norm = RunningNorm(obs_size)
        self.net = mlp(num_fighters * obs_size + num_fighters, hidden, 1)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """obs (..., F, obs_size) of all fighters -> normalised values (..., F)."""
        x = self.obs_norm(obs)
        F = self.num_fighters
        eye = torch.eye(F, dtype=x.dtype, device=x.device).expand(x.shape[:-2] + (F, F))
        inputs = []
        for i in range(F):
            order = [i] + [j for j in range(F) if j != i]
            inputs.append(x[..., order, :].flatten(-2))
        return self.net(torch.cat([torch.stack(inputs, -2), eye], -1)).squeeze(-1)
