"""Numerical units of the learner against hand-worked values: GAE, gradient penalty, reward
forms, discriminator loss, replay buffer, normalisers, one PPO update."""

from __future__ import annotations

import copy
import math

import pytest
import torch

from aip.discriminator import (
    Discriminator,
    adversarial_loss,
    disc_loss,
    gradient_penalty,
    style_reward,
)
from aip.networks import Actor, CentralCritic, RunningNorm, ValueNorm
from aip.ppo import PPOHyper, action_bound_loss, gae, ppo_update
from aip.replay import ReplayBuffer

# ---------------------------------------------------------------------------------------------
# GAE
# ---------------------------------------------------------------------------------------------

R = torch.tensor([1.0, 2.0, 3.0])
V = torch.tensor([0.5, 0.6, 0.7])
NV = torch.tensor([0.6, 0.7, 0.8])


def test_gae_without_episode_end():
    adv, ret = gae(R, V, NV, torch.zeros(3), torch.zeros(3), gamma=0.9, lam=0.8)
    # delta = [1.04, 2.03, 3.02]; A2 = 3.02, A1 = 2.03 + 0.72 * 3.02, A0 = 1.04 + 0.72 * A1
    torch.testing.assert_close(adv, torch.tensor([4.067168, 4.2044, 3.02]))
    torch.testing.assert_close(ret, adv + V)


def test_gae_terminated_cuts_bootstrap_and_recursion():
    term = torch.tensor([0.0, 1.0, 0.0])
    adv, _ = gae(R, V, NV, term, term, gamma=0.9, lam=0.8)
    # delta1 = 2 - 0.6 (no bootstrap); A1 = 1.4 (recursion cut); A0 = 1.04 + 0.72 * 1.4
    torch.testing.assert_close(adv, torch.tensor([2.048, 1.4, 3.02]))


def test_gae_truncated_bootstraps_but_cuts_recursion():
    done = torch.tensor([0.0, 1.0, 0.0])
    adv, _ = gae(R, V, NV, torch.zeros(3), done, gamma=0.9, lam=0.8)
    torch.testing.assert_close(adv, torch.tensor([1.04 + 0.72 * 2.03, 2.03, 3.02]))


def test_gae_broadcasts_done_over_fighters():
    r = R[:, None, None].expand(3, 1, 2)
    v, nv = V[:, None, None].expand(3, 1, 2), NV[:, None, None].expand(3, 1, 2)
    term = torch.zeros(3, 1, 2)
    term[1, 0, 1] = 1.0  # fighter 1 fell at t=1, fighter 0 did not (episode ends for both)
    done = torch.tensor([0.0, 1.0, 0.0])[:, None, None]
    adv, _ = gae(r, v, nv, term, done, gamma=0.9, lam=0.8)
    torch.testing.assert_close(adv[:, 0, 0], torch.tensor([1.04 + 0.72 * 2.03, 2.03, 3.02]))
    torch.testing.assert_close(adv[:, 0, 1], torch.tensor([2.048, 1.4, 3.02]))


# ---------------------------------------------------------------------------------------------
# Gradient penalty, discriminator loss, reward forms
# ---------------------------------------------------------------------------------------------


def test_gradient_penalty_linear():
    disc = Discriminator(2, hidden=[])
    with torch.no_grad():
        disc.net[0].weight.copy_(torch.tensor([[3.0, -4.0]]))
        disc.net[0].bias.fill_(0.5)
    gp, logit = gradient_penalty(disc, torch.randn(7, 2))
    assert gp.item() == pytest.approx(25.0)  # |w|^2 for every sample
    assert logit.shape == (7,)


def test_gradient_penalty_relu_by_hand():
    disc = Discriminator(2, hidden=[2])
    with torch.no_grad():
        disc.net[0].weight.copy_(torch.tensor([[1.0, 0.0], [0.0, 2.0]]))
        disc.net[0].bias.zero_()
        disc.net[2].weight.copy_(torch.tensor([[1.0, 1.0]]))
        disc.net[2].bias.zero_()
    # x = (1, 1): both units on, grad = (1, 2), |g|^2 = 5; x = (1, -1): second off, grad = (1, 0)
    gp, _ = gradient_penalty(disc, torch.tensor([[1.0, 1.0], [1.0, -1.0]]))
    assert gp.item() == pytest.approx(3.0)


def test_gradient_penalty_is_on_normalised_input_and_differentiable():
    disc = Discriminator(3, hidden=[8])
    disc.set_input_stats(torch.randn(100, 3) * 5 + 2)
    real = torch.randn(16, 3)
    loss, m = disc_loss(
        disc, real, torch.randn(16, 3), "bce", w_gp=5.0, w_logit_reg=0.0, w_weight_decay=0.0
    )
    loss.backward()
    assert all(p.grad is not None and torch.isfinite(p.grad).all() for p in disc.parameters())
    assert m["grad_penalty"] > 0


