"""The tasks of this project, read from its Hydra config (``conf/``): the one copy of their numbers.

``load_experiment(name)`` is the config ``python -m runway_rl.train +experiment=NAME``
trains with (``conf/config.yaml`` + ``conf/experiment/NAME.yaml``); ``experiment_env``
is its validated ``RunwayConfig``; ``env_preset`` the env-level defaults of
``conf/env/NAME.yaml`` (``runway_rl.envs.preset``). Everything that needs a task —
figures, animation, benchmarks, tests — goes through these.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from runway_rl.envs.config import RunwayConfig

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"  # the repository's conf/


def experiment_names() -> list[str]:
    """Names of ``conf/experiment/*.yaml``."""
    return sorted(p.stem for p in (CONF_DIR / "experiment").glob("*.yaml"))


def env_names() -> list[str]:
    """Names of ``conf/env/*.yaml`` (env-level defaults: indoor, outdoor)."""
    return sorted(p.stem for p in (CONF_DIR / "env").glob("*.yaml"))


def compose_config(overrides: Sequence[str] = (), config_name: str = "config") -> DictConfig:
    """``conf/<config_name>.yaml`` composed with Hydra ``overrides`` (schema-checked).

    Works inside a running Hydra app too: its global state is put back afterwards.
    """
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    import runway_rl.training.schema  # registers base_train
    if config_name == "evaluate":
        import runway_rl.evaluation.cli_config  # noqa: F401  (registers base_evaluate)

    outer = GlobalHydra.instance().hydra if GlobalHydra.instance().is_initialized() else None
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
            return compose(config_name=config_name, overrides=list(overrides))
    finally:
        if outer is not None:
            GlobalHydra.instance().clear()
            GlobalHydra.instance().initialize(outer)


def load_experiment(name: str, overrides: Sequence[str] = ()) -> DictConfig:
    """The training config of ``conf/experiment/NAME.yaml`` (plus ``overrides``)."""
    known = experiment_names()
    if name not in known:
        raise ValueError(f"experiment={name}: unknown (known: {', '.join(known)})")
    return compose_config([f"+experiment={name}", *overrides])


@functools.cache
def _env_dict(kind: str, name: str) -> dict[str, Any]:
    cfg = load_experiment(name) if kind == "experiment" else compose_config([f"env={name}"])
    return OmegaConf.to_container(cfg.env, resolve=True)


def experiment_env(name: str, **changes: Any) -> RunwayConfig:
    """The task (``env`` section) of experiment ``name``, with field ``changes``."""
    if name not in experiment_names():
        load_experiment(name)  # raises, listing the known experiments
    return RunwayConfig(**{**_env_dict("experiment", name), **changes})


def env_preset(name: str, **changes: Any) -> RunwayConfig:
    """Env-level defaults of ``conf/env/NAME.yaml`` with field ``changes``; an experiment
    name gives that experiment's env (``experiment_env``)."""
    if name in env_names():
        return RunwayConfig(**{**_env_dict("env", name), **changes})
    if name in experiment_names():
        return experiment_env(name, **changes)
    raise ValueError(f"unknown preset {name!r}; known presets: {env_names()} "
                     f"(conf/env) and the experiments {experiment_names()}")


__all__ = ["CONF_DIR", "compose_config", "env_names", "env_preset", "experiment_env",
           "experiment_names", "load_experiment"]
