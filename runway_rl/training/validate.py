"""Value checks on a composed training config, run before anything starts.

Hydra's typed schema already rejects unknown keys and wrong types (``key=value``); a
``+key=value`` override adds its key past the schema, so ``validate_config`` rejects keys the
schema lacks first. Then values out of range. Every error is a ``ConfigError`` (a
ValueError) naming the key. Nothing here imports torch or TorchRL: the names to choose among
come from ``choices.py``, so a bad value is reported in ~1 s.
"""

from __future__ import annotations

import dataclasses
import typing

from omegaconf import DictConfig, OmegaConf

from runway_rl.d4pg.support import support_bounds as _support
from runway_rl.envs.config import RunwayConfig
from runway_rl.envs.failure_spec import parse_failure
from runway_rl.training.choices import (
    ACTIVATIONS,
    GUIDANCES,
    PLANNER_ORDERS,
    PLANNER_REPLAN,
    STORAGES,
)
from runway_rl.training.collector_settings import check_collector
from runway_rl.training.config_error import ConfigError  # also imported from here


def _need(cond: bool, key: str, what: str, value) -> None:
    if not cond:
        raise ConfigError(f"{key} {what} (got {value!r})")


def unknown_keys(node: DictConfig, schema: type, prefix: str = "") -> list[tuple[str, type]]:
    """(dotted key, the dataclass it is not a field of) for every key of ``node``, recursively,
    that the dataclass ``schema`` lacks."""
    hints = typing.get_type_hints(schema)
    names = {f.name for f in dataclasses.fields(schema)}
    out = []
    for key in node:
        if key not in names:
            out.append((f"{prefix}{key}", schema))
        elif dataclasses.is_dataclass(hints.get(key)) and isinstance(node[key], DictConfig):
            out += unknown_keys(node[key], hints[key], f"{prefix}{key}.")
    return out


def check_known_keys(cfg: DictConfig) -> None:
    """A key the training schema lacks (added by ``+key=value``) is a ConfigError naming it:
    the run would ignore it."""
    from runway_rl.training.schema import TrainConfig

    bad = unknown_keys(cfg, TrainConfig)
    if bad:
        key, parent = bad[0]
        known = ", ".join(f.name for f in dataclasses.fields(parent))
        raise ConfigError(f"{key}: unknown key (known: {known}); the training would ignore it "
                          "(a '+key=value' override adds a key, 'key=value' sets one)")


def env_config(cfg: DictConfig) -> RunwayConfig:
    """Build the RunwayConfig of ``cfg.env``; its own checks (the only ones on the env)
    name the field, reported as env.<field>."""
    try:
        return RunwayConfig(**OmegaConf.to_container(cfg.env, resolve=True))
    except (ValueError, TypeError) as err:
        msg = str(err)
        raise ConfigError(msg.replace("RunwayConfig.", "env.", 1) if msg.startswith(
            "RunwayConfig.") else f"env: {msg}") from None


