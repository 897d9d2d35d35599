"""Commanded fighters (env.fighter_drive = "commanded"): both boxers choose clip-player commands
and the tracker moves them (aip.commanded_fighters); the categorical MAPPO route through
train.py, its policy file and its exact resume."""

from __future__ import annotations

import copy
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from drive_checks import assert_resume_is_exact, overrides, smoke_env

from aip import command_player as cp
from aip.config import ConfigError, load_config
from aip.runlog import read_metrics
from aip.tracked_drive import DEFAULT_TRACKER
from aip.tracker.policy import load_tracker

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "trainer"))
import train  # noqa: E402  (trainer/train.py, the CLI, after its folder is on sys.path)

SMOKE = ROOT / "trainer" / "configs" / "smoke_commanded.toml"


def make_env(*more, n=2):
    return smoke_env(SMOKE, *more, n=n)


def test_action_indices_issue_commands_at_decisions():
    env = make_env()  # decision_steps = 2: decisions at steps 0, 2, ...
    env.reset(seed=0)
    t = env.commanded
    assert t.num_actions == 1 + len(t.commands) and "guard" in t.commands
    jab, hook = 1 + t.commands.index("jab"), 1 + t.commands.index("hook")
    before = [(p.now.clip, p.counter) for p in t.clip_player[0]]
    env.step(torch.tensor([[0, jab], [hook, 0]]))
    red, blue = t.clip_player[0]
    assert red.current_command == "guard" and (red.now.clip, red.counter) == before[0], "index 0 issues nothing"
    assert blue.current_command == "jab" and t.clip_player[1][0].current_command == "hook"
    assert t.clip_player[1][1].current_command == "guard"
    # step 1 is no decision: its actions are not issued, and the moves play on
    state = env.step(torch.tensor([[hook, 0], [0, jab]]))
    assert state.decided.tolist() == [[False, False], [False, False]]
    assert red.current_command == "guard" and t.clip_player[1][1].current_command == "guard"
    state = env.step(torch.tensor([[hook, 0], [0, jab]]))
    assert state.decided.all() and red.current_command == "hook" and t.clip_player[1][1].current_command == "jab"
    with pytest.raises(ValueError, match=r"commanded actions \[10\]: must be in \[0, 10\)"):
        env.step(torch.tensor([[t.num_actions, 0], [0, 0]]))


def test_committed_moves_play_to_their_end():
    """env.commit_moves: a fighter whose clip player plays a move does not decide until the move
    has handed back to the guard; the other fighter goes on deciding at every decision step."""
    env = make_env("env.commit_moves=true", n=1)
    env.reset(seed=0)
    t = env.commanded
    jab = 1 + t.commands.index("jab")
    red, blue = t.clip_player[0]
    assert red.moving is False and t.decides(np.arange(1)).all()
    env.step(torch.tensor([[jab, 0]]))
    assert red.moving and red.current_command == "jab"
    clip = red.now.clip
    decided, steps = [], 0
    while red.moving:
        state = env.step(torch.tensor([[jab, 0]]))  # a repeated jab must not restart the one playing
        decided.append(state.decided[0].tolist())
        steps += 1
        assert steps < 60, "the jab never handed back to the guard"
        if red.moving:
            assert red.now.clip == clip
    assert all(not d[0] for d in decided[:-1]), "red decided while its jab played"
    assert any(d[1] for d in decided), "blue in its guard decides at its decision steps"
    length = len(t.drive.batch.clips[clip].frames) / t.drive.batch.clips[clip].fps
    assert steps >= int(0.8 * length * 30), f"the jab played {steps} policy steps of its {length:.2f} s"
    while not t.decides(np.arange(1))[0, 0]:  # the next decision step in the guard
        env.step(torch.zeros(1, 2, dtype=torch.long))
    assert red.current_command == "guard" and not red.moving


def test_both_fighters_ctrl_come_from_the_tracker():
    env = make_env()
    env.reset(seed=1)
    for _ in range(4):  # to a decision step (decision_steps = 2)
        env.step(torch.zeros(2, 2, dtype=torch.long))
    t = env.commanded
    tracker, payload = load_tracker(DEFAULT_TRACKER)  # the shipped tracker, loaded on its own
    ahead = np.array(payload["tracker_spec"]["ref_offsets"]) * env.substeps * env.model.opt.timestep
    actions = np.array([[1 + t.commands.index("cross"), 0], [0, 1 + t.commands.index("step_back")]])
    ids = np.arange(2)
    decided = t.decides(ids)
    assert decided.all()
    want = {}
    for c in ids:
        for f in range(2):
            player = t.clip_player[c][f].clone()
            if actions[c, f]:
                player.command(t.commands[actions[c, f] - 1])
            cp.face(player, env.qpos[c, env._qpos_idx[1 - f][0:2]])
            refs = player.peek(ahead, env.model.opt.timestep)
            q, v = env.qpos[c, env._qpos_idx[f]], env.qvel[c, env._qvel_idx[f]]
            x = env.xpos[c, env._body_idx[f]]
            with torch.no_grad():
                want[c, f] = tracker(*(torch.from_numpy(np.asarray(a)[None]).float() for a in (q, v, x, refs)))[0]
    env.ctrl[:] = 0.0
    t.write_ctrl(ids, actions, decided)
    for (c, f), ctrl in want.items():
        assert np.allclose(env.ctrl[c, env._act_idx[f]], ctrl.numpy(), atol=1e-5), (c, f)
    assert np.allclose(env.xfrc, 0.0), "no help of any kind"


