"""The motor layer's tracker (aip.tracker): features, residual mapping, reference library, reward,
environment, a smoke training through train.py, resume, and its ONNX export."""

from __future__ import annotations

import copy
import io
import json
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import onnx
import onnxruntime as ort
import pytest
import torch

from aip import names
from aip.config import ConfigError, load_config
from aip.demo_data import synthetic_sets
from aip.env import ArenaLayout, load_arena, place
from aip.features import FeatureSpec, RawState
from aip.motion import rotations as rot
from aip.tracker import evaluation
from aip.tracker import reward as rw
from aip.tracker.agent import TrackerAgent
from aip.tracker.env import TrackerEnv
from aip.tracker.features import TrackerSpec, residual_to_ctrl, tracker_observation
from aip.tracker.reference import ReferenceLibrary

REPO = Path(__file__).resolve().parents[2]
SPEC = FeatureSpec(len(names.JOINTS), len(names.BODIES), tuple(names.BODIES.index(b) for b in names.KEY_BODIES))


def config(*overrides, n=4):
    return load_config(
        None,
        ["run.kind=tracker", f"env.num_envs={n}", "env.data_source=synthetic", "ppo.actor_hidden=[32]",
         "ppo.critic_hidden=[32]", "ppo.horizon_steps=8", "ppo.minibatches=2", "ppo.epochs=1", *overrides],
    )  # fmt: skip


@pytest.fixture(scope="module")
def library():
    cfg = config()
    model, _ = load_arena(cfg)
    single, _ = synthetic_sets(0)
    return model, ReferenceLibrary.build(model, ArenaLayout.from_model(model, names), single, cfg.sim.policy_hz)


def random_state(g, n=5, R=3):
    q = torch.randn(n, 35, generator=g)
    q[:, 3:7] /= q[:, 3:7].norm(dim=-1, keepdim=True)
    ref = torch.randn(n, R, 35, generator=g)
    ref[..., 3:7] /= ref[..., 3:7].norm(dim=-1, keepdim=True)
    return RawState(q, torch.randn(n, 34, generator=g), torch.randn(n, 15, 3, generator=g)), ref


