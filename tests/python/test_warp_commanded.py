"""The tracked drive on the MuJoCo Warp backend (aip.warp_drive, Warp's CPU device) against the
CPU backend on the same actions from the same seed: commanded fighters with tracked partners
(spar_commanded's drive), proposed fighters, and tracked partners of policy fighters with the
assist; qpos, every flag, the decisions, the clip players' commands and clips, the partners, the
resets and the generator; a short training of commanded fighters with partners on warp that
resumes bit for bit. About 45 s with a warm kernel cache."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from drive_checks import assert_resume_is_exact, overrides
from test_warp_backend import ROOT

from aip import names
from aip.config import load_config
from aip.demo_data import build_demo_data, synthetic_sets
from aip.env import ArenaEnv, ArenaLayout, load_arena, make_env
from aip.tracked_drive import DEFAULT_CLIPS
from aip.warp_drive import WarpTrackedDrive
from aip.warp_env import WarpArenaEnv, toppling_actions

N = 4
CONFIGS = ROOT / "trainer" / "configs"
# the tracker the cases' seeds were chosen with (clear of the contacts the engines resolve
# differently, docs/trainer.md): another tracker walks the boxers into other contacts
TRACKER = ROOT / "trainer" / "weights" / "tracker_dur" / "policy.pt"
SMOKE = CONFIGS / "smoke_commanded.toml"
# (config, overrides, seed, steps): short episodes (truncations) and joint-velocity noise at the
# starts strong enough to topple some boxers (falls); commanded fighters decide every other step
# with partners in half the episodes (their command players choose), proposed fighters compose
# their references, policy fighters topple against tracked partners with the assist.
CASES = {
    "commanded": (SMOKE, [f"env.fighter_tracker={TRACKER}", "env.episode_s=1.0", "env.rsi_keyframe_qvel_noise=3.0", "env.partner_frac=0.5",
                          "env.partner_drive=tracked", "env.commit_moves=true"], 3, 60),
    "proposed": (CONFIGS / "smoke_proposed.toml", [f"env.fighter_tracker={TRACKER}", "env.episode_s=1.0", "env.rsi_keyframe_qvel_noise=2.0"], 3, 40),
    "tracked_partners": (None, ["env.episode_s=1.0", "env.partner_frac=0.7", "env.partner_drive=tracked",
                                f"env.partner_tracker={TRACKER}", "env.partner_assist=0.3",
                                "env.task_w_strike=0.5", "env.task_w_hit=1.0"], 1, 40),
}  # fmt: skip
PROPOSAL_SCALE = 0.3
FLAGS = ("terminated", "done", "truncated", "sim_failed", "hits", "acting", "episode_steps")


def arena(backend: str, case: str) -> ArenaEnv:
    config, over, _, _ = CASES[case]
    if not DEFAULT_CLIPS.exists():
        pytest.fail(f"{DEFAULT_CLIPS} missing: run `make puppet` first")
    cfg = load_config(config, [f"env.num_envs={N}", "env.data_source=synthetic", "sim.num_threads=1",
                               f"sim.backend={backend}", *over])  # fmt: skip
    model, _ = load_arena(cfg)
    single, pairs = synthetic_sets(0)
    pool = build_demo_data(model, ArenaLayout.from_model(model, names), single, pairs, cfg.sim.policy_hz).pool
    return make_env(cfg, model, pool, names, "cpu")


def pair(case: str) -> tuple[WarpArenaEnv, ArenaEnv]:
    torch.set_num_threads(1)
    warp, cpu = arena("warp", case), arena("cpu", case)
    assert isinstance(warp, WarpArenaEnv) and isinstance(warp._drive, WarpTrackedDrive)
    return warp, cpu


def actions(env: ArenaEnv, case: str) -> torch.Tensor:
    """(T, N, F[, A]) the case's actions: random command indices, random proposals, or toppling
    PD targets twice as strong."""
    steps, g = CASES[case][3], torch.Generator().manual_seed(7)
    if env.commanded is not None:
        return torch.randint(0, env.commanded.num_actions, (steps, N, 2), generator=g)
    if env.proposed is not None:
        return PROPOSAL_SCALE * torch.randn(steps, N, 2, env.act_size, generator=g)
    return (2 * toppling_actions(N, 2, env.act_size, steps)).clamp(-1, 1)


def drive_of(env: ArenaEnv):
    return (env.clip_fighters or env.tracked).drive


def compare(cpu: ArenaEnv, warp: WarpArenaEnv, acts: torch.Tensor, resync: bool) -> dict:
    """Step both on acts from their current states: the largest qpos (before and after the
    resets), task and clip pose differences, the first step where a flag or the decisions differ,
    and where the clip players' commands, clips, counters, the partners or the generator differ
    (-1: none); what happened. resync: each step starts the warp env from the CPU env's state (its
    simulator, clip and command players, partners and generator: one policy step's error)."""
    r = dict(max_dqpos=0.0, max_dtask=0.0, max_dpose=0.0, first_flag_diff=-1, first_clip_diff=-1, resets=0, falls=0,
             truncated=0, decided=0, command_changes=0, partner_command_changes=0, partnered=0)  # fmt: skip
    dc, dw = drive_of(cpu), drive_of(warp)
    for t, a in enumerate(acts):
        if resync:
            warp.load_state_dict(cpu.state_dict())
        before = dc.batch.s.command.copy()
        sc, sw = cpu.step(a), warp.step(a)
        dq_next = float((sw.next_raw.qpos.double() - sc.next_raw.qpos.double()).abs().max())
        dq_now = float(np.abs(warp.qpos.double().numpy() - cpu.qpos).max())
        r["max_dqpos"] = max(r["max_dqpos"], dq_next, dq_now)
        r["max_dtask"] = max(r["max_dtask"], float((sw.task - sc.task).abs().max()))
        flags = [(getattr(sc, k), getattr(sw, k)) for k in FLAGS] + [(sc.decided, sw.decided)]
        if r["first_flag_diff"] < 0 and any(not (x is None and y is None or torch.equal(x, y)) for x, y in flags):
            r["first_flag_diff"] = t
        s, w = dc.batch.s, dw.batch.s
        same = all(np.array_equal(getattr(s, k), getattr(w, k)) for k in ("command", "counter", "clip"))
        same &= np.array_equal(cpu.partner, warp.partner) and cpu.rng.bit_generator.state == warp.rng.bit_generator.state
        if r["first_clip_diff"] < 0 and not same:
            r["first_clip_diff"] = t
        r["max_dpose"] = max(r["max_dpose"], float(np.abs(s.pose - w.pose).max()))
        # what the case holds: episodes ended, commands changed (by decisions and command players)
        ended = sc.done.numpy()
        r["resets"] += int(ended.sum())
        r["falls"] += int(sc.terminated.any(-1).sum())
        r["truncated"] += int(sc.truncated.sum())
        r["decided"] += 0 if sc.decided is None else int(sc.decided.sum())
        changed = (s.command != before).reshape(N, 2) & ~ended[:, None]  # (a reset restarts the guard)
        partner = cpu.partner[:, None] == np.arange(2)
        r["command_changes"] += int((changed & ~partner).sum())
        r["partner_command_changes"] += int((changed & partner).sum())
        r["partnered"] += int((cpu.partner >= 0).sum())
    return r