def test_reward_forms():
    logits = torch.tensor([0.0, 1.0, -1.0, 3.0, 100.0])
    bce = style_reward(logits, "bce", reward_max=10.0)
    # -log(1 - sigmoid(l)) = log(1 + e^l): l = 1 -> 1.3133, l = -1 -> 0.3133, l = 3 -> 3.0486
    expected = [math.log(2), 1.3133, 0.3133, 3.0486, 10.0]
    torch.testing.assert_close(bce, torch.tensor(expected), atol=1e-4, rtol=0)
    ls = style_reward(logits, "lsgan", reward_max=10.0)
    torch.testing.assert_close(ls, torch.tensor([0.75, 1.0, 0.0, 0.0, 0.0]))
    with pytest.raises(ValueError, match="bce"):
        style_reward(logits, "wgan", 1.0)


def test_adversarial_loss_values():
    z = torch.zeros(4)
    assert adversarial_loss(z, z, "bce").item() == pytest.approx(2 * math.log(2))
    assert adversarial_loss(torch.ones(4), -torch.ones(4), "lsgan").item() == pytest.approx(0.0)
    assert adversarial_loss(z, z, "lsgan").item() == pytest.approx(1.0)


def test_disc_loss_regularisers_add_up():
    disc = Discriminator(2, hidden=[3])
    real, fake = torch.randn(8, 2), torch.randn(8, 2)
    base, m = disc_loss(disc, real, fake, "bce", 0.0, 0.0, 0.0)
    w_last = (disc.net[-1].weight ** 2).sum()
    w_hidden = (disc.net[0].weight ** 2).sum()
    total, _ = disc_loss(disc, real, fake, "bce", 2.0, 0.05, 1e-3)
    assert total.item() == pytest.approx(
        base.item()
        + 2.0 * m["grad_penalty"].item()
        + 0.05 * w_last.item()
        + 1e-3 * w_hidden.item(),
        rel=1e-5,
    )


# ---------------------------------------------------------------------------------------------
# Replay buffer and normalisers
# ---------------------------------------------------------------------------------------------


def test_replay_ring_overwrites_oldest_and_round_trips():
    buf = ReplayBuffer(5, 1)
    buf.add(torch.arange(3.0)[:, None])
    buf.add(torch.arange(3.0, 7.0)[:, None])  # 7 rows into 5: rows 0, 1 overwritten
    assert len(buf) == 5
    assert sorted(buf.data[:, 0].tolist()) == [2.0, 3.0, 4.0, 5.0, 6.0]
    other = ReplayBuffer(5, 1)
    other.load_state_dict(buf.state_dict())
    g1, g2 = torch.Generator().manual_seed(0), torch.Generator().manual_seed(0)
    torch.testing.assert_close(buf.sample(9, g1), other.sample(9, g2))
    buf.add(torch.tensor([[7.0]]))
    other.add(torch.tensor([[7.0]]))
    torch.testing.assert_close(buf.data, other.data)


def test_running_norm_matches_batch_statistics():
    x = torch.randn(1000, 3, dtype=torch.float64) * torch.tensor([1.0, 2.0, 3.0]) + 4.0
    norm = RunningNorm(3)
    for chunk in x.split(137):
        norm.update(chunk)
    torch.testing.assert_close(norm.mean, x.mean(0))
    torch.testing.assert_close(norm.var, x.var(0, unbiased=False))


def test_value_norm_round_trip():
    vn = ValueNorm(2, beta=0.9)
    x0 = torch.randn(4, 2)
    torch.testing.assert_close(vn.denormalize(x0), x0)  # identity before any data
    for _ in range(50):
        vn.update(torch.randn(64, 2) * 3 + torch.tensor([5.0, -1.0]))
    mean, std = vn.stats()
    assert mean[0] == pytest.approx(5.0, abs=0.5) and std[0] == pytest.approx(3.0, abs=0.5)
    x = torch.randn(4, 2)
    torch.testing.assert_close(vn.denormalize(vn.normalize(x)), x)


def test_action_bound_loss():
    mean = torch.tensor([[0.5, -0.5], [1.5, -3.0]])
    torch.testing.assert_close(action_bound_loss(mean), torch.tensor([0.0, 0.25 + 4.0]))


# ---------------------------------------------------------------------------------------------
# One MAPPO update
# ---------------------------------------------------------------------------------------------


