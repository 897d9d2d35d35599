"""The batched clip player (aip.clip_batch) against one ClipPlayer per slot fed the same calls:
random commands, turns, holds, resets and peeks over many slots; its checkpoints; the command
players on its slot views; and the tracker's commanded references on it against the same
references on ClipPlayers (aip.tracker.commanded)."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import torch

from aip import command_player as cp
from aip import names
from aip.clip_batch import BatchClipPlayer
from aip.clip_player import ClipPlayer, load_library
from aip.config import load_config
from aip.demo_data import synthetic_sets
from aip.env import ArenaLayout, load_arena
from aip.tracker import commanded as cm
from aip.tracker.env import TrackerEnv
from aip.tracker.reference import ReferenceLibrary

REPO = Path(__file__).resolve().parents[2]
CLIPS = REPO / "demo_project" / "puppet" / "clips.txt"
DT = 1.0 / 120.0
TOL = 1e-12


@pytest.fixture(scope="module")
def clips():
    if not CLIPS.exists():
        pytest.fail(f"{CLIPS} missing: run `make puppet` first")
    return load_library(CLIPS)


def start_pose(clips, rng) -> np.ndarray:
    """The guard's first frame somewhere on the floor, turned."""
    q = next(c for c in clips if c.command == "guard").frames[0].copy()
    q[0:2] = rng.uniform(-1.0, 1.0, 2)
    yaw = rng.uniform(-np.pi, np.pi)
    w, x, y, z = q[3:7]
    c, s = np.cos(yaw / 2), np.sin(yaw / 2)
    q[3:7] = [c * w - s * z, c * x - s * y, c * y + s * x, c * z + s * w]
    return q


def assert_same(batch: BatchClipPlayer, players: list[ClipPlayer], what: str) -> None:
    """Every slot's state equal to its ClipPlayer's, and whether it plays a move."""
    for k, p in enumerate(players):
        assert_slot(batch, k, p, what)
    moving = batch.moving(np.arange(len(players)))
    assert moving.tolist() == [p.moving for p in players], f"{what}: moving"
    playing = [batch.names[i] for i in batch.current_commands(np.arange(len(players)))]
    assert playing == [p.current_command for p in players], f"{what}: current_commands"


def assert_slot(batch: BatchClipPlayer, k: int, p: ClipPlayer, what: str) -> None:
    """Slot k's state equal to p's (poses, the clips playing, command, counter, blend, turn)."""
    got = batch.slot_state(k)
    assert np.abs(got["pose"] - p.pose).max() <= TOL, f"{what}: slot {k} pose"
    assert np.abs(got["last_pose"] - p.last_pose).max() <= TOL, f"{what}: slot {k} last pose"
    assert (got["start_pose"] is None) == (p.start_pose is None), f"{what}: slot {k} start pose"
    if p.start_pose is not None:
        assert np.abs(got["start_pose"] - p.start_pose).max() <= TOL, f"{what}: slot {k} start pose"
    for j in ("now", "before"):
        a, b = got[j], getattr(p, j)
        assert a.clip == b.clip and abs(a.time - b.time) <= TOL, f"{what}: slot {k} {j} clip"
        assert np.abs(a.anchor_xy - b.anchor_xy).max() <= TOL and abs(a.anchor_yaw - b.anchor_yaw) <= TOL
    for key in ("current_command", "counter", "blend_left", "turn_rate"):
        assert got[key] == p.__dict__[key], f"{what}: slot {k} {key}"
    assert abs(batch.facing(k) - p.facing()) <= TOL, f"{what}: slot {k} facing"


