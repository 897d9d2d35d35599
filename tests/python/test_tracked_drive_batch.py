"""The tracked drive on the batched clip player (aip.tracked_drive, aip.clip_batch) against the
drive on one ClipPlayer per boxer, ticked, stepped, held and peeked slot by slot (ScalarDrive
below): the commanded fighters and the tracked partners give the same ctrl, states, rewards and
clip players over 60 policy steps, and a checkpoint of the per-slot drive resumes on the batch."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch

from aip import names
from aip.clip_player import ClipPlayer
from aip.config import load_config
from aip.demo_data import build_demo_data, synthetic_sets
from aip.env import ArenaEnv, ArenaLayout, load_arena
from aip.partner import MAX_LAG_M
from aip.tracked_drive import DEFAULT_CLIPS, DEFAULT_TRACKER, TICK_SUBSTEPS, TrackedDrive

SMOKE = Path(__file__).resolve().parents[2] / "trainer" / "configs" / "smoke_commanded.toml"
TOL = 1e-10
STEPS = 60


class ScalarDrive(TrackedDrive):
    """The tracked drive with one ClipPlayer per boxer, every slot on its own."""

    def __init__(self, drive: TrackedDrive):
        vars(self).update(vars(drive))
        self.players: dict[tuple[int, int], ClipPlayer] = {}

    def player(self, c, f):
        return self.players[c, f]

    def start(self, c, f):
        player = ClipPlayer(self.clips, self.nq)
        player.reset(self.env.qpos[c, self.env._qpos_idx[f]])
        self.players[c, f] = player
        return player

    def write_ctrl(self, rows, fighters, tick):
        if not len(rows):
            return
        env = self.env
        ahead = np.array(self.offsets, dtype=np.float64) * env.substeps * self.dt
        refs = []
        for c, f in zip(rows.tolist(), fighters.tolist()):
            tick(c, f, self.players[c, f])
            refs.append(self.players[c, f].peek(ahead, self.dt))
        q = env.qpos[rows[:, None], env._qpos_idx[fighters]]
        v = env.qvel[rows[:, None], env._qvel_idx[fighters]]
        x = env.xpos[rows[:, None], env._body_idx[fighters]]
        with torch.no_grad():
            ctrl = self.tracker(*(torch.from_numpy(np.asarray(a)).float() for a in (q, v, x, np.stack(refs)))).numpy()
        copies, at = np.unique(rows, return_inverse=True)
        c_rows = env.ctrl[copies]
        c_rows[at[:, None], env._act_idx[fighters]] = ctrl
        env.ctrl[copies] = c_rows
        x_rows = env.xfrc[copies]
        x_rows[:] = 0.0
        env.xfrc[copies] = x_rows

    def physics(self, ids, rows, fighters, tick, stage, clock=None):
        env = self.env
        slots = [(c, f, self.players[c, f]) for c, f in zip(rows.tolist(), fighters.tolist())]
        for k in range(env.substeps):
            if k and k % TICK_SUBSTEPS == 0:
                for c, f, player in slots:
                    tick(c, f, player)
            for c, f, player in slots:
                player.step(self.dt)
                player.hold_within(env.qpos[c, env._qpos_idx[f][0:2]], MAX_LAG_M)
            last = k == env.substeps - 1
            env.batch.step(ids=ids if len(ids) < env.num_envs else None, nstep=1,
                           stage=stage if last else mujoco.mjtStage.mjSTAGE_NONE)  # fmt: skip
            if clock is not None:
                for c in dict.fromkeys(rows.tolist()):
                    clock[c] += self.dt

    def player_state(self, c, f):
        return self.players[c, f].state_dict()

    def restore_player(self, c, f, state):
        self.players[c, f] = ClipPlayer.from_state(self.clips, self.nq, state)
        return self.players[c, f]


def make_env(config, overrides):
    if not DEFAULT_CLIPS.exists():
        pytest.fail(f"{DEFAULT_CLIPS} missing: run `make puppet` first")
    cfg = load_config(config, ["env.data_source=synthetic", "sim.num_threads=1", *overrides])
    model, _ = load_arena(cfg)
    layout = ArenaLayout.from_model(model, names)
    single, pairs = synthetic_sets(0)
    return ArenaEnv(cfg, model, build_demo_data(model, layout, single, pairs, cfg.sim.policy_hz).pool, names)


def slot_states(players) -> list[dict | None]:
    """Every clip player's state in ClipPlayer.state_dict's layout (None where none plays);
    players: per copy a list of them (commanded fighters) or one (partners)."""
    rows = [row if isinstance(row, list) else [row] for row in players]
    return [None if p is None else p.state_dict() for row in rows for p in row]


def assert_players_equal(a: list, b: list, what: str) -> None:
    assert [s is None for s in a] == [s is None for s in b], what
    for k, (x, y) in enumerate(zip(a, b)):
        if x is None:
            continue
        for key in ("pose", "last_pose"):
            assert np.abs(x[key] - y[key]).max() <= TOL, f"{what}: slot {k} {key}"
        assert (x["start_pose"] is None) == (y["start_pose"] is None), f"{what}: slot {k} start pose"
        for j in ("now", "before"):
            assert x[j].clip == y[j].clip and abs(x[j].time - y[j].time) <= TOL, f"{what}: slot {k} {j}"
            assert np.abs(x[j].anchor_xy - y[j].anchor_xy).max() <= TOL and abs(x[j].anchor_yaw - y[j].anchor_yaw) <= TOL
        for key in ("current_command", "counter", "blend_left", "turn_rate"):
            assert abs(x[key] - y[key]) <= TOL if isinstance(x[key], float) else x[key] == y[key], f"{what}: slot {k} {key}"


def assert_steps_equal(a, b, envs, what: str) -> None:
    assert (a.task - b.task).abs().max() <= TOL, f"{what}: rewards"
    assert torch.equal(a.done, b.done) and torch.equal(a.terminated, b.terminated), f"{what}: ends"
    for x, y in zip(a.raw, b.raw):
        assert (x - y).abs().max() <= TOL, f"{what}: raw state"
    assert np.abs(envs[0].ctrl - envs[1].ctrl).max() <= TOL, f"{what}: ctrl"


def run_pair(config, overrides, drive_of, players_of, act):
    """Two envs, the second on ScalarDrive; 60 policy steps of act(i) on both, every step
    compared (drive_of(env): what holds the drive and its clock or pending actions); at step 30
    a third env on the batch resumes from the scalar one's checkpoint."""
    envs = [make_env(config, overrides) for _ in range(2)]
    holder = drive_of(envs[1])
    holder.drive = ScalarDrive(holder.drive)
    for env in envs:
        env.reset(seed=3)
    resumed, ends, commands = None, 0, set()
    for i in range(STEPS):
        if i == 30:
            resumed = make_env(config, overrides)
            resumed.reset(seed=11)
            resumed.load_state_dict(copy.deepcopy(envs[1].state_dict()))
        actions = act(i)
        a, b = (env.step(actions) for env in envs)
        assert_steps_equal(a, b, envs, f"step {i}")
        states = [slot_states(players_of(env)) for env in envs]
        assert_players_equal(*states, f"step {i}")
        for key in ("time", "pending"):
            if hasattr(drive_of(envs[0]), key):
                x, y = (getattr(drive_of(env), key) for env in envs)
                assert np.abs(x - y).max() <= TOL, f"step {i}: {key}"
        if resumed is not None:
            r = resumed.step(actions)
            assert_steps_equal(a, r, (envs[0], resumed), f"resumed, step {i}")
            assert_players_equal(states[0], slot_states(players_of(resumed)), f"resumed, step {i}")
        ends += int(a.done.sum())
        commands |= {s["current_command"] for s in states[0] if s is not None}
    return ends, commands


