"""Every experiment composes and validates; bad overrides fail naming the key."""

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.errors import ConfigCompositionException
from omegaconf.errors import ConfigKeyError, ValidationError

import runway_rl.training.schema  # noqa: F401  (registers the typed schema)
from runway_rl.envs import RunwayInspectionEnv
from runway_rl.training.validate import ConfigError, support_bounds, validate_config

CONF = str(Path(__file__).resolve().parents[1] / "conf")
EXPERIMENTS = sorted(p.stem for p in (Path(CONF) / "experiment").glob("*.yaml"))


def _compose(*overrides):
    with initialize_config_dir(config_dir=CONF, version_base=None):
        return compose(config_name="config", overrides=list(overrides))


def test_all_paper_studies_exist():
    expected = {"indoor1q", "indoor2q", "outdoor1q", "outdoor2qn", "outdoor2q", "outdoor2qf",
                "grid4x", "grid9x", "shape_c", "shape_l", "outdoor2qep", "swarm3", "swarm5",
                "swarm8", "swarm12", "delay"}
    assert expected <= set(EXPERIMENTS)


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_experiment_composes_and_builds_env(name):
    cfg = _compose(f"+experiment={name}")
    env_cfg = validate_config(cfg)
    env = RunwayInspectionEnv(env_cfg, batch_size=2, seed=0)
    td = env.reset()
    assert td["agents", "observation"].shape == (2, env_cfg.n_agents, env.obs_dim)
    v_min, v_max = support_bounds(cfg, env_cfg)
    assert v_max == env.n_tiles and v_min <= 0


def test_presets_follow_the_paper():
    cfg = _compose("+experiment=grid9x")
    env_cfg = validate_config(cfg)
    assert (env_cfg.length, env_cfg.width, env_cfg.accel_max, env_cfg.vel_max) == (124.0, 12.5, 2.5, 5.0)
    assert (env_cfg.tiles_long, env_cfg.tiles_wide, env_cfg.max_steps) == (24, 12, 1500)
    assert support_bounds(cfg, env_cfg) == (0.0, 288.0)
    swarm = validate_config(_compose("+experiment=swarm3"))
    assert swarm.n_agents == 3 and swarm.proximity_c2 == 2.15
    assert validate_config(_compose("+experiment=swarm8")).proximity_c2 == 1.08
    indoor = validate_config(_compose())
    assert (indoor.length, indoor.accel_max, indoor.vel_max, indoor.max_steps) == (4.0, 2.0, 4.0, 300)


def test_unknown_experiment_lists_known_ones():
    with pytest.raises(ConfigCompositionException) as err:
        _compose("+experiment=outdoor7q")
    msg = str(err.value) + str(err.value.__cause__)
    assert "outdoor7q" in msg and "outdoor2q" in msg and "indoor1q" in msg


def test_unknown_key_is_named():
    with pytest.raises(ConfigCompositionException) as err:
        _compose("algo.learning_rate=0.1")
    assert "learning_rate" in str(err.value.__cause__) or "learning_rate" in str(err.value)


def test_wrong_type_is_named():
    with pytest.raises(ConfigCompositionException) as err:
        _compose("algo.n_atoms=many")
    assert "n_atoms" in str(err.value) + str(err.value.__cause__)


@pytest.mark.parametrize("override, key", [
    ("algo.gamma=1.5", "algo.gamma"),
    ("algo.n_steps=0", "algo.n_steps"),
    ("collector.frames_per_batch=100", "collector.frames_per_batch"),
    ("replay.storage=disk", "replay.storage"),
    ("replay.beta_start=2.0", "replay.beta_start"),
    ("env.dt=0", "env: RunwayConfig.dt"),
    ("env.tiles_long=0", "env: RunwayConfig.tiles_long"),
    ("env.n_agents=0", "env: RunwayConfig.n_agents"),
    ("eval.failure=[3,20.0]", "eval.failure"),
    ("device=tpu", "device"),
    ("eval.select=last", "eval.select"),
    ("algo.v_max=-1.0", "algo.v_max"),
])
def test_bad_values_fail_naming_the_key(override, key):
    cfg = _compose(override)
    with pytest.raises(ConfigError) as err:
        validate_config(cfg)
    assert str(err.value).startswith(key)


def test_algo_d4pg_is_the_paper_and_the_default_changes_only_three_keys():
    """algo=d4pg: Appendix A as printed; the default d4pg_fast differs in exactly the
    critic lr and the noise schedule (what RESULTS.md measured)."""
    paper, fast = _compose("algo=d4pg").algo, _compose().algo
    assert (paper.lr_actor, paper.lr_critic, paper.batch_size, paper.n_steps) == (1e-4, 1e-4, 256, 5)
    assert (paper.noise_decay, paper.noise_episodes, paper.target_eps) == (0.99998, "per_world", 0.001)
    differ = {k for k in paper if paper[k] != fast[k]}
    assert differ == {"lr_critic", "noise_decay", "noise_episodes"}
    assert (fast.lr_critic, fast.noise_decay, fast.noise_episodes) == (3e-4, 0.9997, "total")
