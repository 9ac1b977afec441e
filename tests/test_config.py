"""Every experiment composes, validates and trains; bad overrides fail naming the key;
``load_experiment`` is where every other part of the project gets its tasks."""

import pytest
import torch
from conftest import compose as _compose

from runway_rl.envs import RunwayInspectionEnv, preset
from runway_rl.experiments import experiment_env, experiment_names, load_experiment
from runway_rl.training.validate import ConfigError, support_bounds, validate_config

EXPERIMENTS = experiment_names()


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
def test_experiment_trains_evaluates_and_checkpoints(name, tmp_path):
    """The training's own builder on each experiment's task (its networks at full size):
    n-step transitions of a rollout fill the replay, one learner step, a short
    evaluation, a checkpoint that a resume reads back."""
    from runway_rl.training.build import build_run
    from runway_rl.training.loop import run_evaluation

    cfg = _compose(f"+experiment={name}", "replay.capacity=1000", "algo.batch_size=8",
                   "logger.wandb.enabled=false", "env.max_steps=8",
                   "demos.worlds=3", "demos.steps=8")  # 3 demonstration flights of 8 steps
    run = build_run(cfg, tmp_path)
    q, accel_max = run.env_cfg.n_agents, run.env_cfg.accel_max
    with torch.no_grad():  # as in the collectors
        rollout = RunwayInspectionEnv(run.env_cfg, batch_size=3, seed=0).rollout(
            8, run.explore, break_when_any_done=False)
    action = rollout["agents", "action"]
    assert action.shape == (3, 8, q, 2) and (action.abs() <= accel_max).all()
    run.replay.extend(run.builder(rollout))
    metrics = run.learner.step(run.replay)
    assert all(torch.isfinite(v).all() for v in metrics.values()), metrics
    stats = run_evaluation(run.actor, run.env_cfg, cfg, 2, "dynamics")
    assert stats["n_worlds"] == 2 and 0.0 <= stats["success_rate"] <= 1.0
    run.counters["updates"] = 1
    run.checkpoint()
    again = build_run(cfg, tmp_path, resume=True)
    assert again.counters["updates"] == 1 and len(again.replay) == len(run.replay) > 0


def test_load_experiment_is_the_train_cli_config():
    cfg = load_experiment("grid9x")
    assert cfg == _compose("+experiment=grid9x")
    env = experiment_env("grid9x", n_agents=3)
    assert env == validate_config(cfg).replace(n_agents=3)
    assert preset("grid9x") == experiment_env("grid9x")  # an experiment's env by name
    assert preset("outdoor") == validate_config(_compose("env=outdoor"))  # conf/env
    with pytest.raises(ValueError, match=r"experiment=outdoor7q: unknown \(known: delay, "):
        load_experiment("outdoor7q")


def test_presets_follow_the_paper():
    cfg = _compose("+experiment=grid9x")
    env_cfg = validate_config(cfg)
    assert (env_cfg.length, env_cfg.width, env_cfg.accel_max, env_cfg.vel_max) == (
        124.0, 12.5, 2.5, 5.0)
    assert (env_cfg.tiles_long, env_cfg.tiles_wide, env_cfg.max_steps) == (24, 12, 1500)
    assert support_bounds(cfg, env_cfg) == (0.0, 288.0)
    swarm = validate_config(_compose("+experiment=swarm3"))
    assert swarm.n_agents == 3 and swarm.proximity_c2 == 2.15
    assert validate_config(_compose("+experiment=swarm8")).proximity_c2 == 1.08
    indoor = validate_config(_compose())
    assert (indoor.length, indoor.accel_max, indoor.vel_max, indoor.max_steps) == (
        4.0, 2.0, 4.0, 300)


# unknown keys, options and wrong types at composition: tests/test_cli.py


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
    ("demos.margin=0.5", "demos.margin must lie in [0, 0.5)"),
    ("demos.replan=always", "demos.replan must be one of ['event', 'step']"),
    ("demos.orders=random", "demos.orders must be one of ['all', 'position']"),
    ("demos.axis_hold=-1", "demos.axis_hold must be >= 0"),
    ("demos.failure_prob=1.5", "demos.failure_prob must be null (as in training) or lie in"),
    ("demos.failure_window=0", "demos.failure_window must be null (as in training) or > 0"),
    ("demos.dagger_threads=-1", "demos.dagger_threads must be >= 0"),
    ("+trainer.max_update=5", "trainer.max_update: unknown key (known: max_updates,"),  # '+' adds
    ("+sweepx=1", "sweepx: unknown key (known: env, algo,"),
    ("+env.foo=1", "env.foo: unknown key (known: length,"),
])
def test_bad_values_fail_naming_the_key(override, key):
    cfg = _compose(override)
    with pytest.raises(ConfigError) as err:
        validate_config(cfg)
    assert str(err.value).startswith(key)