def test_ppo_update_moves_toward_advantage():
    torch.manual_seed(0)
    obs_size, A, B = 4, 2, 64
    actors = [Actor(obs_size, A, [16], action_std=0.5) for _ in range(2)]
    critic = CentralCritic(obs_size, [16], 2)
    obs = torch.randn(B, 2, obs_size)
    with torch.no_grad():
        means = torch.stack([a(obs[:, f]) for f, a in enumerate(actors)], 1)
    actions = means + 0.5 * torch.randn(B, 2, A)
    logp = torch.stack(
        [actors[f].dist(obs[:, f]).log_prob(actions[:, f]).sum(-1) for f in range(2)], 1
    ).detach()
    adv = actions.sum(-1)  # reward actions with a large sum
    batch = {"obs": obs, "actions": actions, "logp": logp, "advantages": adv, "returns": adv}
    opts = [torch.optim.Adam(a.parameters(), lr=1e-2) for a in actors]
    metrics = ppo_update(
        actors,
        critic,
        opts,
        torch.optim.Adam(critic.parameters(), 1e-3),
        ValueNorm(2),
        batch,
        PPOHyper(0.2, 4, 2, 10.0, 1.0, 1.0),
        ("red", "blue"),
        torch.Generator().manual_seed(0),
    )
    for name in ("red", "blue"):
        assert math.isfinite(metrics[f"ppo/{name}/policy_loss"])
    with torch.no_grad():
        after = torch.stack([a(obs[:, f]) for f, a in enumerate(actors)], 1)
    assert (after.sum(-1) - means.sum(-1)).mean() > 0.05


def test_frechet_distance():
    import numpy as np

    sys_path_trainer()
    from evaluate import frechet_distance

    rng = np.random.default_rng(0)
    a = rng.normal(size=(4000, 3))
    assert frechet_distance(a, a) == pytest.approx(0.0, abs=1e-6)
    # same covariance, mean shifted by (1, 2, 2): distance |shift|^2 = 9
    assert frechet_distance(a, a + np.array([1.0, 2.0, 2.0])) == pytest.approx(9.0, rel=1e-6)
    # N(0, I) vs N(0, 4 I) in 3-d: 3 * (1 + 4 - 2 * 2) = 3
    assert frechet_distance(
        rng.normal(size=(200000, 3)), 2 * rng.normal(size=(200000, 3))
    ) == pytest.approx(3.0, rel=0.02)


def sys_path_trainer():
    import sys
    from pathlib import Path

    path = str(Path(__file__).resolve().parents[2] / "trainer")
    if path not in sys.path:
        sys.path.insert(0, path)


def test_ppo_update_leaves_out_the_steps_a_fighter_did_not_act():
    """Blue did not act in half the rows (a partner): whatever stands there changes nothing."""
    torch.manual_seed(1)
    obs_size, A, B = 4, 2, 64
    start = [Actor(obs_size, A, [16], action_std=0.5) for _ in range(2)]
    obs = torch.randn(B, 2, obs_size)
    with torch.no_grad():
        means = torch.stack([a(obs[:, f]) for f, a in enumerate(start)], 1)
    actions = means + 0.5 * torch.randn(B, 2, A)
    logp = torch.stack(
        [start[f].dist(obs[:, f]).log_prob(actions[:, f]).sum(-1) for f in range(2)], 1
    ).detach()
    acting = torch.ones(B, 2, dtype=torch.bool)
    acting[::2, 1] = False

    def update(adv, acts, lp):
        actors = copy.deepcopy(start)
        critic = CentralCritic(obs_size, [16], 2)
        torch.manual_seed(5)
        critic.load_state_dict(CentralCritic(obs_size, [16], 2).state_dict())
        batch = {"obs": obs, "actions": acts, "logp": lp, "advantages": adv,
                 "returns": torch.zeros(B, 2), "acting": acting}
        ppo_update(
            actors, critic, [torch.optim.Adam(a.parameters(), lr=1e-2) for a in actors],
            torch.optim.Adam(critic.parameters(), 1e-3), ValueNorm(2), batch,
            PPOHyper(0.2, 2, 2, 10.0, 1.0, 1.0), ("red", "blue"), torch.Generator().manual_seed(0),
        )
        return actors

    adv = actions.sum(-1)
    clean = update(adv, actions, logp)
    junk_adv, junk_act, junk_lp = adv.clone(), actions.clone(), logp.clone()
    junk_adv[~acting] = -1e6
    junk_act[~acting] = 50.0
    junk_lp[~acting] = -1e4
    junk = update(junk_adv, junk_act, junk_lp)
    for a, b in zip(clean, junk):
        for p, q in zip(a.parameters(), b.parameters()):
            assert torch.equal(p, q)
    # and the rows it did act in still count: blue moved
    moved = [not torch.equal(p, q) for p, q in zip(start[1].parameters(), clean[1].parameters())]
    assert any(moved)
