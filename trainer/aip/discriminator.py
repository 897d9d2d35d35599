"""Discriminators: the per-fighter interaction discriminators D_i and the common motion prior.

A discriminator is an MLP that gives one logit per transition: high for dataset ("real")
transitions, low for the agents' ("fake") ones. Its loss (AMP):

    L = L_adv + w_gp * L_gp + w_logit_reg * |W_logit|^2 + w_weight_decay * sum |W_hidden|^2
    L_adv (bce)   = softplus(-l_real) + softplus(l_fake)                 (binary cross-entropy)
    L_adv (lsgan) = 0.5 * ((l_real - 1)^2 + (l_fake + 1)^2)              (least squares)
    L_gp          = mean over real samples of |d logit / d x|^2          (x: normalised input)

and its reward for a transition with logit l:

    bce:   r = -log(1 - sigmoid(l)) = softplus(l), clipped at reward_max
    lsgan: r = max(0, 1 - 0.25 (l - 1)^2)
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from aip.networks import mlp


class Discriminator(nn.Module):
    """MLP discriminator with a fixed input normaliser (mean/std of the dataset samples)."""

    def __init__(self, in_size: int, hidden: list[int]):
        super().__init__()
        self.register_buffer("in_mean", torch.zeros(in_size))
        self.register_buffer("in_std", torch.ones(in_size))
        self.net = mlp(in_size, hidden, 1)

    def set_input_stats(self, data: torch.Tensor) -> None:
        """Fix the input normaliser from dataset samples (N, in_size)."""
        self.in_mean.copy_(data.mean(0))
        self.in_std.copy_(data.std(0).clamp(min=1e-2))

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.in_mean) / self.in_std

    def logits_normalized(self, xn: torch.Tensor) -> torch.Tensor:
        return self.net(xn).squeeze(-1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Raw (unnormalised) input (..., in_size) -> logits (...,)."""
        return self.logits_normalized(self.normalize(x))

    def logit_layer(self) -> nn.Linear:
        return self.net[-1]

    def hidden_layers(self) -> list[nn.Linear]:
        return [m for m in self.net[:-1] if isinstance(m, nn.Linear)]


# ---------------------------------------------------------------------------------------------
# Loss pieces
# ---------------------------------------------------------------------------------------------


def adversarial_loss(logit_real: torch.Tensor, logit_fake: torch.Tensor, form: str) -> torch.Tensor:
    if form == "bce":
        return F.softplus(-logit_real).mean() + F.softplus(logit_fake).mean()
    if form == "lsgan":
        return 0.5 * (((logit_real - 1.0) ** 2).mean() + ((logit_fake + 1.0) ** 2).mean())
    raise ValueError(f"reward form must be 'bce' or 'lsgan', got {form!r}")


def gradient_penalty(
    disc: Discriminator, real_normalized: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Mean squared gradient norm of the logit w.r.t. normalised real inputs; also the logits."""
    x = real_normalized.detach().requires_grad_(True)
    logit = disc.logits_normalized(x)
    (grad,) = torch.autograd.grad(logit.sum(), x, create_graph=True)
    return (grad**2).sum(-1).mean(), logit


def disc_loss(
    disc: Discriminator,
    real: torch.Tensor,
    fake: torch.Tensor,
    form: str,
    w_gp: float,
    w_logit_reg: float,
    w_weight_decay: float,
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """Total loss for one minibatch of raw real and fake inputs, and its metrics (detached)."""
    gp, logit_real = gradient_penalty(disc, disc.normalize(real))
    logit_fake = disc(fake)
    adv = adversarial_loss(logit_real, logit_fake, form)
    logit_reg = (disc.logit_layer().weight ** 2).sum()
    weight_decay = sum((m.weight**2).sum() for m in disc.hidden_layers())
    loss = adv + w_gp * gp + w_logit_reg * logit_reg + w_weight_decay * weight_decay
    metrics = {
        "loss": loss.detach(),
        "loss_adv": adv.detach(),
        "grad_penalty": gp.detach(),
        "acc_real": (logit_real > 0).float().mean().detach(),
        "acc_fake": (logit_fake < 0).float().mean().detach(),
        "logit_real": logit_real.mean().detach(),
        "logit_fake": logit_fake.mean().detach(),
    }
    return loss, metrics


def style_reward(logit: torch.Tensor, form: str, reward_max: float) -> torch.Tensor:
    """Reward of transitions from their logits (see the module doc)."""
    if form == "bce":
        # -log(1 - sigmoid(l)) == softplus(l), computed without cancellation
        return torch.clamp(F.softplus(logit), max=reward_max)
    if form == "lsgan":
        return torch.clamp(1.0 - 0.25 * (logit - 1.0) ** 2, min=0.0)
    raise ValueError(f"reward form must be 'bce' or 'lsgan', got {form!r}")
