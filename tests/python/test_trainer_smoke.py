"""A tiny training run end to end, and exact resume.

The smoke run uses synthetic clips (tests must not depend on a built dataset cache), the
shipped smoke config with a smaller budget, and checks that the losses stay finite and that
every discriminator tells dataset transitions from those of a random policy.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest
import torch
from drive_checks import assert_resume_is_exact

from aip import features as feat
from aip.cli import UserError
from aip.config import load_config
from aip.env import observations
from aip.networks import Actor
from aip.runlog import read_metrics

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "trainer"))
import train  # noqa: E402  (trainer/train.py, the CLI, after its folder is on sys.path)

SMOKE = ROOT / "trainer" / "configs" / "smoke.toml"


def smoke_overrides(tmp_path: Path, iterations: int) -> list[str]:
    return [
        "env.data_source=synthetic",
        f"run.runs_dir={json.dumps(str(tmp_path))}",
        f"run.iterations={iterations}",
        "run.progress_bar=false",
    ]


@torch.no_grad()
def random_policy_inputs(agent, steps: int = 24):
    """Discriminator inputs of transitions made by a randomly initialised policy (fresh actors,
    another seed: what every run starts from), on held-out reset seeds."""
    env, spec, cfg = agent.env, agent.spec, agent.cfg
    torch.manual_seed(4321)
    actors = [
        Actor(spec.obs_size, env.act_size, cfg.ppo.actor_hidden, cfg.ppo.action_std)
        for _ in agent.fighters
    ]
    raw = env.reset(seed=12345).raw
    gen = torch.Generator().manual_seed(7)
    ints, commons = [[] for _ in agent.fighters], []
    for _ in range(steps):
        obs = observations(spec, raw)
        a = torch.stack([actor.dist(obs[:, f]).mean for f, actor in enumerate(actors)], 1)
        a = a + cfg.ppo.action_std * torch.randn(a.shape, generator=gen)
        state = env.step(a)
        nxt = observations(spec, state.next_raw)
        for f in range(len(agent.fighters)):
            ints[f].append(feat.disc_int_input(spec, obs[:, f], nxt[:, f]))
        commons.append(feat.disc_common_input(spec, obs, nxt).flatten(0, 1))
        raw = state.raw
    return [torch.cat(x) for x in ints], torch.cat(commons)


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("runs")
    cfg = load_config(SMOKE, smoke_overrides(tmp, 40))
    run_dir = tmp / "smoke"
    run_dir.mkdir()
    agent = train.train(cfg, run_dir, resume=False)
    return agent, run_dir


def test_smoke_run_writes_its_folder(smoke_run):
    _, run_dir = smoke_run
    for name in ("config.toml", "run.json", "checkpoint.pt", "policy.pt", "metrics.jsonl"):
        assert (run_dir / name).exists(), name
    assert list((run_dir / "tb").glob("events.*"))
    info = json.loads((run_dir / "run.json").read_text())
    assert info["reward_form"] == "bce" and len(info["arena_sha256"]) == 64
    policy = torch.load(run_dir / "policy.pt", weights_only=False)
    for key in (
        "actors",
        "feature_spec",
        "action_mapping",
        "config",
        "config_hash",
        "arena_sha256",
        "run_id",
    ):
        assert key in policy, key
    assert policy["run_id"] == run_dir.name
    assert "obs_norm.mean" in policy["actors"][0]


def test_smoke_losses_finite_and_keys_stable(smoke_run):
    _, run_dir = smoke_run
    rows = read_metrics(run_dir)
    assert len(rows) == 40
    keys = [
        "reward/int/red", "reward/int/blue", "reward/style/red", "reward/style/blue",
        "disc/int_red/acc_real", "disc/int_blue/acc_fake", "disc/common/loss", "disc/common/logit_real",
        "ppo/red/policy_loss", "ppo/blue/policy_loss", "ppo/critic/value_loss", "perf/env_steps_per_s",
    ]  # fmt: skip
    for row in rows:
        for k in keys:
            assert k in row and math.isfinite(row[k]), (row["iter"], k, row.get(k))
    assert any("episode/fall_rate" in r for r in rows) and any(
        "episode/length_s" in r for r in rows
    )


def test_each_discriminator_separates_data_from_random_policy(smoke_run):
    agent, _ = smoke_run
    fake_int, fake_common = random_policy_inputs(agent)
    gen = torch.Generator().manual_seed(3)
    checks = []
    for f, name in enumerate(agent.fighters):
        real = agent.demo.sample_interaction(f, 2048, gen)
        checks.append((f"int_{name}", agent.disc_int[f], real, fake_int[f]))
    checks.append(("common", agent.disc_common, agent.demo.sample_common(2048, gen), fake_common))
    for name, disc, real, fake in checks:
        with torch.no_grad():
            acc = 0.5 * ((disc(real) > 0).float().mean() + (disc(fake) < 0).float().mean()).item()
        assert acc > 0.75, f"{name}: accuracy {acc:.2f} (chance 0.5)"


def test_resume_continues_exactly(tmp_path):
    """6 iterations straight == 3 iterations, resume, 3 more (every weight bit for bit)."""
    # with the pipelined rollout (two groups of copies, physics on the worker thread) and partners
    over = smoke_overrides(tmp_path, 6) + [
        "run.checkpoint_every_iters=3",
        "disc.replay_size=600",
        "sim.pipeline_groups=2",
        "env.partner_frac=0.3",  # partners' poses and draws resume too
    ]
    assert_resume_is_exact(SMOKE, over, tmp_path, iterations=6)


def test_resume_refuses_changed_method(tmp_path):
    over = smoke_overrides(tmp_path, 1)
    run_dir = tmp_path / "one"
    run_dir.mkdir()
    train.train(load_config(SMOKE, over), run_dir, resume=False)
    with pytest.raises(UserError, match="only run"):
        train.main(["--resume", str(run_dir), "--set", "ppo.gamma=0.5"])


def test_init_from_starts_a_new_run_from_another_runs_networks(smoke_run, tmp_path):
    """Fine-tuning: a new config (task terms added) starts from the smoke run's weights, with
    fresh counters and its origin in run.json."""
    from aip.agent import AIPAgent

    agent, src_dir = smoke_run
    source = torch.load(src_dir / "checkpoint.pt", weights_only=False)
    over = smoke_overrides(tmp_path, 2) + ["env.task_w_strike=0.5", "env.task_w_hit=1.0"]
    cfg = load_config(SMOKE, over)
    fresh = AIPAgent(cfg)
    origin = fresh.load_weights(source)
    assert origin["iteration"] == agent.iteration == 40 and origin["run_id"] == agent.run_id
    obs = torch.randn(5, agent.spec.obs_size)
    for a, b in zip(agent.actors, fresh.actors):
        assert torch.equal(a.dist(obs).mean, b.dist(obs).mean)
    for name, value in fresh.critic.state_dict().items():
        assert torch.equal(value, source["critic"][name]), f"critic.{name} not loaded"
    assert len(fresh.replay_common) == len(agent.replay_common) > 0

    run_dir = tmp_path / "tuned"
    run_dir.mkdir()
    tuned = train.train(cfg, run_dir, resume=False, init_from=str(src_dir / "checkpoint.pt"))
    info = json.loads((run_dir / "run.json").read_text())
    assert info["init_from"]["iteration"] == 40
    assert info["init_from"]["checkpoint"] == str(src_dir / "checkpoint.pt")
    assert tuned.iteration == 2 and tuned.env_steps == 2 * cfg.env.num_envs * cfg.ppo.horizon_steps
    rows = read_metrics(run_dir)
    assert len(rows) == 2 and all(math.isfinite(r["reward/total/red"]) for r in rows)
    assert any(r["reward/task/red"] > 0 for r in rows), "the strike term must reach the reward"


def test_init_from_refuses_other_network_sizes(smoke_run, tmp_path):
    _, src_dir = smoke_run
    cfg = load_config(SMOKE, smoke_overrides(tmp_path, 1) + ["ppo.actor_hidden=[16]"])
    run_dir = tmp_path / "other"
    run_dir.mkdir()
    with pytest.raises(ValueError, match="actor red does not fit"):
        train.train(cfg, run_dir, resume=False, init_from=str(src_dir / "checkpoint.pt"))


def test_evaluate_writes_report_and_plots(smoke_run):
    import evaluate

    _, run_dir = smoke_run
    report = evaluate.evaluate(run_dir, episodes=4, seed=100_000, bouts=2, bout_s=2.0)
    for key in (
        "fall_rate",
        "mean_time_standing_s",
        "frechet_style",
        "attack_rate_per_min",
        "glove_contact_rate",
    ):
        assert math.isfinite(report["policy"][key]), key
        assert math.isfinite(report["standing_baseline"][key]), key
    assert report["policy"]["episodes"] == 4
    # one first episode per copy, each at most one episode length
    episode_s = report["policy"]["demo_start"]["episode_s"]
    assert 0 < report["policy"]["mean_time_standing_s"] <= episode_s
    for block in ("policy", "standing_baseline"):
        start = report[block]["demo_start"]
        assert start["copies"] == 4
        assert 0 < start["mean_time_standing_s"] <= start["episode_s"]
    for key in ("against_partner", "against_ghost_partner"):
        partnered = report["policy"][key]
        assert list(partnered) == ["red", "blue"]
        for r in partnered.values():
            assert r["copies"] == 4 and 0 < r["mean_time_standing_s"] <= r["episode_s"]
    watch = report["policy"]["watch"]  # bout_bench's watch figures of the run's own policies
    assert watch["pair"]["bouts"] == 2 and 0 <= watch["pair"]["both_standing_frac"] <= 1
    assert math.isfinite(watch["pair"]["style_frechet"]) and watch["standing"]["style_frechet"] > 0
    for name in ("eval.json", "curves.png", "distance.png", "facing.png", "summary.png"):
        assert (run_dir / "eval" / name).stat().st_size > 0, name
    # the summary is a grid a person reads, not a strip: about 1320 x 715 pixels
    import imageio.v3 as iio

    h, w = iio.imread(run_dir / "eval" / "summary.png").shape[:2]
    assert h >= 600 and w / h < 2.5, (w, h)


def test_keyframe_reset_puts_every_copy_on_its_marks(smoke_run):
    agent, _ = smoke_run
    env = agent.env
    raw = env.reset_to_keyframe("stand", qvel_noise=0.0)
    key = env.model.key("stand").id
    for f, fighter in enumerate(env.layout.fighters):
        expect = torch.tensor(env.model.key_qpos[key][fighter.qpos_idx], dtype=torch.float32)
        assert torch.allclose(raw.qpos[:, f], expect.expand_as(raw.qpos[:, f]), atol=1e-6)
    assert float(raw.qvel.abs().max()) == 0.0
    noisy = env.reset_to_keyframe("stand", qvel_noise=0.05, seed=3)
    assert 0.0 < float(noisy.qvel.abs().max()) < 1.0
    # and the copies then step on from there like any other state
    state = env.step(torch.zeros(env.num_envs, env.num_fighters, env.act_size))
    assert torch.isfinite(state.next_raw.qpos).all()


def test_bench_prints_its_figures(capsys):
    import bench

    figures = bench.main(
        [
            "--config",
            str(SMOKE),
            "--iters",
            "1",
            "--set",
            "env.data_source=synthetic",
            "--set",
            "run.progress_bar=false",
        ]
    )
    out = capsys.readouterr().out
    for name in (
        "raw_env_steps_per_s",
        "rollout_env_steps_per_s",
        "train_env_steps_per_s",
        "rollout_over_raw",
    ):
        assert f"{name}: " in out
        assert figures[name] > 0
    # the collection loop cannot be faster than bare physics of the same states (a wrong raw
    # baseline, e.g. one that steps nothing, would show here)
    assert figures["rollout_over_raw"] < 1.5


def test_bench_times_the_tracker_too(capsys):
    import bench

    config = ROOT / "trainer" / "configs" / "smoke_tracker.toml"
    figures = bench.main(["--config", str(config), "--iters", "1", "--set", "env.data_source=synthetic"])
    out = capsys.readouterr().out
    assert "kind: tracker" in out
    assert all(figures[k] > 0 for k in ("raw_env_steps_per_s", "rollout_env_steps_per_s", "train_env_steps_per_s"))
    assert figures["rollout_over_raw"] < 1.5