def test_others_history_needs_the_own_history():
    with pytest.raises(ConfigError) as err:
        validate_config(_compose("env.others_history=true", "env.action_history=false"))
    assert str(err.value).startswith("env.others_history needs action_history=true")


def test_algo_d4pg_is_the_paper_and_the_others_change_what_results_measured():
    """algo=d4pg: Appendix A as printed; d4pg_fast differs in exactly the critic lr and
    the noise schedule; the default d4pg_finetune adds the critic's LayerNorm, the
    critic-only warm-up, a 10x smaller actor lr and a 512-512-512 actor (RESULTS.md)."""
    paper, fast = _compose("algo=d4pg").algo, _compose("algo=d4pg_fast").algo
    tune = _compose().algo
    assert (paper.lr_actor, paper.lr_critic, paper.batch_size, paper.n_steps) == (
        1e-4, 1e-4, 256, 5)
    assert (paper.noise_decay, paper.noise_episodes, paper.target_eps) == (
        0.99998, "per_world", 0.001)
    assert {k for k in paper if paper[k] != fast[k]} == {"lr_critic", "noise_decay",
                                                          "noise_episodes"}
    assert (fast.lr_critic, fast.noise_decay, fast.noise_episodes) == (3e-4, 0.9997, "total")
    assert {k for k in fast if fast[k] != tune[k]} == {"critic_layer_norm", "actor_warmup",
                                                        "lr_actor", "actor_hidden"}
    assert (tune.lr_actor, tune.actor_warmup, list(tune.actor_hidden)) == (
        1e-5, 5000, [512, 512, 512])
    demos = _compose().demos
    assert (demos.guidance, demos.replan, demos.dagger_rounds) == ("planner", "step", 12)
    # the DAgger teacher's turn margin: 0.3 by default, 0.2 for outdoor 1Q, the planner's
    # own 0.1 for replay demonstrations; the 2-quad tasks' teachers keep the quads' order
    assert demos.margin == 0.3 and _compose("demos=planner").demos.margin == 0.1
    two = ("outdoor2q", "outdoor2qf", "indoor2q")
    assert [_compose(f"+experiment={e}").demos.margin for e in ("outdoor1q", *two)] == [
        0.2, 0.3, 0.3, 0.3]
    assert demos.orders == "all"
    assert {_compose(f"+experiment={e}").demos.orders for e in two} == {"position"}

def test_dagger_uses_the_cores_of_the_waiting_workers():
    from runway_rl.training.build import dagger_threads

    # 0: the learner's threads + every local worker's (they wait while DAgger runs)
    assert dagger_threads(_compose("collector.workers=3", "collector.threads_per_worker=2",
                                   "trainer.learner_threads=1")) == 7
    assert dagger_threads(_compose("collector.workers=1")) == 2
    # Ray workers compute elsewhere; an explicit count is taken as given
    assert dagger_threads(_compose("collector.workers=3", "collector.backend=ray")) == 1
    assert dagger_threads(_compose("collector.workers=3", "demos.dagger_threads=1")) == 1


def test_the_config_checks_choices_are_the_owning_modules():
    """``training/choices.py`` lists, without importing them, the names that the modules
    define: activations, replay storages, guidances, the planner's modes and orders."""
    from runway_rl.d4pg.networks import ACTIVATIONS
    from runway_rl.d4pg.replay import STORAGES
    from runway_rl.guidance import GUIDANCES, CoveragePlanner
    from runway_rl.guidance.partition import ORDERS
    from runway_rl.training import choices

    assert set(choices.ACTIVATIONS) == set(ACTIVATIONS)
    assert tuple(choices.STORAGES) == tuple(STORAGES)
    assert set(choices.GUIDANCES) == set(GUIDANCES)
    assert tuple(choices.PLANNER_REPLAN) == tuple(CoveragePlanner.REPLAN)
    assert tuple(choices.PLANNER_ORDERS) == tuple(ORDERS)