def test_commanded_fighters_same_on_batch_and_clip_players():
    gen = torch.Generator().manual_seed(0)
    n = 3

    def act(i):
        # half the decisions keep, the rest any command (mid-blend commands and restarts)
        a = torch.randint(1, 10, (n, 2), generator=gen)
        return torch.where(torch.rand(n, 2, generator=gen) < 0.5, 0, a)

    ends, commands = run_pair(SMOKE, [f"env.num_envs={n}", "env.episode_s=1.2"], lambda env: env.commanded,
                              lambda env: env.commanded.clip_player, act)  # fmt: skip
    assert ends > 0, "episodes ended and the clip players started again"
    assert len(commands) > 2, commands


def test_tracked_partners_same_on_batch_and_clip_players():
    n = 6
    overrides = [f"env.num_envs={n}", "env.partner_frac=0.7", "env.partner_drive=tracked",
                 f"env.partner_tracker={json.dumps(str(DEFAULT_TRACKER))}", "env.rsi_keyframe_frac=1.0",
                 "env.partner_players=['script', 'random', 'pressing']", "env.episode_s=1.2"]  # fmt: skip
    actions = 0.2 * torch.randn(STEPS, n, 2, 28, generator=torch.Generator().manual_seed(1))
    seen = {}

    def players(env):
        seen.setdefault("partner", []).append((env.partner >= 0).sum())
        return env.tracked.clip_player

    ends, commands = run_pair(None, overrides, lambda env: env.tracked, players, lambda i: actions[i])
    assert ends > 0 and len(commands) > 1, commands
    assert 0 < min(seen["partner"]) and max(seen["partner"]) < n, "copies with and without partners"