def validate_config(cfg: DictConfig) -> RunwayConfig:
    """Check every section's keys and values; returns the env config."""
    check_known_keys(cfg)
    env = env_config(cfg)
    a, c, r, e, t = cfg.algo, cfg.collector, cfg.replay, cfg.eval, cfg.trainer
    _need(a.name == "d4pg", "algo.name", "must be 'd4pg'", a.name)
    _need(len(a.hidden) >= 2 and all(h >= 1 for h in a.hidden), "algo.hidden",
          "must list at least two positive layer sizes (the critic's)", list(a.hidden))
    _need(a.actor_hidden is None or (len(a.actor_hidden) >= 1
                                     and all(h >= 1 for h in a.actor_hidden)),
          "algo.actor_hidden", "must be null or a non-empty list of positive layer sizes",
          a.actor_hidden if a.actor_hidden is None else list(a.actor_hidden))
    _need(a.activation in ACTIVATIONS, "algo.activation",
          f"must be one of {sorted(ACTIVATIONS)}", a.activation)
    _need(a.n_atoms >= 2, "algo.n_atoms", "must be >= 2", a.n_atoms)
    _need(0.0 < a.gamma <= 1.0, "algo.gamma", "must lie in (0, 1]", a.gamma)
    _need(a.n_steps >= 1, "algo.n_steps", "must be >= 1", a.n_steps)
    for key in ("lr_actor", "lr_critic"):
        _need(a[key] > 0, f"algo.{key}", "must be > 0", a[key])
    _need(0.0 < a.target_eps <= 1.0, "algo.target_eps", "must lie in (0, 1]", a.target_eps)
    _need(a.batch_size >= 1, "algo.batch_size", "must be >= 1", a.batch_size)
    _need(a.noise_scale >= 0, "algo.noise_scale", "must be >= 0", a.noise_scale)
    _need(0.0 < a.noise_decay <= 1.0, "algo.noise_decay", "must lie in (0, 1]", a.noise_decay)
    _need(a.noise_episodes in ("per_world", "total"), "algo.noise_episodes",
          "must be 'per_world' or 'total'", a.noise_episodes)
    support_bounds(cfg, env)  # raises a ConfigError naming algo.v_* for an empty support

    try:
        check_collector(c.backend, c.workers, c.envs_per_worker, c.frames_per_batch,
                        c.threads_per_worker)
    except ValueError as err:
        raise ConfigError(str(err)) from None

    _need(r.capacity >= a.batch_size, "replay.capacity", f"must be >= algo.batch_size "
          f"({a.batch_size})", r.capacity)
    _need(r.alpha >= 0, "replay.alpha", "must be >= 0", r.alpha)
    for key in ("beta_start", "beta_end"):
        _need(0.0 <= r[key] <= 1.0, f"replay.{key}", "must lie in [0, 1]", r[key])
    _need(r.eps > 0, "replay.eps", "must be > 0", r.eps)
    _need(r.storage in STORAGES, "replay.storage", f"must be one of {STORAGES}", r.storage)
    _need(r.warmup >= a.batch_size, "replay.warmup", f"must be >= algo.batch_size "
          f"({a.batch_size})", r.warmup)

    _need(a.lr_schedule in ("constant", "linear", "cosine"), "algo.lr_schedule",
          "must be constant, linear or cosine", a.lr_schedule)
    _need(0.0 < a.lr_final <= 1.0, "algo.lr_final", "must lie in (0, 1]", a.lr_final)
    _need(a.lr_decay_updates is None or a.lr_decay_updates >= 1, "algo.lr_decay_updates",
          "must be null or >= 1", a.lr_decay_updates)
    _need(a.actor_warmup >= 0, "algo.actor_warmup", "must be >= 0", a.actor_warmup)
    _need(cfg.demos.guidance is not None or cfg.demos.dagger_rounds == 0,
          "demos.dagger_rounds", "needs a demonstrator (demos=planner or demos=greedy)",
          cfg.demos.dagger_rounds)
    _need(a.target_noise >= 0, "algo.target_noise", "must be >= 0", a.target_noise)
    _need(a.target_noise_clip >= 0, "algo.target_noise_clip", "must be >= 0",
          a.target_noise_clip)
    validate_demos(cfg)

    _need(e.every_updates >= 1, "eval.every_updates", "must be >= 1", e.every_updates)
    _need(e.n_worlds >= 1 and e.final_n_worlds >= 1, "eval.n_worlds",
          "and eval.final_n_worlds must be >= 1", (e.n_worlds, e.final_n_worlds))
    _need(e.dynamics in ("kinematics", "dynamics"), "eval.dynamics",
          "must be 'kinematics' or 'dynamics'", e.dynamics)
    _need(e.select in ("best", "final"), "eval.select", "must be 'best' or 'final'", e.select)
    eval_failure(cfg, env)  # validates eval.failure

    _need(t.max_updates >= 1, "trainer.max_updates", "must be >= 1", t.max_updates)
    _need(t.updates_per_frame > 0, "trainer.updates_per_frame", "must be > 0",
          t.updates_per_frame)
    _need(t.checkpoint_every >= 1, "trainer.checkpoint_every", "must be >= 1",
          t.checkpoint_every)
    _need(t.learner_threads >= 1, "trainer.learner_threads", "must be >= 1", t.learner_threads)
    _need(isinstance(cfg.device, str) and (cfg.device in ("auto", "cpu")
                                           or cfg.device.startswith("cuda")),
          "device", "must be auto, cpu, cuda or cuda:N", cfg.device)
    return env