def random_play(clips, seed: int, K: int = 24, steps: int = 400):
    """K slots and K ClipPlayers through the same random calls; counts what was exercised."""
    rng = np.random.default_rng(seed)
    nq = clips[0].frames.shape[1]
    batch = BatchClipPlayer(clips, nq, K)
    players = [ClipPlayer(clips, nq) for _ in range(K)]
    commands = players[0].commands()
    seen = dict(mid_blend=0, loop=0, hand_back=0, hold=0, reset=0, peek=0)
    for k, p in enumerate(players):
        q = start_pose(clips, rng)
        batch.reset(k, q)
        p.reset(q)
    assert_same(batch, players, "reset")
    for i in range(steps):
        for k, p in enumerate(players):
            r = rng.random()
            if r < 0.04:
                name = commands[int(rng.integers(len(commands)))]
                seen["mid_blend"] += p.blend_left > 0
                batch.slot(k).command(name)
                p.command(name)
            elif r < 0.07:
                rate = 0.0 if rng.random() < 0.3 else float(rng.uniform(-2.5, 2.5))
                batch.slot(k).turn_rate = rate
                p.turn_rate = rate
            elif r < 0.09:
                xy, most = p.pose[0:2] + rng.uniform(-0.5, 0.5, 2), float(rng.uniform(0.05, 0.4))
                held = batch.hold_within([k], xy[None], most)[0]
                assert held == p.hold_within(xy, most)
                seen["hold"] += held
            elif r < 0.092:
                q = start_pose(clips, rng)
                batch.reset(k, q)
                p.reset(q)
                seen["reset"] += 1
        # a random share of the slots steps, by one of the game's step lengths
        dt = float(rng.choice([DT, 2 * DT, 4 * DT]))
        slots = np.flatnonzero(rng.random(K) < 0.8)
        before = [p.current_command for p in players]
        batch.step(dt, slots)
        for k in slots:
            players[k].step(dt)
            command, p = before[k], players[k]
            if p.now.time == 0.0:  # a clip started in the step: the loop again, or the guard
                seen["loop" if command == p.current_command else "hand_back"] += 1
        assert_same(batch, players, f"step {i}")
        if i % 7 == 0:
            ahead = [DT, 1 / 30, 2 / 30, 8 / 30, 0.25, 0.0]
            step_s = float(rng.choice([DT, 1 / 30]))
            got = batch.peek(ahead, step_s, slots)
            for row, k in enumerate(slots):
                assert np.abs(got[row] - players[k].peek(ahead, step_s)).max() <= TOL, f"peek {i}: slot {k}"
            assert_same(batch, players, f"after peek {i}")
            seen["peek"] += 1
    return batch, players, seen


def test_random_calls_equal_clip_players(clips):
    """Blends, mid-blend commands, loops restarting, moves handing back to guard, turns, holds,
    resets and peeks: every slot as its ClipPlayer."""
    for seed in (0, 1):
        _, _, seen = random_play(clips, seed)
        assert all(v > 0 for v in seen.values()), f"not everything was exercised: {seen}"


def test_state_round_trip(clips):
    """The batch's state_dict resumes exactly; a slot's state is a ClipPlayer's and back."""
    batch, players, _ = random_play(clips, 2, K=8, steps=150)
    for k, p in enumerate(players):  # every part of the state differs from a fresh one's
        batch.slot(k).turn_rate = p.turn_rate = 0.5 + 0.1 * k
    twin = BatchClipPlayer(clips, batch.nq, 8)
    twin.load_state_dict(copy.deepcopy(batch.state_dict()))
    # slot 3 through ClipPlayer's layout into a ClipPlayer and back into slot 5 of a third batch
    restored = ClipPlayer.from_state(clips, batch.nq, batch.slot_state(3))
    third = BatchClipPlayer(clips, batch.nq, 8)
    third.load_slot_state(5, players[3].state_dict())
    assert_slot(third, 5, players[3], "a ClipPlayer's state loaded")
    assert_slot(twin, 3, restored, "a slot's state as a ClipPlayer's")
    assert_same(twin, players, "the batch's state loaded")
    for i in range(120):
        if i % 40 == 10:
            for b in (batch, twin):
                b.slot(0).command("hook")
            players[0].command("hook")
        for b in (batch, twin):
            b.step(2 * DT)
        third.step(2 * DT, [5])
        restored.step(2 * DT)
        for p in players:
            p.step(2 * DT)
        assert np.array_equal(twin.pose, batch.pose)
        assert np.abs(batch.pose[3] - restored.pose).max() <= TOL
        assert np.abs(third.pose[5] - players[3].pose).max() <= TOL
    assert np.array_equal(twin.peek([1 / 30, 8 / 30], 1 / 30), batch.peek([1 / 30, 8 / 30], 1 / 30))
    with pytest.raises(ValueError, match="slots"):
        BatchClipPlayer(clips, batch.nq, 0)
    with pytest.raises(ValueError, match="unknown clip command 'uppercut'"):
        batch.slot(0).command("uppercut")
    with pytest.raises(ValueError, match=r"qpos of shape \(7,\)"):
        batch.reset(0, np.zeros(7))


