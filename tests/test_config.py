"""Every experiment composes and validates; bad overrides fail naming the key."""

from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.errors import ConfigCompositionException
from omegaconf.errors import ConfigKeyError, ValidationError

import runway_rl.training.schema  # noqa: F401  (registers the typed schema)
from runway_rl.d4pg.networks import LOGITS_KEY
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


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_experiment_builds_its_networks(name, tmp_path):
    """The training's own builder: actor and critic fit the experiment's observation."""
    from runway_rl.train import build_components

    cfg = _compose(f"+experiment={name}", "replay.capacity=1000", "logger.wandb.enabled=false")
    parts = build_components(cfg, tmp_path)
    td = RunwayInspectionEnv(parts.env_cfg, batch_size=3, seed=0).reset()
    out = parts.actor(td)
    action = out["agents", "action"]
    assert action.shape == (3, parts.env_cfg.n_agents, 2)
    assert torch.isfinite(action).all() and (action.abs() <= parts.env_cfg.accel_max).all()
    loss = parts.learner.loss
    with loss.critic_network_params.to_module(loss.critic_network):
        logits = loss.critic_network(out)[LOGITS_KEY]
    assert logits.shape == (3, parts.env_cfg.n_agents, cfg.algo.n_atoms)


# grid (larger area), swarm (obs grows with Q), shape (mask), delay + history, off-area penalty
SMOKE = ["grid9x", "swarm5", "shape_l", "delay", "outdoor2qep"]


@pytest.mark.parametrize("name", SMOKE)
def test_one_update_smoke_run(name, tmp_path):
    from runway_rl.train import train
    from runway_rl.training.resume import prepare_run

    cfg = _compose(
        f"+experiment={name}", "collector.workers=1", "collector.envs_per_worker=4",
        "collector.frames_per_batch=16", "replay.warmup=16", "replay.capacity=1000",
        "algo.batch_size=8", "algo.hidden=[16,16]", "algo.n_atoms=11", "trainer.max_updates=1",
        "trainer.updates_per_frame=1.0", "trainer.checkpoint_every=1", "eval.every_updates=1",
        "eval.n_worlds=2", "eval.final_n_worlds=2", "logger.wandb.enabled=false",
        "trainer.progress=false", "env.max_steps=8")
    cfg, run, _ = prepare_run(cfg, run_dir=tmp_path / "run")
    out = train(cfg, run)
    assert out["counters"]["updates"] == 1
    assert (run / "checkpoints" / "latest").is_dir() and (run / "eval.json").is_file()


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
    ("env.dt=0", "env.dt must be a finite number > 0"),
    ("env.tiles_long=0", "env.tiles_long must be an integer >= 1"),
    ("env.n_agents=0", "env.n_agents must be an integer >= 1"),
    ("env.shape=Z", "env.shape must be 'rect', 'C', 'L' or a boolean mask"),
    ("algo.activation=swish", "algo.activation must be one of ['elu', 'gelu'"),
    ("collector.threads_per_worker=0", "collector.threads_per_worker must be >= 1"),
    ("eval.failure=[3,20.0]", "eval.failure"),
    ("eval.failure=[0,20.0]", "eval.failure"),  # indoor1q has one quad: nothing can fail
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
