"""Partner episodes on the MuJoCo Warp backend (aip.warp_env, Warp's CPU device) against the CPU
backend on the same actions: the physical drive of partners (aip.partner) and the acting
fighter's balance assist (aip.assist), computed on torch tensors by the same functions; the
partners drawn, the resets and terminations, the help applied at one recorded state, and the
numpy and torch paths of the two rule functions. About 25 s with a warm kernel cache."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from test_warp_backend import ROOT, N, arena, train

from aip import assist, partner
from aip.config import load_config
from aip.motion import rotations as rot
from aip.warp_env import WarpArenaEnv, compare, toppling_actions

# a partner in (nearly) every episode (env.partner_frac is below 1), the acting fighter helped
PARTNERS = ["env.partner_frac=0.99", "env.partner_assist=0.3", "env.partner_task_scale=3.0"]
STEPS, SEED = 50, 1


@pytest.fixture(scope="module")
def pair() -> tuple[WarpArenaEnv, object]:
    torch.set_num_threads(1)
    return arena("warp", *PARTNERS), arena("cpu", *PARTNERS)


def falling_actions(env) -> torch.Tensor:
    """Toppling actions three times as strong: the acting fighters fall within a second despite
    the assist (a fall ends the episode), before their own feet meet (box on box: the engines'
    contacts differ there, docs/trainer.md)."""
    return (3 * toppling_actions(N, 2, env.act_size, STEPS)).clamp(-1, 1)


def test_partner_episodes_within_1e5_every_policy_step(pair):
    """Each policy step from the CPU backend's state and partners' bookkeeping: qpos within 1e-5,
    every flag (done, terminated, truncated, failed, hits, acting) and the partners drawn equal."""
    warp, cpu = pair
    warp.reset(seed=SEED), cpu.reset(seed=SEED)
    r = compare(cpu, warp, falling_actions(warp), resync=True)
    assert r["falls"] >= 4 and r["resets"] == r["falls"], r  # falls end episodes here
    assert r["partnered_copy_steps"] >= 0.9 * N * STEPS, r
    assert r["max_dqpos"] <= 1e-5, r
    assert r["first_flag_diff"] == -1 and r["first_partner_diff"] == -1, r
    assert r["max_dtask"] <= 1e-3, r


def test_partner_episodes_free_run_same_partners_resets_and_terminations(pair):
    """Without re-syncing: the same flags every step, the same partners and clip frames drawn, the
    same fresh episodes, the generators in step; the trajectories drift apart slowly (float32)."""
    warp, cpu = pair
    warp.reset(seed=SEED), cpu.reset(seed=SEED)
    assert (cpu.partner >= 0).all() and np.array_equal(cpu.partner, warp.partner)
    r = compare(cpu, warp, falling_actions(warp), resync=False)
    assert r["first_flag_diff"] == -1 and r["first_partner_diff"] == -1, r
    assert r["falls"] >= 4 and r["reset_max_dqpos"] == 0.0, r
    assert warp.rng.bit_generator.state == cpu.rng.bit_generator.state
    assert r["max_dqpos"] < 1e-3 and r["max_dtarget"] < 1e-3, r


def test_applied_help_matches_the_cpu_backends_at_a_recorded_state(pair):
    """The applied forces of the coming physics step, from one state reached by the CPU backend:
    gravity cancelled on the partner's bodies, its root spring, the acting fighter's assist, and
    none in a copy without a partner."""
    warp, cpu = pair
    cpu.reset(seed=SEED)
    for a in falling_actions(cpu)[:8]:  # leaning beyond the free lean, not yet down
        cpu.step(a)
    warp.load_state_dict(cpu.state_dict())
    cpu.partner[0] = warp.partner[0] = -1  # copy 0 without a partner
    cpu.xfrc[:] = 0.0
    cpu._apply_help(np.arange(N))
    warp._send_partners()
    warp._apply_help()
    want, got = cpu.xfrc, warp.xfrc.numpy().astype(np.float64)
    assert not want[0].any() and not got[0].any()
    roots = cpu._body_idx[:, 0]
    for c in range(1, N):
        p, bodies = cpu.partner[c], cpu._subtree[cpu.partner[c]]
        weight = cpu._gravity * cpu.model.body_mass[bodies]
        assert want[c, bodies[1:], 2] == pytest.approx(weight[1:])  # the root's first: it has the spring too
        assert np.abs(want[c, roots[p], 0:3] - [0.0, 0.0, weight[0]]).max() > 1.0  # the root spring pulls
    assisted = [c for c in range(1, N) if np.abs(want[c, roots[1 - cpu.partner[c]], 3:6]).max() > 1.0]
    assert assisted, "no acting fighter leans beyond the free lean: the state does not test the assist"
    # float32 positions (6e-8 m at 1 m) times the root spring's stiffness (25 kN/m): about 1e-3 N
    scale = np.abs(want).max()
    assert np.abs(got - want).max() <= 5e-5 * scale, np.abs(got - want).max() / scale


def random_inputs(k: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = rot.normalize(rng.normal(size=(k, 4)))
    target_q = rot.normalize(rng.normal(size=(k, 4)))
    target_q[: k // 4] = q[: k // 4]  # on target: the rotation vector's zero-angle branch
    pos = rng.normal(size=(k, 3))
    return dict(
        pos=pos, quat=q, lin_vel=3 * rng.normal(size=(k, 3)), ang_vel=4 * rng.normal(size=(k, 3)),
        # near (uncapped) and far (capped) targets
        target_pos=pos + rng.normal(size=(k, 3)) * np.where(rng.random((k, 1)) < 0.5, 0.01, 2.0),
        target_quat=target_q, target_lin_vel=rng.normal(size=(k, 3)), target_ang_vel=rng.normal(size=(k, 3)),
        com=rng.normal(size=(k, 3)) * [0.3, 0.3, 0.5] + [0.0, 0.0, 0.9], support=0.05 * rng.normal(size=(k, 3)),
    )  # fmt: skip


def test_rule_functions_agree_on_numpy_and_torch_in_float64():
    """partner.root_wrench and assist.balance_torque on numpy arrays and on float64 tensors: to
    1e-9 (relative), in batches mixing capped and uncapped, leaning and upright rows."""
    worst = 0.0
    for seed in range(5):
        x = random_inputs(256, seed)
        t = {k: torch.from_numpy(v) for k, v in x.items()}
        keys = ["pos", "quat", "lin_vel", "ang_vel", "target_pos", "target_quat"]
        for moving in (False, True):
            extra = ["target_lin_vel", "target_ang_vel"] if moving else []
            a = partner.root_wrench(*(x[k] for k in keys), 70.0, 9.81, *(x[k] for k in extra))
            b = partner.root_wrench(*(t[k] for k in keys), 70.0, 9.81, *(t[k] for k in extra))
            for u, v in zip(a, b):
                assert isinstance(v, torch.Tensor) and v.dtype == torch.float64
                worst = max(worst, float(np.abs(u - v.numpy()).max() / np.abs(u).max()))
        for strength in (0.0, 0.3, 1.0):
            a = assist.balance_torque(x["com"], x["support"], x["quat"], x["ang_vel"], 70.0, 9.81, strength)
            b = assist.balance_torque(t["com"], t["support"], t["quat"], t["ang_vel"], 70.0, 9.81, strength)
            assert isinstance(b, torch.Tensor) and ((a != 0).any(-1) == (b != 0).any(-1).numpy()).all()
            if strength:
                worst = max(worst, float(np.abs(a - b.numpy()).max() / np.abs(a).max()))
    assert worst <= 1e-9, worst


def test_partner_training_runs_on_warp(tmp_path):
    """The spar_partner configs load on warp (tracked partners: test_warp_commanded.py), and two
    iterations of smoke_warp.toml with partners and the assist train."""
    for name in ("spar_partner.toml", "spar_partner_assist.toml"):
        load_config(ROOT / "trainer" / "configs" / name, ["sim.backend=warp"])
    smoke = ROOT / "trainer" / "configs" / "smoke_warp.toml"
    over = [f"run.runs_dir={json.dumps(str(tmp_path))}", "run.iterations=2", *PARTNERS[1:], "env.partner_frac=0.5"]
    agent = train.train(load_config(smoke, over), tmp_path, resume=False)
    assert isinstance(agent.env, WarpArenaEnv) and (agent.env.partner >= 0).any()
    for actor in agent.state_dict()["actors"]:
        assert all(torch.isfinite(w).all() for w in actor.values())
