"""Distillation of trackers (aip.tracker.distill): the teachers' labels by episode kind, the
regression pulling the student onto them, a distillation run's iterations and exact resume, and
the refusals (a teacher that sees something else, the keys' rules)."""

from __future__ import annotations

import io

import pytest
import test_tracker
import torch

from aip.config import ConfigError, load_config
from aip.tracker.agent import TrackerAgent
from aip.tracker.distill import Teachers, distill_update

DATA_BIAS, COMMANDED_BIAS = 0.3, -0.2  # the teachers' constant actions: told apart in every row


library = test_tracker.library  # its reference library fixture


def config(*overrides):
    return test_tracker.config("sim.num_threads=1", *overrides)


@pytest.fixture(scope="module")
def teachers(library, tmp_path_factory):
    """Two tracker policy files whose actors answer a constant action each."""
    _, lib = library
    out = tmp_path_factory.mktemp("teachers")
    paths = {}
    for name, bias in (("data", DATA_BIAS), ("commanded", COMMANDED_BIAS)):
        agent = TrackerAgent(config(), lib)
        last = agent.actor.net[-1]
        with torch.no_grad():
            last.weight.zero_()
            last.bias.fill_(bias)
        paths[name] = out / f"{name}.pt"
        torch.save(agent.policy_payload(), paths[name])
    return paths


def with_teachers(paths, *more):
    return (f"tracker.teacher_data={paths['data']}", f"tracker.teacher_commanded={paths['commanded']}", *more)


def sees(agent: TrackerAgent) -> dict:
    return {"obs_size": agent.obs_size, "act_size": agent.env.act_size, "feature_spec": agent.spec.to_dict(),
            "tracker_spec": agent.tspec.to_dict()}  # fmt: skip


def test_labels_come_from_the_teacher_of_each_rows_episode(library, teachers):
    _, lib = library
    agent = TrackerAgent(config(), lib)
    t = Teachers(str(teachers["data"]), str(teachers["commanded"]), sees(agent), torch.device("cpu"))
    obs = torch.randn(6, agent.obs_size)
    commanded = torch.tensor([True, False, False, True, False, True])
    got = t.labels(obs, commanded)
    want = torch.where(commanded[:, None], COMMANDED_BIAS, DATA_BIAS).expand_as(got)
    assert torch.allclose(got, want, atol=1e-6)
    alone = Teachers(str(teachers["data"]), "", sees(agent), torch.device("cpu"))  # one teacher for both
    assert torch.allclose(alone.labels(obs, commanded), torch.full_like(got, DATA_BIAS), atol=1e-6)


def test_regression_pulls_the_student_onto_the_teachers(library):
    _, lib = library
    agent = TrackerAgent(config(), lib)
    g = torch.Generator().manual_seed(0)
    obs = torch.randn(256, agent.obs_size, generator=g)
    commanded = torch.rand(256, generator=g) < 0.5
    target = torch.where(commanded[:, None], COMMANDED_BIAS, DATA_BIAS).expand(256, agent.env.act_size)
    opt = torch.optim.Adam(agent.actor.parameters(), lr=1e-3)
    m = distill_update(agent.actor, opt, obs, target, commanded, 30, 4, 1.0, g)
    assert m["distill/loss_before"] > 0.04  # the untrained actor answers about 0
    assert m["distill/loss"] < 0.05 * m["distill/loss_before"], m
    assert m["distill/loss_commanded"] < 0.05 * m["distill/loss_commanded_before"], m


def test_distillation_iterations_learn_both_teachers_and_resume_exactly(library, teachers):
    """With half the episodes commanded: the actor's update is the regression (no PPO policy
    loss), the critic still learns, both kinds of rows are labelled and their losses fall; a
    checkpoint resumes bit for bit (the distillation optimiser's moments with it)."""
    _, lib = library
    cfg = config(*with_teachers(teachers, "tracker.command_frac=0.5", "tracker.distill_lr=1e-3"))
    a = TrackerAgent(cfg, lib)
    first = a.train_iteration()
    assert "ppo/tracker/policy_loss" not in first and "ppo/critic/value_loss" in first
    assert {"distill/loss_data", "distill/loss_commanded"} <= set(first), first
    for _ in range(3):
        last = a.train_iteration()
    for kind in ("data", "commanded"):
        assert last[f"distill/loss_{kind}"] < 0.5 * first[f"distill/loss_{kind}_before"], (kind, first, last)
    buf = io.BytesIO()
    torch.save(a.state_dict(), buf)
    buf.seek(0)
    b = TrackerAgent(cfg, lib)
    b.load_state_dict(torch.load(buf, weights_only=False))
    a.train_iteration(), b.train_iteration()
    for (k, va), vb in zip(a.actor.state_dict().items(), b.actor.state_dict().values()):
        assert torch.equal(va, vb), k


def test_refusals(library, teachers, tmp_path):
    _, lib = library
    with pytest.raises(ConfigError, match="tracker.teacher_data"):
        config(f"tracker.teacher_commanded={teachers['commanded']}")
    with pytest.raises(ConfigError, match="tracker.teacher_data"):
        load_config(None, [f"tracker.teacher_data={teachers['data']}"])  # an AIP run
    with pytest.raises(FileNotFoundError, match="no_such.pt"):
        TrackerAgent(config(f"tracker.teacher_data={tmp_path / 'no_such.pt'}"), lib)
    # a teacher that sees other reference frames than the student
    with pytest.raises(ValueError, match=r"tracker.teacher_data = .*data.pt: its obs_size"):
        TrackerAgent(config(f"tracker.teacher_data={teachers['data']}", "tracker.ref_offsets_steps=[1, 4]"), lib)


def test_init_from_carries_the_distillation_optimisers_moments(library, teachers):
    """--init-from a distillation run: the regression's Adam moments come along (a fresh Adam's
    first steps are full-size in every direction), its step size is this config's."""
    _, lib = library
    a = TrackerAgent(config(*with_teachers(teachers, "tracker.command_frac=0.5")), lib)
    a.train_iteration()
    b = TrackerAgent(config(*with_teachers(teachers, "tracker.distill_lr=5e-5")), lib)
    b.load_weights(a.state_dict())
    sa, sb = a.distill_opt.state_dict(), b.distill_opt.state_dict()
    assert sb["param_groups"][0]["lr"] == 5e-5
    for k, v in sa["state"].items():
        assert torch.equal(v["exp_avg"], sb["state"][k]["exp_avg"]), k