def validate_demos(cfg: DictConfig) -> None:
    """Checks of the ``demos`` group (only when a demonstrator is set)."""
    d = cfg.demos
    if d.guidance is None:
        return
    _need(d.guidance in GUIDANCES, "demos.guidance", f"must be null or one of "
          f"{sorted(GUIDANCES)}", d.guidance)
    _need(d.replan in PLANNER_REPLAN, "demos.replan", f"must be one of {list(PLANNER_REPLAN)}",
          d.replan)
    _need(0.0 <= d.margin < 0.5, "demos.margin", "must lie in [0, 0.5)", d.margin)
    _need(d.orders in PLANNER_ORDERS, "demos.orders", f"must be one of {list(PLANNER_ORDERS)}",
          d.orders)
    _need(d.axis_hold >= 0, "demos.axis_hold", "must be >= 0 (s)", d.axis_hold)
    _need(d.failure_prob is None or 0.0 <= d.failure_prob <= 1.0, "demos.failure_prob",
          "must be null (as in training) or lie in [0, 1]", d.failure_prob)
    _need(d.failure_window is None or d.failure_window > 0, "demos.failure_window",
          "must be null (as in training) or > 0 (s)", d.failure_window)
    _need(d.worlds >= 1, "demos.worlds", "must be >= 1", d.worlds)
    _need(d.steps >= 1, "demos.steps", "must be >= 1", d.steps)
    _need(d.noise >= 0, "demos.noise", "must be >= 0", d.noise)
    for key in ("share", "share_final"):
        v = d[key]
        _need(v is None or 0.0 <= v <= 1.0, f"demos.{key}", "must lie in [0, 1]", v)
    for key in ("bc_weight", "bc_weight_final"):
        _need(d[key] is None or d[key] >= 0, f"demos.{key}", "must be >= 0", d[key])
    for key in ("share_anneal_updates", "bc_anneal_updates", "pretrain_updates",
                "dagger_rounds", "dagger_threads", "improve_rounds"):
        _need(d[key] >= 0, f"demos.{key}", "must be >= 0", d[key])
    for key in ("dagger_worlds", "dagger_fit_steps", "dagger_batch", "improve_worlds",
                "improve_fit_steps"):
        _need(d[key] >= 1, f"demos.{key}", "must be >= 1", d[key])
    _need(d.dagger_lr > 0, "demos.dagger_lr", "must be > 0", d.dagger_lr)
    _need(d.improve_lr > 0, "demos.improve_lr", "must be > 0", d.improve_lr)
    _need(d.improve_rounds == 0 or d.dagger_rounds >= 1, "demos.improve_rounds",
          "needs DAgger first (demos.dagger_rounds >= 1: the lookahead improves an actor that "
          "flies the task)", d.improve_rounds)
    _need(d.dagger_gain_weight >= 0, "demos.dagger_gain_weight", "must be >= 0",
          d.dagger_gain_weight)
    _need(0 <= d.dagger_repeat_prob < 1, "demos.dagger_repeat_prob", "must lie in [0, 1)",
          d.dagger_repeat_prob)
    _need(0 <= d.dagger_warm_rounds <= d.dagger_rounds, "demos.dagger_warm_rounds",
          f"must lie in [0, demos.dagger_rounds = {d.dagger_rounds}]", d.dagger_warm_rounds)
    _need(d.dagger_bf16 in ("auto", "on", "off"), "demos.dagger_bf16",
          "must be auto, on or off", d.dagger_bf16)


def support_bounds(cfg: DictConfig, env: RunwayConfig) -> tuple[float, float]:
    """Critic support [v_min, v_max] of ``cfg.algo`` (d4pg.support_bounds: default
    [−v_margin, number of tiles]); a bad value is a ConfigError naming algo.v_*."""
    a = cfg.algo
    try:
        return _support(env.n_tiles, float(a.v_margin),
                      None if a.v_min is None else float(a.v_min),
                      None if a.v_max is None else float(a.v_max))
    except ValueError as err:
        key = "algo.v_margin" if "v_margin" in str(err) else "algo.v_max"
        raise ConfigError(f"{key}: {err}") from None


def eval_failure(cfg: DictConfig, env: RunwayConfig):
    """The evaluation's failure setting: None, "random", or (agent, time_s).

    ``eval.failure`` is "train" (failures as in training) or a spec for
    ``envs.worlds.parse_failure``; a bad one is a ConfigError naming eval.failure.
    """
    f = cfg.eval.failure
    if f == "train":
        return "random" if env.failure_prob > 0 and env.n_agents > 1 else None
    try:
        return parse_failure(OmegaConf.to_container(f) if OmegaConf.is_config(f) else f, env)
    except (ValueError, TypeError) as err:
        raise ConfigError(f"eval.failure must be null, 'train', 'random' or [agent in "
                          f"0..{env.n_agents - 1}, time_s >= 0] with n_agents >= 2: {err}"
                          ) from None