def moved(q: torch.Tensor, yaw: float, shift) -> torch.Tensor:
    """qpos-like rows turned by yaw about z and shifted on the floor."""
    c, s = np.cos(yaw), np.sin(yaw)
    R = torch.tensor([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=torch.float32)
    out = q.clone()
    out[..., 0:3] = q[..., 0:3] @ R.T + torch.tensor(shift, dtype=torch.float32)
    turn = rot.yaw_quat(np.array([yaw]))
    out[..., 3:7] = torch.from_numpy(rot.quat_mul(turn, q[..., 3:7].numpy())).float()
    return out


def test_features_invariant_to_moving_fighter_and_reference_together():
    me, ref = random_state(torch.Generator().manual_seed(0))
    obs = tracker_observation(SPEC, me, ref)
    assert obs.shape == (5, TrackerSpec((1, 2, 8), 0.5).obs_size(SPEC))
    yaw, shift = 1.1, [2.0, -0.5, 0.0]
    c, s = np.cos(yaw), np.sin(yaw)
    R = torch.tensor([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=torch.float32)
    qvel = me.qvel.clone()
    qvel[:, 0:3] = me.qvel[:, 0:3] @ R.T  # world linear velocity turns; angular is local
    me2 = RawState(moved(me.qpos, yaw, shift), qvel, me.xpos @ R.T + torch.tensor(shift))
    assert torch.allclose(obs, tracker_observation(SPEC, me2, moved(ref, yaw, shift)), atol=1e-5)
    # ... but not to moving the reference alone
    assert not torch.allclose(obs, tracker_observation(SPEC, me, moved(ref, yaw, shift)), atol=1e-3)


def test_residual_mapping():
    ref = torch.zeros(2, 35)
    ref[:, 7:] = torch.linspace(-1.0, 1.0, 28)
    low, high = torch.full((28,), -0.8), torch.full((28,), 0.9)
    zero = residual_to_ctrl(torch.zeros(2, 28), ref, 0.5, low, high)
    assert torch.allclose(zero, ref[:, 7:].clamp(-0.8, 0.9)), "a = 0 holds PD targets on the reference"
    up = residual_to_ctrl(torch.full((2, 28), 3.0), ref, 0.5, low, high)  # actions clip at 1
    assert torch.allclose(up, (ref[:, 7:] + 0.5).clamp(-0.8, 0.9))
    down = residual_to_ctrl(torch.full((2, 28), -0.5), ref, 0.5, low, high)
    assert torch.allclose(down, (ref[:, 7:] - 0.25).clamp(-0.8, 0.9))


def test_library_mirrors_holds_clip_ends_and_places(library):
    model, lib = library
    assert len(lib.names) == 6 and sum(n.endswith("_mirror") for n in lib.names) == 3
    last = lib.clip_start[0] + lib.clip_len[0] - 1
    idx = lib.ahead(np.array([last - 3, last]), (1, 2, 8))
    assert idx.tolist() == [[last - 2, last - 1, last], [last, last, last]]
    frames = np.array([5, 40])
    at = np.array([[0.7, 1.0, -2.0, 0.1, 0.2], [-2.0, 0.0, 0.5, -0.3, 0.0]])
    want, _ = place(lib.qpos[frames], lib.qvel[frames], at[:, 0], at[:, 1:3], at[:, 3:5])
    assert np.allclose(lib.placed_qpos(frames, at), want)
    # body positions follow the root: the pelvis row is the placed root position
    assert np.allclose(lib.placed_points(lib.xpos[frames], at)[:, 0], want[:, 0:3], atol=1e-9)


def test_reward_is_one_on_the_reference_and_falls_off(library):
    _, lib = library
    cfg = config().tracker
    f = np.array([3, 10])
    same = rw.Sample(lib.qpos[f], lib.qvel[f], lib.xpos[f], lib.com[f])
    terms = rw.reward_terms(same, same, SPEC.key_body_ids, cfg)
    assert all(np.allclose(v, 1.0) for v in terms.values())
    total = rw.total_reward(terms, cfg)
    assert np.allclose(total, cfg.w_pose + cfg.w_vel + cfg.w_end + cfg.w_root + cfg.w_com)
    off = rw.Sample(lib.qpos[f] + np.r_[np.zeros(7), np.full(28, 0.2)], lib.qvel[f], lib.xpos[f], lib.com[f])
    t2 = rw.reward_terms(off, same, SPEC.key_body_ids, cfg)
    assert np.allclose(t2["pose"], np.exp(-cfg.k_pose * 28 * 0.04)) and np.allclose(t2["root"], 1.0)
    shifted = lib.xpos[f] + np.array([0.6, 0.0, 0.0])
    assert (rw.body_drift(shifted, lib.xpos[f]).max(-1) > cfg.max_body_error_m).all()
    assert np.allclose(rw.body_pose_error(shifted, lib.xpos[f]), 0.0), "pose error is root-relative"


def test_env_episodes_are_per_fighter(library):
    model, lib = library
    cfg = config("tracker.push_prob=0.0")
    env = TrackerEnv(cfg, model, lib)
    state = env.reset(seed=1)
    assert state.raw.qpos.shape == (4, 2, 35) and state.ref.shape == (4, 2, 3, 35)
    assert not env.arena.fallen().any()
    # the reset state is the reference's current frame placed in the world
    now = env.reference_now(np.arange(4))
    assert np.allclose(env.arena.qpos[:, env.arena._qpos_idx].reshape(-1, 35)[:, 7:], now.qpos[:, 7:], atol=1e-6)
    before = env.arena.qpos[:, env.arena._qpos_idx[1]].copy()
    env.reset_fighters(np.array([0, 2]), np.array([0, 0]))  # red of copies 0 and 2 only
    assert np.allclose(env.arena.qpos[:, env.arena._qpos_idx[1]], before), "blue must keep its state"
    red, blue = env.arena._qpos_idx[0][:2], env.arena._qpos_idx[1][:2]
    d = np.linalg.norm(env.arena.qpos[:, red] - env.arena.qpos[:, blue], axis=-1)
    lo, hi = cfg.tracker.opponent_distance_m
    assert ((d[[0, 2]] >= lo - 1e-6) & (d[[0, 2]] <= hi + 1e-6)).all()
    for _ in range(20):
        state = env.step(torch.zeros(4, 2, 28), state.ref)
        assert torch.isfinite(state.reward).all() and all(torch.isfinite(t).all() for t in state.raw)
        assert ((state.reward >= 0) & (state.reward <= 1.0 + 1e-6)).all()
    assert state.done.dtype == torch.bool and state.done.shape == (4, 2)


def test_pushes_hit_torso_or_pelvis_only(library):
    model, lib = library
    env = TrackerEnv(config("tracker.push_prob=1.0", "tracker.push_impulse_ns=[10.0, 10.0]"), model, lib)
    env.reset(seed=0)
    env._push()
    x = env.arena.xfrc
    pushed = np.argwhere(np.abs(x).sum(-1) > 0)
    allowed = set(env._push_bodies.ravel().tolist())
    assert len(pushed) == 8 and {int(b) for _, b in pushed} <= allowed
    force = np.linalg.norm(x[pushed[:, 0], pushed[:, 1], 0:3], axis=-1)
    assert np.allclose(force * env.dt, 10.0) and np.allclose(x[..., 2], 0.0)


def test_config_refuses_bad_tracker_values():
    with pytest.raises(ConfigError, match="tracker.ref_offsets_steps"):
        config("tracker.ref_offsets_steps=[0, 2]")
    with pytest.raises(ConfigError, match="tracker.push_impulse_ns"):
        config("tracker.push_impulse_ns=[30.0, 5.0]")
    with pytest.raises(ConfigError, match="run.kind"):
        config("run.kind=dancer")


@pytest.mark.parametrize("overrides", [(), ("tracker.hard_start_frac=0.5", "tracker.max_body_error_m=0.1")])
def test_agent_iteration_and_exact_resume(library, overrides):
    model, lib = library
    cfg = config(*overrides)
    a = TrackerAgent(cfg, lib)
    m = a.train_iteration()
    assert all(np.isfinite(v) for v in m.values())
    assert "reward/pose" in m and "ppo/tracker/policy_loss" in m
    buf = io.BytesIO()  # through bytes, as a checkpoint file (state dicts share the live tensors)
    torch.save(a.state_dict(), buf)
    buf.seek(0)
    state = torch.load(buf, weights_only=False)
    b = TrackerAgent(cfg, lib)
    b.load_state_dict(state)
    a.train_iteration()
    b.train_iteration()
    for (k, va), vb in zip(a.actor.state_dict().items(), b.actor.state_dict().values()):
        assert torch.equal(va, vb), k


def test_init_from_keeps_the_optimisers_moments_with_this_configs_step_sizes(library):
    _, lib = library
    a = TrackerAgent(config(), lib)
    a.train_iteration()
    b = TrackerAgent(config("ppo.actor_lr=5e-5"), lib)
    b.load_weights(a.state_dict())
    sa, sb = a.actor_opt.state_dict(), b.actor_opt.state_dict()
    assert sb["state"] and sa["state"].keys() == sb["state"].keys()
    for k in sa["state"]:
        assert torch.equal(sa["state"][k]["exp_avg_sq"], sb["state"][k]["exp_avg_sq"])
    assert [g["lr"] for g in b.actor_opt.param_groups] == [5e-5]
    # stripped weights (the shipped ones) carry no moments: the optimiser starts fresh
    c = TrackerAgent(config(), lib)
    c.load_weights({k: v for k, v in a.state_dict().items() if not k.endswith("_opt")})
    assert not c.actor_opt.state_dict()["state"]


def test_init_actors_takes_a_snapshots_actor_and_refuses_another_action_mapping(library):
    _, lib = library
    a = TrackerAgent(config(), lib)
    a.train_iteration()
    snapshot = a.policy_payload()
    b = TrackerAgent(config(), lib)
    assert b.load_actors(snapshot) == f"{a.run_id} iteration 1"
    for k, v in a.actor.state_dict().items():
        assert torch.equal(b.actor.state_dict()[k], v), k
    wider = TrackerAgent(config("tracker.residual_scale_rad=1.0"), lib)
    with pytest.raises(ValueError, match="residual_scale_rad"):
        wider.load_actors(snapshot)
    with pytest.raises(ValueError, match="residual_scale_rad"):
        wider.load_weights(a.state_dict())  # --init-from refuses it too
    with pytest.raises(ValueError, match="not a tracker policy"):
        b.load_actors({**snapshot, "format": "aip.policy/1"})


def test_a_fresh_actors_first_residuals_are_as_small_in_radians_at_any_scale(library):
    _, lib = library
    obs = torch.randn(16, TrackerAgent(config(), lib).obs_size, generator=torch.Generator().manual_seed(3))
    rad = {}
    for scale in (0.5, 2.0):
        torch.manual_seed(11)
        agent = TrackerAgent(config(f"tracker.residual_scale_rad={scale}"), lib)
        with torch.no_grad():
            rad[scale] = agent.actor(obs) * scale
    assert rad[0.5].abs().max() > 0
    assert torch.allclose(rad[2.0], rad[0.5], atol=1e-6)


def test_hard_starts_learn_where_the_env_loses_tracks(library):
    model, lib = library
    env = TrackerEnv(config("tracker.hard_start_frac=1.0", "tracker.max_body_error_m=0.15", "tracker.push_prob=0"), model, lib)
    state = env.reset(seed=0)
    for _ in range(40):  # no residual: some tracks drift past 0.15 m and are lost
        state = env.step(torch.zeros(env.num_envs, env.num_fighters, env.act_size), state.ref)
    s = env.starts
    assert s.visits.sum() > 0 and s.losses.sum() > 0
    rate = s.loss_rate()
    frames = s.draw(env.rng, 500)
    assert (rate[s.window_of[frames]] > 0).all()  # every hard draw in a window followed by losses
    saved = env.state_dict()
    again = TrackerEnv(config("tracker.hard_start_frac=1.0"), model, lib)
    again.load_state_dict(saved)
    np.testing.assert_array_equal(again.starts.loss_rate(), rate)


def test_falls_are_counted_with_the_drift_rule_off(library):
    """The evaluation's falls figure tracks the set with the drift rule off (nothing restarts a
    boxer that strays); lost tracks keep it on. An untrained tracker under a 5 cm drift rule
    loses every clip to drifts, and without the rule is only ever ended by a fall."""
    from aip.tracker import evaluation as ev

    model, lib = library
    agent = TrackerAgent(config("tracker.max_body_error_m=0.05"), lib)
    strict = ev.track_set(agent, lib, loops=1)
    free = ev.track_set(agent, lib, loops=1, drift_rule=False)
    assert strict["drifts"] > 0 and free["drifts"] == 0
    assert free["lost_per_min"] == free["falls_per_min"] == free["falls"] / free["tracked_minutes"]
    # both cover the whole set, each clip played to its end: a step for each frame but the last
    whole = np.sum(lib.clip_len - 1) / agent.cfg.sim.policy_hz / 60.0
    assert free["tracked_minutes"] == pytest.approx(whole) and strict["tracked_minutes"] >= whole


def smoke_checkpoint(tmp_path: Path, *more: str) -> Path:
    """checkpoint.pt of train.py on the smoke tracker config (2 iterations, synthetic clips)."""
    runs = tmp_path / "runs"
    subprocess.run([sys.executable, str(REPO / "trainer/train.py"), "--config", str(REPO / "trainer/configs/smoke_tracker.toml"),
                    "--set", "run.iterations=2", "--set", "run.checkpoint_every_iters=2", "--set", "env.data_source=synthetic",
                    "--set", f"run.runs_dir={runs}", "--set", "run.progress_bar=false", *more],
                   check=True, capture_output=True, timeout=600)  # fmt: skip
    return next(runs.glob("*/checkpoint.pt"))


def test_evaluate_ranks_a_runs_snapshots_on_loops_the_evaluation_does_not_use(tmp_path):
    run = smoke_checkpoint(tmp_path, "--set", "run.snapshot_every_iters=1").parent
    proc = subprocess.run([sys.executable, str(REPO / "trainer/evaluate.py"), str(run), "--snapshots", "2"],
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    report = json.loads((run / "eval" / "snapshots.json").read_text())
    assert report["loops"] == list(evaluation.HELD_OUT_LOOPS) and min(report["loops"]) >= 3  # track_set uses 0-2
    (row,) = report["snapshots"]  # iteration 1 is before --snapshots 2
    assert row["policy"] == "policy_000002.pt" and row["iteration"] == 2
    metrics = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    assert row["train_hours"] == pytest.approx(sum(m["perf/iteration_s"] for m in metrics) / 3600.0)
    assert row["tracked_minutes"] > 0 and row["falls_per_min"] == row["falls"] / row["tracked_minutes"]
    assert 0 < row["body_error_cm_mean"] <= row["body_error_cm_p95"]
    assert "policy_000002.pt" in proc.stdout and (run / "eval" / "snapshots.png").stat().st_size > 0
    proc = subprocess.run([sys.executable, str(REPO / "trainer/evaluate.py"), str(run), "--snapshots", "3"],
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    assert proc.returncode == 2 and "no policy_<iteration>.pt snapshots from iteration 3" in proc.stderr


def test_train_py_and_export(tmp_path):
    """train.py on the smoke tracker config, then export_onnx.py: parity with torch, the metadata
    that tells a tracker from a fighter policy, and a zero-residual check of the graph."""
    ckpt = smoke_checkpoint(tmp_path)
    out = tmp_path / "export"
    proc = subprocess.run([sys.executable, str(REPO / "export/export_onnx.py"), str(ckpt), "-o", str(out)],
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "parity_ok: True" in proc.stdout
    model = onnx.load(str(out / "tracker.onnx"))
    meta = {p.key: p.value for p in model.metadata_props}
    assert meta["aip/kind"] == "tracker" and meta["aip/ref_offsets"] == "1 2 8" and "aip/fighter" not in meta
    assert [i.name for i in model.graph.input] == ["self_qpos", "self_qvel", "self_xpos", "ref_qpos"]
    assert (out / "parity" / "tracker_states.txt").read_text().startswith("aip-tracker-parity 1 ")
    # the ONNX graph applies the residual to the first reference frame, inside the ctrl range
    sess = ort.InferenceSession(str(out / "tracker.onnx"), providers=["CPUExecutionProvider"])
    q = np.zeros((1, 35), np.float32)
    q[0, 2], q[0, 3] = 0.9, 1.0
    ref = np.repeat(q[:, None], 3, 1)
    ctrl = sess.run(["ctrl"], {"self_qpos": q, "self_qvel": np.zeros((1, 34), np.float32),
                               "self_xpos": np.zeros((1, 15, 3), np.float32), "ref_qpos": ref})[0]  # fmt: skip
    assert ctrl.shape == (1, 28) and np.abs(ctrl).max() <= 0.5 + 1e-6


def test_ship_tracker_replaces_only_after_export_and_evaluation(tmp_path):
    """export/ship_tracker.py on a smoke run: the shipped model, fixtures, evaluation and the
    weights to continue (stripped of optimiser and simulator state), every file named."""
    ckpt = smoke_checkpoint(tmp_path)
    dest, weights = tmp_path / "policies", tmp_path / "weights"
    proc = subprocess.run([sys.executable, str(REPO / "export/ship_tracker.py"), str(ckpt), "--dest", str(dest),
                           "--weights", str(weights), "--trials", "1", "--loops", "1", "--commanded-s", "5"],
                          capture_output=True, text=True, timeout=900)  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    for f in ("tracker.onnx", "parity/tracker_states.txt", "tracker_evaluation.json"):
        assert (dest / f).is_file() and f"replaced: {dest / f}" in proc.stdout
    # the evaluation ran the shipped model in the runtime's core too, under each player
    runtime = json.loads((dest / "tracker_evaluation.json").read_text())["runtime"]
    assert set(runtime) >= {"script", "random", "pressing"}, runtime
    assert all(runtime[k] >= 0 for k in ("script", "random", "pressing"))
    # and counted the punches of the clip player's poses and of the tracked bodies by one rule
    punches = json.loads((dest / "tracker_evaluation.json").read_text())["punches"]
    assert punches["reference_onsets"] > 0 and 0 <= punches["tracked_onsets"] and punches["boxers"] == 8, punches
    by = punches["by_command"]
    assert set(by) == {"jab", "cross", "hook"} and sum(v["issued"] for v in by.values()) > 0, by
    assert sum(v["reference"] for v in by.values()) == punches["reference_onsets"], by
    assert sum(v["tracked"] for v in by.values()) == punches["tracked_onsets"], by
    state = torch.load(weights / "checkpoint.pt", weights_only=False)
    assert "actor_opt" not in state and "env" not in state and state["format"] == "aip.tracker_checkpoint/1"
    assert (weights / "training.json").is_file() and "train_hours" in (weights / "training.json").read_text()
    # the weights continue a run: --init-from accepts them
    agent = TrackerAgent(load_config(weights / "config.toml", ["env.num_envs=2", "env.data_source=synthetic"]))
    assert agent.load_weights(state)["iteration"] == 2
    bad = subprocess.run([sys.executable, str(REPO / "export/ship_tracker.py"), str(tmp_path / "nope.pt"), "--dest",
                          str(dest), "--weights", str(weights)], capture_output=True, text=True, timeout=300)  # fmt: skip
    assert bad.returncode == 2 and "nope.pt" in bad.stderr


SHIPPED = REPO / "demo_project" / "policies" / "tracker.onnx"
WEIGHTS = REPO / "trainer" / "weights" / "tracker"


@pytest.mark.skipif(not SHIPPED.exists(), reason="no tracker shipped")
def test_shipped_tracker_matches_its_weights():
    """The shipped tracker.onnx is the export of trainer/weights/tracker/policy.pt: same run and
    iteration, and ONNX Runtime reproduces the torch policy on the shipped parity states."""
    from aip.tracker.policy import load_tracker

    model = onnx.load(str(SHIPPED))
    meta = {p.key: p.value for p in model.metadata_props}
    tracker, payload = load_tracker(WEIGHTS / "policy.pt")
    assert meta["aip/kind"] == "tracker" and meta["aip/iteration"] == str(payload["iteration"])
    assert meta["aip/run_id"] == str(payload["run_id"])
    lines = (SHIPPED.parent / "parity" / "tracker_states.txt").read_text().splitlines()
    R = int(lines[0].split()[3])
    sess = ort.InferenceSession(str(SHIPPED), providers=["CPUExecutionProvider"])
    for line in lines[1:9]:
        v = np.array(line.split(), dtype=np.float32)
        q, qv, x, ref = v[:35], v[35:69], v[69:114], v[114 : 114 + 35 * R]
        feed = {"self_qpos": q[None], "self_qvel": qv[None], "self_xpos": x.reshape(1, 15, 3),
                "ref_qpos": ref.reshape(1, R, 35)}  # fmt: skip
        got = sess.run(["ctrl"], feed)[0]
        with torch.no_grad():
            want = tracker(*(torch.from_numpy(a) for a in feed.values())).numpy()
        assert np.allclose(got, want, atol=1e-5)
        assert np.allclose(got, v[114 + 35 * R :][None], atol=1e-5), "the fixture's ctrl"


def test_references_wait_for_a_body_held_back(library):
    """hold_within: a reference root more than hold_within_m from its body is moved toward it
    (the runtime's Puppet::hold_within), and not at all within that distance."""
    model, lib = library
    env = TrackerEnv(config("tracker.push_prob=0.0"), model, lib)
    env.reset(seed=0)
    a = env.arena
    before = env.place.copy()
    env.hold_within(np.arange(4))
    assert np.allclose(env.place, before), "a reference at its body is left alone"
    q = a.qpos.copy()
    q[0, a._qpos_idx[0][0]] += 1.0  # red of copy 0 pushed 1 m along x
    a.qpos[:] = q
    env.hold_within(np.arange(4))
    ref = env.reference_now(np.array([0])).qpos.reshape(1, 2, -1)[0, 0]
    body = a.qpos[0, a._qpos_idx[0][0:2]]
    assert np.isclose(np.hypot(*(ref[0:2] - body)), 0.25, atol=1e-6)
    assert np.allclose(env.place[1:], before[1:]) and np.allclose(env.place[0, 1], before[0, 1])


def test_resets_weigh_clips_by_duration_or_equally(library):
    model, _ = library
    single, _ = synthetic_sets(0)
    single = [(c.slice(0.0, s), w) for (c, w), s in zip(single, (4.0, 2.0, 1.0))]  # 121, 61, 31 frames
    lib = ReferenceLibrary.build(model, ArenaLayout.from_model(model, names), single, 30.0, mirror=False)
    counts = {}
    for how in ("duration", "clip"):
        env = TrackerEnv(config(f"tracker.reset_weighting={how}"), model, lib)
        frames = env.starts.draw(env.rng, 20000)
        counts[how] = np.bincount(lib.clip_of[frames], minlength=len(lib.names)) / 20000
    usable = lib.clip_len - min(10, lib.clip_len.max() - 1)  # frames with 10 left to go
    assert np.allclose(counts["duration"], usable / usable.sum(), atol=0.02)
    by_clip = usable / lib.clip_len
    assert np.allclose(counts["clip"], by_clip / by_clip.sum(), atol=0.02)
    assert counts["duration"][0] > 0.6 and abs(counts["clip"][0] - 1 / 3) < 0.05


def test_commanded_episodes_follow_the_clip_player(library):
    """command_frac = 1: every fighter starts at the stand keyframe facing the other, its
    reference is the runtime's clip player under a command player (tracker.commanded), the
    episode outlives the clips it plays, and the env resumes it exactly."""
    if not (REPO / "demo_project/puppet/clips.txt").exists():
        pytest.fail("demo_project/puppet/clips.txt missing: run `make puppet` first")
    model, lib = library
    cfg = config("tracker.push_prob=0.0", "tracker.start_qvel_noise=0.0", "tracker.command_frac=1.0",
                 "tracker.command_players=['script', 'pressing']", "env.episode_s=3.0")  # fmt: skip
    env = TrackerEnv(cfg, model, lib)
    state = env.reset(seed=2)
    a = env.arena
    assert env.cmd.active.all()
    key = model.key_qpos[0][a._qpos_idx]  # (F, 35)
    for f in range(2):
        assert np.allclose(a.qpos[:, a._qpos_idx[f]][:, 7:], key[f, 7:]), "a commanded start is the stand keyframe"
    # what the tracker sees is the clip player's peek; the reward's reference is its pose now
    assert torch.allclose(state.ref, torch.from_numpy(env.cmd.frames).float())
    players = [env.cmd.clip_player[e][f] for e in range(4) for f in range(2)]
    steps, ended_early = int(3.0 * cfg.sim.policy_hz), False
    for i in range(steps):
        if i == steps // 2:
            saved = env.state_dict()
            twin = TrackerEnv(cfg, model, lib)
            twin.reset(seed=9)
            twin.load_state_dict(copy.deepcopy(saved))
            twin_state = copy.copy(state)
        state = env.step(torch.zeros(4, 2, 28), state.ref)
        now = env.reference_now(np.arange(4))
        live = env.cmd.active.reshape(-1) & ~state.done.numpy().reshape(-1)
        assert np.allclose(now.qpos[live], np.stack([p.pose for p in players])[live])
        ended_early |= bool((state.truncated & (state.episode_steps < cfg.derived.episode_steps)).any())
        if i >= steps // 2:
            twin_state = twin.step(torch.zeros(4, 2, 28), twin_state.ref)
            assert torch.equal(twin_state.ref, state.ref) and torch.equal(twin_state.reward, state.reward)
        players = [env.cmd.clip_player[e][f] for e in range(4) for f in range(2)]
    assert not ended_early, "a commanded episode ends by the clock or a lost track, not at a clip's end"
    commands = {p.current_command for p in players}
    assert commands - {"guard"} or any(p.counter > 1 for p in players), "the command players played"


@pytest.mark.parametrize("rule", ["world", "pose"])
def test_commanded_loss_rule_world_or_pose(library, rule):
    """tracker.command_loss: a commanded body 0.24 m off its reference (within the hold, pose
    the same) is lost by the world rule at max_body_error_m 0.2, not by the pose rule."""
    if not (REPO / "demo_project/puppet/clips.txt").exists():
        pytest.fail("demo_project/puppet/clips.txt missing: run `make puppet` first")
    model, lib = library
    cfg = config("tracker.push_prob=0.0", "tracker.start_qvel_noise=0.0", "tracker.command_frac=1.0",
                 "tracker.max_body_error_m=0.2", f"tracker.command_loss={rule}")  # fmt: skip
    env = TrackerEnv(cfg, model, lib)
    state = env.reset(seed=4)
    a = env.arena
    q = a.qpos.copy()
    q[:, a._qpos_idx[0][0]] += 0.24  # every red moved 0.24 m along x, its pose unchanged
    a.qpos[:] = q
    a.batch.forward(np.arange(4), stage=mujoco.mjtStage.mjSTAGE_VEL)
    state = env.step(torch.zeros(4, 2, 28), state.ref)
    lost = state.terminated.numpy()[:, 0] & ~state.fell.numpy()[:, 0]
    assert lost.all() if rule == "world" else not lost.any()