def test_slot_view_reads_its_slot(clips):
    """A slot view's now, peek, state_dict and clone are its slot's (the slot unchanged)."""
    batch, players, _ = random_play(clips, 4, K=6, steps=60)
    ahead = [1 / 30, 2 / 30, 8 / 30]
    for k, p in enumerate(players):
        view = batch.slot(k)
        assert view.now.clip == p.now.clip and abs(view.now.time - p.now.time) <= TOL
        assert np.abs(view.peek(ahead, DT) - p.peek(ahead, DT)).max() <= TOL
        assert view.state_dict()["counter"] == p.counter
        twin = view.clone()
        assert isinstance(twin, ClipPlayer)
        twin.command("hook")
        twin.step(DT)
        assert_slot(batch, k, p, "after its clone played on")


def test_command_players_on_slot_views(clips):
    """The command players drive a slot view as they drive a ClipPlayer."""
    rng = np.random.default_rng(3)
    nq = clips[0].frames.shape[1]
    kinds = ["script", "random", "pressing"]
    batch = BatchClipPlayer(clips, nq, 6)
    players = [ClipPlayer(clips, nq) for _ in range(6)]
    drivers = [[cp.make_player(kinds[k % 3], players[k].commands(), k) for k in range(6)] for _ in range(2)]
    target = rng.uniform(-1, 1, (6, 2))
    for k, p in enumerate(players):
        q = start_pose(clips, rng)
        batch.reset(k, q)
        p.reset(q)
    for i in range(600):
        t = i * 2 * DT
        for k, p in enumerate(players):
            view = batch.slot(k)
            distance = float(np.hypot(*(target[k] - p.pose[0:2])))
            drivers[0][k].play(view, t, 2 * DT, distance)
            drivers[1][k].play(p, t, 2 * DT, distance)
            cp.face(view, target[k])
            cp.face(p, target[k])
        batch.step(2 * DT)
        for p in players:
            p.step(2 * DT)
        assert_same(batch, players, f"tick {i}")
    assert len({p.current_command for p in players}) > 1 or min(p.counter for p in players) > 2


class ScalarReferences(cm.CommandedReferences):
    """The commanded references on one ClipPlayer per slot, stepped and peeked slot by slot."""

    def start(self, e, f, body_qpos, seed):
        super().start(e, f, body_qpos, seed)
        player = ClipPlayer(self.clips, len(body_qpos))
        player.reset(body_qpos)
        self.clip_player[e][f] = player

    def peek(self, rows):
        for e, f in np.asarray(rows).reshape(-1, 2):
            self.frames[e, f] = self.clip_player[e][f].peek(self.ahead, self.policy_dt)

    def advance(self, rows, me, opp, hold_m):
        held = np.zeros(len(rows), dtype=bool)
        for i, (e, f) in enumerate(rows):
            player = self.clip_player[e][f]
            self.prev_pose[e, f] = self.pose[e, f]
            for k in range(0, self.substeps, cm.TICK_SUBSTEPS):
                if k:
                    self.tick(e, f, me[i], opp[i])
                player.step(cm.TICK_SUBSTEPS * self.dt)
                self.time[e, f] += cm.TICK_SUBSTEPS * self.dt
            before = player.pose[0:2].copy()
            held[i] = hold_m > 0 and player.hold_within(me[i, 0:2], hold_m)
            if held[i]:
                self.prev_pose[e, f, 0:2] += player.pose[0:2] - before
            self.pose[e, f] = player.pose
            self.tick(e, f, me[i], opp[i])
            self.peek([(e, f)])
        return held

    def state_dict(self):
        """The layout of checkpoints before the batch: ClipPlayer.state_dict per active slot."""
        state = super().state_dict()
        for (e, f), (_, command) in state["slots"].items():
            state["slots"][(e, f)] = (self.clip_player[e][f].state_dict(), command)
        return state


