"""The classical baselines' numbers beside a result, for the figures and tables.

A result trained since issue 13 carries them in its eval.json (``"baselines"``:
{guidance: {mode key: statistics}}, written by ``training.loop.baseline_evaluation``). For an
older one, or a task with no result, they are computed here with that same function on
the same worlds and modes (the result's ``config.yaml``, else the experiment's config) and
cached as JSON under ``cache`` — never written into ``results/``. A cache entry is keyed by
the guidance, the mode, the task (every env field), ``eval.seed`` and
``eval.final_n_worlds``; delete the cache directory after changing a baseline's code.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from runway_rl.envs import RunwayConfig
from runway_rl.reporting.records import jsonable, read_json, write_json
from runway_rl.reporting.studies import result_runs

DEFAULT_CACHE = Path("outputs/reporting_cache")


def run_setup(run: Path) -> tuple[RunwayConfig, DictConfig]:
    """(task, config) a run was trained and finally evaluated with (its config.yaml)."""
    cfg = OmegaConf.load(Path(run) / "config.yaml")
    return RunwayConfig(**OmegaConf.to_container(cfg.env, resolve=True)), cfg


def experiment_setup(name: str, overrides=()) -> tuple[RunwayConfig, DictConfig]:
    """(task, config) of ``conf/experiment/NAME.yaml`` with Hydra ``overrides``."""
    from runway_rl.experiments import load_experiment

    cfg = load_experiment(name, list(overrides))
    return RunwayConfig(**OmegaConf.to_container(cfg.env, resolve=True)), cfg


def cache_key(guidance: str, mode: str, env_cfg: RunwayConfig, cfg: DictConfig) -> dict:
    return {"guidance": guidance, "mode": mode, "env": env_cfg.to_dict(),
            "seed": int(cfg.eval.seed), "n_worlds": int(cfg.eval.final_n_worlds)}


def evaluate_cached(guidance: str, mode: str, env_cfg: RunwayConfig, cfg: DictConfig,
                    cache: Path | None) -> dict:
    """Statistics of ``guidance`` in mode key ``mode`` (``training.loop.final_cases``), or
    {"error": "..."}; read from / written to ``cache`` (None: not cached)."""
    from runway_rl.training.loop import baseline_evaluation

    key = cache_key(guidance, mode, env_cfg, cfg)
    digest = hashlib.sha1(json.dumps(jsonable(key), sort_keys=True).encode()).hexdigest()[:16]
    path = Path(cache) / f"{guidance}-{mode}-{digest}.json" if cache is not None else None
    if path is not None and path.is_file():
        entry = read_json(path)
        if entry.get("key") == jsonable(key):
            return entry["value"]
    got = baseline_evaluation(env_cfg, cfg, (guidance,), modes=[mode])[guidance]
    value = got if "error" in got else got[mode]
    if path is not None:
        write_json(path, {"key": key, "value": value})
    return value


def fill(have: dict, env_cfg: RunwayConfig, cfg: DictConfig, guidances, modes,
         cache: Path | None) -> dict:
    """{guidance: {mode key: statistics}} (or {"error": ...}) for ``guidances`` in
    ``modes`` (None: every final-evaluation mode; modes the task has not are left out),
    taken from ``have`` (an eval.json's "baselines") where there, else computed."""
    from runway_rl.training.loop import final_cases

    keys = [k for k in final_cases(env_cfg) if modes is None or k in modes]
    out = {}
    for g in guidances:
        got = have.get(g) or {}
        if "error" in got:
            out[g] = got
            continue
        out[g] = {}
        for k in keys:
            s = got[k] if k in got else evaluate_cached(g, k, env_cfg, cfg, cache)
            if "error" in s:
                out[g] = s
                break
            out[g][k] = s
    return out


@dataclass
class Baselines:
    """Where baseline numbers come from: ``cache`` for computed ones, ``overrides`` of the
    experiment's config when a task has no result (tests: fewer worlds, fewer steps)."""

    cache: Path | None = DEFAULT_CACHE
    overrides: tuple[str, ...] = ()

    def of_run(self, run: Path, guidances, modes=None) -> dict:
        """Beside the result in run dir ``run``: on its worlds, in its final evaluation's
        modes (those of ``modes`` only, when given)."""
        ev = read_json(Path(run) / "eval.json")
        have, ours = ev.get("baselines") or {}, list(ev.get("results") or {})
        keys = ours if modes is None else [k for k in modes if k in ours]
        got = {g: have.get(g) or {} for g in guidances}
        if all("error" in got[g] or all(k in got[g] for k in keys) for g in guidances):
            return {g: got[g] if "error" in got[g] else {k: got[g][k] for k in keys}
                    for g in guidances}
        env_cfg, cfg = run_setup(run)
        return fill(have, env_cfg, cfg, guidances, keys, self.cache)

    def of_experiment(self, name: str, guidances, modes=None) -> dict:
        """On the worlds of ``conf/experiment/NAME.yaml`` (no trained result needed)."""
        env_cfg, cfg = experiment_setup(name, self.overrides)
        return fill({}, env_cfg, cfg, guidances, modes, self.cache)

    def of(self, results: Path, name: str, guidances, modes=None) -> dict:
        """Beside ``results/NAME`` (its first run) if it exists, else of the experiment."""
        runs = result_runs(results, name)
        if runs:
            return self.of_run(runs[0], guidances, modes)
        return self.of_experiment(name, guidances, modes)

    def task(self, results: Path, name: str) -> RunwayConfig:
        """The task of ``results/NAME`` (its config.yaml), else of the experiment."""
        runs = result_runs(results, name)
        if runs and (runs[0] / "config.yaml").is_file():
            return run_setup(runs[0])[0]
        return experiment_setup(name, self.overrides)[0]


def stat(baselines: dict, guidance: str, mode: str, key: str):
    """One number of ``fill``'s output, None where absent or the guidance failed."""
    return ((baselines.get(guidance) or {}).get(mode) or {}).get(key)


__all__ = ["DEFAULT_CACHE", "Baselines", "evaluate_cached", "experiment_setup", "fill",
           "run_setup", "stat"]