def test_a_partner_is_the_players_boxer_on_the_same_drive():
    """Partner episodes of commanded fighters: blue, the partner, is driven by the demo's script
    on its clip player (its policy's actions are never issued nor count as decided), red decides
    as before, both are moved by the tracker with no help; a checkpoint resumes the partner's
    command player exactly."""
    spar = ["env.partner_frac=0.5", "env.partner_drive=tracked", 'env.partner_fighters=["blue"]',
            'env.partner_players=["script"]']  # fmt: skip
    envs = [make_env(*spar) for _ in range(3)]
    for env, seed in zip(envs, (3, 3, 99)):
        env.reset(seed=seed)
        env.hold_as_partner(1)  # every copy a spar bout (falls reset to partner_frac's draw)
    t = envs[0].commanded
    assert (envs[0].partner == 1).all() and all(p is not None for p in t.command_player)
    K = t.num_actions
    gen = torch.Generator().manual_seed(0)
    red = torch.randint(0, K, (90, 2), generator=gen)
    blue_commands, spar_steps = set(), 0
    for i in range(90):
        held = envs[0].partner == 1  # (a copy that falls draws its next episode's partner anew)
        zero = torch.stack([red[i], torch.zeros(2, dtype=torch.long)], -1)
        noise = zero.clone()
        noise[held, 1] = torch.randint(1, K, (int(held.sum()),), generator=gen)  # blue's, as a partner
        if i == 45:  # the third env (another seed) resumes from the first's checkpoint
            envs[2].load_state_dict(copy.deepcopy(envs[0].state_dict()))
        sa = envs[0].step(noise)
        envs[1].step(zero)
        assert np.array_equal(envs[0].qpos, envs[1].qpos), f"step {i}: blue's actions moved something"
        if i >= 45:
            envs[2].step(zero)
            assert np.array_equal(envs[0].qpos, envs[2].qpos), f"step {i}: the resumed env differs"
        assert not sa.decided[held, 1].any() and not sa.acting[held, 1].any() and sa.acting[held, 0].all()
        assert np.allclose(envs[0].xfrc, 0.0), "no help of any kind"
        blue_commands |= {t.clip_player[c][1].current_command for c in np.flatnonzero(held)}
        spar_steps += int(held.sum())
    assert spar_steps >= 90, "most steps were spar bouts"
    assert blue_commands - {"guard"}, "the script issued moves to the partner"


def test_smoke_training_writes_a_self_describing_policy(tmp_path):
    assert train.main(["--config", str(SMOKE), *sum((["--set", o] for o in overrides(tmp_path, 2)), [])]) == 0
    (run_dir,) = tmp_path.glob("smoke_commanded-*")
    policy = torch.load(run_dir / "policy.pt", weights_only=False)
    assert policy["drive"] == "commanded"
    commands = policy["commands"]
    assert commands == policy["action_mapping"]["commands"] and "jab" in commands and "guard" in commands
    assert policy["act_size"] == 1 + len(commands) and policy["action_mapping"]["keep_index"] == 0
    assert policy["action_mapping"]["decision_steps"] == 2 and len(policy["action_mapping"]["tracker_sha256"]) == 64
    assert policy["actors"][0]["net.2.bias"].shape == (1 + len(commands),)
    rows = read_metrics(run_dir)
    assert len(rows) == 2
    for k in ("reward/int/red", "reward/style/blue", "ppo/red/policy_loss", "ppo/blue/entropy", "disc/common/loss"):
        assert all(math.isfinite(r[k]) for r in rows), k
    # the exporter takes it (export/export_commander.py; tests/python/test_export_commander.py)
    sys.path.insert(0, str(ROOT / "export"))
    import export_onnx

    assert export_onnx.load_payload(run_dir / "policy.pt")["drive"] == "commanded"


def test_resume_continues_exactly(tmp_path):
    """4 iterations straight == 2 iterations, resume, 2 more (clip players and all, bit for bit)."""
    assert_resume_is_exact(SMOKE, overrides(tmp_path, 4) + ["run.checkpoint_every_iters=2", "sim.pipeline_groups=2"], tmp_path)