def test_tracker_env_same_on_batch_and_clip_players():
    """A TrackerEnv of commanded episodes only gives the same references and rewards on the
    batched clip players as on one ClipPlayer per slot, over 60 policy steps of fixed actions;
    a checkpoint of the per-slot references (ClipPlayer states) resumes on the batch."""
    cfg = load_config(
        None,
        ["run.kind=tracker", "env.num_envs=4", "env.data_source=synthetic", "ppo.actor_hidden=[32]",
         "ppo.critic_hidden=[32]", "tracker.command_frac=1.0", "tracker.command_players=['script', 'random', 'pressing']",
         "tracker.hold_within_m=0.3", "tracker.push_prob=0.05", "env.episode_s=1.5"],
    )  # fmt: skip
    model, _ = load_arena(cfg)
    lib = ReferenceLibrary.build(model, ArenaLayout.from_model(model, names), synthetic_sets(0)[0], cfg.sim.policy_hz)
    envs = [TrackerEnv(cfg, model, lib) for _ in range(2)]
    c = envs[1].cmd
    envs[1].cmd = ScalarReferences(model, envs[1].arena.layout, cfg.tracker.command_clips, c.players, c.dt,
                                   c.substeps, envs[1].tspec.ref_offsets, 4, 2)  # fmt: skip
    states = [env.reset(seed=5) for env in envs]
    actions = 0.3 * torch.randn(60, 4, 2, 28, generator=torch.Generator().manual_seed(0))
    holds, ended = 0, 0
    for i in range(60):
        if i == 30:  # a batched env resumes from the per-slot one's checkpoint
            resumed = TrackerEnv(cfg, model, lib)
            resumed.reset(seed=8)
            resumed.load_state_dict(copy.deepcopy(envs[1].state_dict()))
            resumed_state = copy.copy(states[1])
        states = [env.step(actions[i], s.ref) for env, s in zip(envs, states)]
        a, b = states
        if i >= 30:
            resumed_state = resumed.step(actions[i], resumed_state.ref)
            assert torch.equal(resumed_state.ref, a.ref) and torch.equal(resumed_state.reward, a.reward)
        assert (a.ref - b.ref).abs().max() <= 1e-10 and (a.reward - b.reward).abs().max() <= 1e-10, f"step {i}"
        assert torch.equal(a.done, b.done)
        assert np.abs(envs[0].cmd.frames - envs[1].cmd.frames).max() <= 1e-10
        for k in ("pose", "prev_pose", "time"):
            assert np.abs(getattr(envs[0].cmd, k) - getattr(envs[1].cmd, k)).max() <= 1e-10, f"step {i}: {k}"
        now = [env.reference_now(np.arange(4)) for env in envs]
        assert np.abs(now[0].qvel - now[1].qvel).max() <= 1e-10, f"step {i}: the reference's velocity"
        holds, ended = envs[0].holds, ended + int(a.done.sum())
    assert holds == envs[1].holds and holds > 0, "the holds were exercised the same"
    assert ended > 0, "episodes ended and commanded ones started again"
