"""TrainConfig: defaults, TOML loading, --set overrides, unknown keys, resolved copy, hash."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from aip.config import SECTIONS, ConfigError, TrainConfig, field_docs, load_config, write_config

CONFIGS = Path(__file__).resolve().parents[2] / "trainer" / "configs"


def test_defaults_validate_and_derive():
    cfg = load_config(None)
    d = cfg.derived
    assert d.substeps == 4
    assert d.policy_dt_s == pytest.approx(1 / 30)
    assert d.episode_steps == round(cfg.env.episode_s * 30)
    assert d.batch_env_steps == cfg.env.num_envs * cfg.ppo.horizon_steps


def test_every_field_has_a_doc():
    for name, cls in SECTIONS.items():
        docs = field_docs(cls)
        missing = [f.name for f in dataclasses.fields(cls) if not docs.get(f.name)]
        assert not missing, f"[{name}] fields without a doc line: {missing}"


@pytest.mark.parametrize("name", ["smoke.toml", "shadowbox.toml", "spar.toml", "spar_onset.toml", "spar_partner.toml"])
def test_shipped_configs_load(name):
    cfg = load_config(CONFIGS / name)
    assert cfg.run.name == name.removesuffix(".toml")


def test_unknown_key_lists_valid_ones(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[ppo]\nlearning_rate = 1e-3\n")
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert "ppo.learning_rate" in str(err.value) and "ppo.actor_lr" in str(err.value)
    with pytest.raises(ConfigError, match="valid keys"):
        load_config(None, ["nosuch.key=1"])


def test_overrides_are_typed():
    cfg = load_config(
        None,
        ["ppo.actor_lr=1e-3", "env.num_envs=8", "disc.hidden=[64, 32]", "disc.reward_form=lsgan"],
    )
    assert cfg.ppo.actor_lr == 1e-3 and cfg.env.num_envs == 8
    assert cfg.disc.hidden == [64, 32] and cfg.disc.reward_form == "lsgan"
    with pytest.raises(ConfigError, match="must be int"):
        load_config(None, ["env.num_envs=1.5"])
    with pytest.raises(ConfigError, match="reward_form"):
        load_config(None, ["disc.reward_form=wgan"])
    with pytest.raises(ConfigError, match="substeps"):
        load_config(None, ["sim.policy_hz=7"])


def test_resolved_copy_round_trips(tmp_path):
    cfg = load_config(CONFIGS / "smoke.toml", ["ppo.gamma=0.98"])
    write_config(cfg, tmp_path / "config.toml")
    again = load_config(tmp_path / "config.toml")
    assert again == cfg and again.hash() == cfg.hash()
    assert again.hash() != TrainConfig().hash()


def test_docs_list_every_key():
    doc = (CONFIGS.parents[1] / "docs" / "trainer.md").read_text()
    missing = [
        f"{s}.{f.name}"
        for s, cls in SECTIONS.items()
        for f in dataclasses.fields(cls)
        if f"`{s}.{f.name}`" not in doc
    ]
    assert not missing, f"docs/trainer.md's config reference lacks {missing}"


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("env.num_envs=-4", "env.num_envs = -4: must be a whole number >= 1"),
        ("ppo.gamma=1.5", "ppo.gamma = 1.5: must be in (0, 1]"),
        ("ppo.gamma=0", "ppo.gamma = 0.0: must be in (0, 1]"),
        ("ppo.gamma=nan", "ppo.gamma = nan: must be finite (NaN and infinity are refused)"),
        ("ppo.gae_lambda=-0.1", "ppo.gae_lambda = -0.1: must be in [0, 1]"),
        ("ppo.actor_lr=0", "ppo.actor_lr = 0.0: must be > 0"),
        ("disc.lr=-1e-5", "disc.lr = -1e-05: must be > 0"),
        ("ppo.critic_lr=inf", "ppo.critic_lr = inf: must be finite (NaN and infinity are refused)"),
        ("ppo.action_std=0", "ppo.action_std = 0.0: must be > 0"),
        ("ppo.epochs=0", "ppo.epochs = 0: must be a whole number >= 1"),
        ("ppo.horizon_steps=0", "ppo.horizon_steps = 0: must be a whole number >= 1"),
        ("disc.batch_size=0", "disc.batch_size = 0: must be a whole number >= 1"),
        ("run.iterations=0", "run.iterations = 0: must be a whole number >= 1"),
        ("run.checkpoint_every_iters=0", "run.checkpoint_every_iters = 0: must be a whole number >= 1"),
        ("disc.hidden=[64, 0]", "disc.hidden = [64, 0]: must be a non-empty list of layer widths >= 1"),
        ("env.rsi_distance_m=[1.0, nan]", "env.rsi_distance_m = [1.0, nan]: must be finite"),
        ("sim.sim_dt_s=0", "sim.sim_dt_s = 0.0: must be > 0"),
        ("run.device=gpu", "run.device = \"gpu\": must be one of 'cpu', 'cuda', 'auto'"),
        ("env.num_envs=4", "sim.pipeline_groups = 8: must be in [1, env.num_envs = 4]"),
    ],
)
def test_out_of_range_values_are_refused_naming_key_value_and_range(override, message):
    base = ["sim.pipeline_groups=8"] if override == "env.num_envs=4" else []
    with pytest.raises(ConfigError) as err:
        load_config(CONFIGS / "smoke.toml", [*base, override])
    assert str(err.value).startswith(message), str(err.value)
    assert "\n" not in str(err.value)


def test_nan_is_refused_in_every_float_field():
    floats = [
        f"{s}.{f.name}"
        for s, cls in SECTIONS.items()
        for f in dataclasses.fields(cls)
        if f.type in ("float", float)
    ]
    assert len(floats) > 30
    for key in floats:
        with pytest.raises(ConfigError, match=rf"^{key} = nan: must be finite"):
            load_config(None, [f"{key}=nan"])


def test_config_file_mistakes_name_the_file(tmp_path):
    with pytest.raises(ConfigError, match=r"config file .*nosuch\.toml: No such file"):
        load_config(tmp_path / "nosuch.toml")
    broken = tmp_path / "broken.toml"
    broken.write_text("[ppo]\ngamma = = 0.9\n")
    with pytest.raises(ConfigError, match=r"config file .*broken\.toml: not valid TOML \(.*line 2"):
        load_config(broken)