def test_config_errors_name_key_value_and_what_is_allowed(tmp_path):
    with pytest.raises(ConfigError, match=r"env.fighter_drive = \"puppet\": must be one of 'policy', 'commanded', 'proposed'"):
        load_config(None, ["env.fighter_drive=puppet"])
    with pytest.raises(ConfigError, match=r"env.decision_steps = 0: must be a whole number >= 1"):
        load_config(None, ["env.decision_steps=0"])
    with pytest.raises(ConfigError, match=r"env.partner_drive = \"physical\": must be 'tracked' when env.fighter_drive = 'commanded'"):
        load_config(SMOKE, ["env.partner_frac=0.5"])
    spar = ["env.partner_frac=0.5", "env.partner_drive=tracked"]
    with pytest.raises(ConfigError, match=r"env.partner_tracker = \"t.pt\": must be '' when env.fighter_drive = 'commanded': the partner follows env.fighter_tracker"):
        load_config(SMOKE, [*spar, "env.partner_tracker=t.pt"])
    with pytest.raises(ConfigError, match=r"env.partner_assist = 0.3: must be 0 when"):
        load_config(SMOKE, [*spar, "env.partner_assist=0.3"])
    load_config(SMOKE, spar)
    with pytest.raises(ConfigError, match=r"ppo.bc_pretrain_iters = 10: must be 0 when"):
        load_config(SMOKE, ["ppo.bc_pretrain_iters=10"])
    with pytest.raises(ConfigError, match=r"ppo.entropy_coef = -0.1: must be >= 0"):
        load_config(SMOKE, ["ppo.entropy_coef=-0.1"])
    missing = tmp_path / "none.pt"
    with pytest.raises(FileNotFoundError, match="none.pt: no such tracker file"):
        make_env(f"env.fighter_tracker={json.dumps(str(missing))}")
    with pytest.raises(FileNotFoundError, match="no clip library for the commanded fighters"):
        make_env(f"env.fighter_clips={json.dumps(str(tmp_path / 'clips.txt'))}")



def test_ship_commanded_replaces_the_pair_and_its_weights_continue(tmp_path):
    """export/ship_commanded.py on a smoke run: both commanders, the tracker they name, parity,
    the watch figures and README in DEST; stripped weights (no optimiser, replay or simulator
    state) that --init-from accepts; nothing replaced for a checkpoint of the wrong drive."""
    import subprocess

    over = overrides(tmp_path, 2) + ["run.snapshot_every_iters=1"]
    assert train.main(["--config", str(SMOKE), *sum((["--set", o] for o in over), [])]) == 0
    (run_dir,) = tmp_path.glob("smoke_commanded-*")
    dest, weights = tmp_path / "pair", tmp_path / "weights"
    ship = [sys.executable, str(ROOT / "export" / "ship_commanded.py")]
    proc = subprocess.run([*ship, str(run_dir / "checkpoint.pt"), "--dest", str(dest), "--weights", str(weights),
                           "--bouts", "2", "--seconds", "2"], capture_output=True, text=True, timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    for f in ("red_commander.onnx", "blue_commander.onnx", "tracker.onnx", "evaluation.json", "README.md"):
        assert f"replaced: {dest / f}" in proc.stdout
    assert (dest / "parity" / "commander_states.txt").is_file() and (dest / "parity" / "tracker_states.txt").is_file()
    figures = json.loads((dest / "evaluation.json").read_text())
    assert figures["pair"]["bouts"] == 2 and any(line.startswith("watch_style_over_standing: ") for line in figures["lines"])
    assert "watch_distance_median_m" in (dest / "README.md").read_text()
    state = torch.load(weights / "checkpoint.pt", weights_only=False)
    assert not {"actor_opts", "critic_opt", "disc_opts", "replay_int", "replay_common", "env", "rng"} & set(state)
    from aip.agent import AIPAgent

    agent = AIPAgent(load_config(weights / "config.toml", ["env.num_envs=2", "env.data_source=synthetic"]))
    assert agent.load_weights(state)["iteration"] == 2
    assert not (weights / "policy.pt").exists(), "the shipped actors are the checkpoint's own"
    # a snapshot shipped: its actors beside the later checkpoint, for --init-actors
    proc = subprocess.run([*ship, str(run_dir / "checkpoint.pt"), "--policy", str(run_dir / "policy_000001.pt"),
                           "--dest", str(dest), "--weights", str(weights), "--bouts", "2", "--seconds", "2"],
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    assert proc.returncode == 0 and f"replaced: {weights / 'policy.pt'}" in proc.stdout, proc.stdout + proc.stderr
    assert agent.load_actors(torch.load(weights / "policy.pt", weights_only=False)).endswith("iteration 1")
    assert "--init-actors" in (weights / "README.md").read_text()
    bad = subprocess.run([*ship, str(ROOT / "trainer" / "weights" / "tracker" / "checkpoint.pt"), "--dest", str(dest),
                          "--weights", str(weights)], capture_output=True, text=True, timeout=300)  # fmt: skip
    assert bad.returncode == 2 and "not a commanded run" in bad.stderr, bad.stdout + bad.stderr