def holds(case: str, r: dict) -> None:
    """The case holds what it is meant to test (so that the parity checks can fail)."""
    assert r["resets"] >= 4 and r["falls"] >= 2, r
    if case != "tracked_partners":
        assert r["truncated"] >= 2, r
    if case == "commanded":
        assert r["decided"] >= 30 and r["command_changes"] >= 30 and r["partner_command_changes"] >= 5, r
    if case == "tracked_partners":
        assert r["partnered"] >= 0.5 * N * CASES[case][3] and r["partner_command_changes"] >= 5, r


@pytest.mark.parametrize("case", list(CASES))
def test_tracked_drive_within_1e5_every_policy_step(case):
    """Each policy step from the CPU env's state: qpos within 1e-5 (before and after the resets),
    every flag, decision, clip player's command, clip and counter, the partners and the generator
    identical, the clip players' poses within float32 rounding of the roots they are held to."""
    warp, cpu = pair(case)
    warp.reset(seed=CASES[case][2]), cpu.reset(seed=CASES[case][2])
    r = compare(cpu, warp, actions(cpu, case), resync=True)
    holds(case, r)
    assert r["max_dqpos"] <= 1e-5, r
    assert r["first_flag_diff"] == -1 and r["first_clip_diff"] == -1, r
    assert r["max_dpose"] <= 1e-5 and r["max_dtask"] <= 1e-3, r


@pytest.mark.parametrize("case", list(CASES))
def test_tracked_drive_free_run_same_flags_commands_and_resets(case):
    """Without re-syncing: the same starts, every step's flags and decisions, the same commands
    issued and clips played, the same partners and fresh episodes (same seed), the generators in
    step; the trajectories drift apart slowly (float32 against float64)."""
    warp, cpu = pair(case)
    sw, sc = warp.reset(seed=CASES[case][2]), cpu.reset(seed=CASES[case][2])
    assert torch.equal(sw.raw.qpos, sc.raw.qpos)
    r = compare(cpu, warp, actions(cpu, case), resync=False)
    holds(case, r)
    assert r["first_flag_diff"] == -1 and r["first_clip_diff"] == -1, r
    assert r["max_dqpos"] < 1e-3 and r["max_dpose"] < 1e-3, r


def test_commanded_training_runs_on_warp_and_resumes(tmp_path):
    """shadowbox_commanded, spar_commanded and shadowbox_proposed load on warp; smoke_commanded
    with partners on warp: two iterations straight equal one, a resume and one more, networks and
    simulator bit for bit."""
    for name in ("shadowbox_commanded.toml", "spar_commanded.toml", "shadowbox_proposed.toml"):
        load_config(CONFIGS / name, ["sim.backend=warp"])
    over = overrides(tmp_path, 2) + ["sim.backend=warp", "sim.num_threads=1", "run.checkpoint_every_iters=1",
                                     "env.partner_frac=0.5", "env.partner_drive=tracked"]  # fmt: skip
    _, expect, resumed = assert_resume_is_exact(SMOKE, over, tmp_path, iterations=2)
    assert resumed["env"]["commanded"]["tracker_sha256"] == expect["env"]["commanded"]["tracker_sha256"]
