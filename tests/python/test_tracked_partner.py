"""Tracked partners (env.partner_drive = "tracked"): the runtime's tracked drive in the trainer,
and the command players that drive it (aip.command_player)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import torch

from aip import command_player as cp
from aip import names
from aip.clip_player import ClipPlayer, load_library
from aip.config import ConfigError, load_config
from aip.demo_data import build_demo_data, synthetic_sets
from aip.env import ArenaEnv, ArenaLayout, load_arena
from aip.tracker.agent import TrackerAgent

REPO = Path(__file__).resolve().parents[2]
CLIPS = REPO / "demo_project" / "puppet" / "clips.txt"


@pytest.fixture(scope="module")
def tracker_file(tmp_path_factory):
    """A tracker policy file of an untrained tracker (tiny networks, synthetic clips)."""
    cfg = load_config(None, ["run.kind=tracker", "env.num_envs=2", "env.data_source=synthetic",
                             "ppo.actor_hidden=[16]", "ppo.critic_hidden=[16]"])  # fmt: skip
    path = tmp_path_factory.mktemp("tracker") / "policy.pt"
    torch.save(TrackerAgent(cfg).policy_payload(), path)
    return path


def make_env(tracker_file, *overrides, n=3):
    if not CLIPS.exists():
        pytest.fail(f"{CLIPS} missing: run `make puppet` first")
    cfg = load_config(None, [f"env.num_envs={n}", "env.partner_frac=0.999", "env.partner_drive=tracked",
                             f"env.partner_tracker={tracker_file}", "env.partner_fighters=[\"blue\"]",
                             "env.rsi_keyframe_frac=1.0", *overrides])  # fmt: skip
    model, _ = load_arena(cfg)
    layout = ArenaLayout.from_model(model, names)
    single, pairs = synthetic_sets(0)
    demo = build_demo_data(model, layout, single, pairs, cfg.sim.policy_hz)
    return ArenaEnv(cfg, model, demo.pool, names)


def test_config_needs_a_tracker_and_known_players():
    with pytest.raises(ConfigError, match="env.partner_tracker"):
        load_config(None, ["env.partner_frac=0.5", "env.partner_drive=tracked"])
    with pytest.raises(ConfigError, match="env.partner_players"):
        load_config(None, ["env.partner_players=[\"boxer\"]"])
    with pytest.raises(ConfigError, match="env.partner_drive"):
        load_config(None, ["env.partner_drive=spring"])


def test_tracked_partner_is_unhelped_and_follows_its_commands(tracker_file):
    env = make_env(tracker_file)
    env.reset(seed=0)
    blue = names.FIGHTERS.index("blue")
    assert (env.partner == blue).all()
    t = env.tracked
    seen = set()
    for _ in range(45):  # 1.5 s: the script's first entries start at 0.5 s
        state = env.step(torch.zeros(3, 2, 28))
        rows = env.xfrc
        assert np.allclose(rows[:, env._subtree[blue]], 0.0), "no gravity cancellation, no spring"
        assert torch.isfinite(state.raw.qpos).all()
        seen |= {p.current_command for p in t.clip_player if p is not None}
    assert seen - {"guard"}, "the command players never commanded anything"
    # the partner's ctrl is the tracker's answer on the clip player's peeked frames (a player
    # with nothing to command, so that write_ctrl's tick changes only the auto-face turn)
    c = 0
    t.command_player[c] = cp.ScriptPlayer((cp.Entry("jab", 0.0, 100.0),), 0)
    t.command_player[c].next = 1e9
    t._tick(c)
    ahead = np.array(t.offsets) * env.substeps * t.dt
    refs = t.clip_player[c].peek(ahead, t.dt)
    q = env.qpos[c, env._qpos_idx[blue]]
    v = env.qvel[c, env._qvel_idx[blue]]
    x = env.xpos[c, env._body_idx[blue]]
    with torch.no_grad():
        want = t.tracker(*(torch.from_numpy(np.asarray(a)[None]).float() for a in (q, v, x, refs)))[0].numpy()
    t.write_ctrl(np.array([c]))
    assert np.allclose(env.ctrl[c, env._act_idx[blue]], want, atol=1e-6)


def test_resume_restores_the_players(tracker_file):
    a = make_env(tracker_file)
    a.reset(seed=4)
    for _ in range(20):
        a.step(torch.zeros(3, 2, 28))
    state = a.state_dict()
    b = make_env(tracker_file)
    b.reset(seed=9)
    b.load_state_dict(state)
    for _ in range(20):
        sa, sb = a.step(torch.zeros(3, 2, 28)), b.step(torch.zeros(3, 2, 28))
        assert torch.equal(sa.raw.qpos, sb.raw.qpos)


def test_script_player_taps_punches_and_holds_steps():
    clips = load_library(CLIPS) if CLIPS.exists() else pytest.fail("run `make puppet` first")
    player = ClipPlayer(clips, 35)
    player.reset(next(c for c in clips if c.command == "guard").frames[0])
    sp = cp.ScriptPlayer((cp.Entry("step_forward", 0.7, 0.8), cp.Entry("jab", 0.0, 0.5)), 0)
    tick = 1 / 60
    log = []
    for k in range(int(1.5 / tick)):
        sp.play(player, k * tick, tick)
        player.step(tick)
        log.append(player.current_command)
    first_step = log.index("step_forward")
    assert abs(first_step * tick - cp.START_S) < 1.5 * tick
    assert "jab" in log and log.index("jab") * tick == pytest.approx(cp.START_S + 0.8, abs=1.5 * tick)


def test_the_demo_script_is_one_script_in_three_places():
    """autoplay.gd (input actions), the core's command_player.cpp and aip.command_player hold the same script."""
    gd = (REPO / "demo_project" / "scenes" / "autoplay.gd").read_text()
    body = gd[gd.index("const SCRIPT"): gd.index("]\n\n")]
    action = {"move_forward": "step_forward", "move_back": "step_back", "move_left": "step_left",
              "move_right": "step_right"}  # fmt: skip
    rows = re.findall(r'\["(\w+)", ([\d.]+), ([\d.]+)\]', body)
    from_gd = [(action.get(a, a), float(h), float(n)) for a, h, n in rows]
    cpp = (REPO / "godot_plugin" / "src" / "core" / "command_player.cpp").read_text()
    block = cpp[cpp.index("const Script kDemoScript"): cpp.index("};", cpp.index("const Script kDemoScript"))]
    from_cpp = [(c, float(h), float(n)) for c, h, n in re.findall(r'\{"(\w+)", ([\d.]+), ([\d.]+)\}', block)]
    ours = [(e.command, e.hold_s, e.next_s) for e in cp.DEMO_SCRIPT]
    assert from_gd == ours and from_cpp == ours


def test_load_script_errors_name_file_and_line(tmp_path):
    f = tmp_path / "s.txt"
    f.write_text("# warm-up\njab 0 0.5\nuppercut 0 1\n")
    with pytest.raises(ValueError, match=r"s.txt:3: unknown command 'uppercut'"):
        cp.load_script(f, ["jab", "cross"])
    f.write_text("jab -1 0.5\n")
    with pytest.raises(ValueError, match=r"s.txt:1: expected"):
        cp.load_script(f, ["jab"])
