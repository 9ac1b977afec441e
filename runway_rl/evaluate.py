"""Evaluate a trained policy or a baseline on the seeded evaluation worlds.

    python -m runway_rl.evaluate +experiment=outdoor1q guidance=zigzag
    python -m runway_rl.evaluate +experiment=outdoor2q guidance=planner failure=[0,20.0]
    python -m runway_rl.evaluate run=results/outdoor1q

Runs ``evaluation.evaluate`` once per mode in ``modes`` (kinematics, dynamics) on
``n_worlds`` worlds seeded by ``eval.seed`` — the worlds of the training's final
evaluation — and writes ``eval.json`` (every statistic, per mode, under "results") and
``eval.md`` (a Table-1-style table) into Hydra's output directory
(``outputs/eval/NAME/GUIDANCE/DATE_TIME``), or into ``out=DIR``. A run's own files are
never modified unless ``out=`` names its directory: for a trained policy, eval.json
starts from a copy of the run's (or of ``out``'s) and the new results are merged in.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from runway_rl.cli import task_name
from runway_rl.envs import RunwayConfig
from runway_rl.envs.config import DYNAMICS
from runway_rl.evaluation.cli_config import GUIDANCE_CHOICES
from runway_rl.reporting.paper import paper_row, paper_times
from runway_rl.reporting.records import read_json, write_json
from runway_rl.reporting.tables import EVAL_COLUMNS, eval_row, markdown_table
from runway_rl.training.config_error import ConfigError

log = logging.getLogger("runway_rl.evaluate")


def load_guidance(cfg: DictConfig):
    """(guidance module, env config) for ``cfg.guidance``."""
    name = _guidance_name(cfg)
    src = cfg.checkpoint or cfg.run
    if name == "learned" or (name == "rollout" and src is not None):
        from runway_rl.training.artifacts import load_policy

        try:
            policy, env_cfg = load_policy(src)
        except FileNotFoundError as err:
            key = "checkpoint" if cfg.checkpoint else "run"
            raise ConfigError(f"{key}={src}: {err}") from None
        if name == "learned":
            return policy, env_cfg
        from runway_rl.guidance.rollout import RolloutPlanner

        return RolloutPlanner(env_cfg, policy=policy), env_cfg  # lookahead over the policy
    from runway_rl.guidance import make_guidance
    from runway_rl.training.validate import env_config

    env_cfg = env_config(cfg)
    return make_guidance(name, env_cfg), env_cfg


def mode_key(mode: str, failure) -> str:
    """Results key: "dynamics", "kinematics_failure_20s", "dynamics_failure_random",
    "dynamics_failure_any60s"."""
    if failure is None:
        return mode
    if failure == "random":
        return f"{mode}_failure_random"
    if failure[0] == "any":
        return f"{mode}_failure_any{failure[1]:g}s"
    return f"{mode}_failure_{failure[1]:g}s" + (f"_quad{failure[0]}" if failure[0] else "")


def case_name(cfg: DictConfig) -> str:
    """The experiment's name: a trained run's own (its config.yaml), else ``cfg.name``."""
    return task_name(cfg.name, cfg.run, cfg.checkpoint, cfg.guidance)


def _guidance_name(cfg: DictConfig) -> str:
    """``cfg.guidance``, checked: a known name, and a policy to load for ``learned``."""
    name = cfg.guidance
    if name not in GUIDANCE_CHOICES:
        raise ConfigError(f"guidance must be one of {list(GUIDANCE_CHOICES)}, got {name!r}")
    if name == "learned" and (cfg.checkpoint or cfg.run) is None:
        raise ConfigError("guidance=learned needs run=<run directory> or "
                          "checkpoint=<policy file or checkpoint>")
    return name


def run(cfg: DictConfig, out_dir: Path | None = None) -> dict:
    """Evaluate as configured; writes eval.json and eval.md into ``cfg.out`` or, when it
    is unset, ``out_dir`` (the CLI passes Hydra's output dir); returns the JSON document.
    torch and TorchRL load after the checks that need neither (a bad key, guidance or mode
    is reported in ~1 s)."""
    out = Path(cfg.out) if cfg.out else out_dir
    if out is None:
        raise ConfigError("out=<directory> is needed outside the CLI (where Hydra's output "
                         "directory is the default)")
    _guidance_name(cfg)
    modes = list(cfg.modes)
    if not modes:
        raise ConfigError("modes must list at least one of kinematics, dynamics")
    bad = [m for m in modes if m not in DYNAMICS]
    if bad:
        raise ConfigError(f"modes must be a list of {list(DYNAMICS)}, got {modes}")
    from runway_rl.evaluation.harness import evaluate
    from runway_rl.evaluation.initial_conditions import parse_failure

    guidance, env_cfg = load_guidance(cfg)
    name = case_name(cfg)
    if not isinstance(env_cfg, RunwayConfig):
        raise TypeError(f"expected a RunwayConfig, got {type(env_cfg).__name__}")
    raw = cfg.failure
    try:
        failure = parse_failure(OmegaConf.to_container(raw) if OmegaConf.is_config(raw)
                                else raw, env_cfg)
    except ValueError as err:
        raise ConfigError(f"failure={raw}: {err}") from None
    from runway_rl.training.devices import resolve_device

    device = resolve_device(cfg.device)
    results = {}
    for mode in modes:
        stats = evaluate(env_cfg, guidance, n_worlds=cfg.n_worlds, seed=cfg.eval.seed,
                         dynamics=mode, failure=failure, device=device)
        results[mode_key(mode, failure)] = stats
        log.info("%s %s: %s", cfg.guidance, mode, json.dumps(stats))
    doc = _base_document(cfg, out)
    doc.setdefault("results", {}).update(results)
    doc.update(name=name, guidance=cfg.guidance, n_worlds=cfg.n_worlds, seed=cfg.eval.seed,
               env=env_cfg.to_dict())
    if cfg.guidance == "rollout" and (cfg.checkpoint or cfg.run):
        doc["rollout_base"] = str(cfg.checkpoint or cfg.run)  # lookahead over this policy
    doc_path = write_json(out / "eval.json", doc)
    paper = paper_times(paper_row(name, cfg.guidance, failure=failure is not None))
    table = markdown_table(EVAL_COLUMNS, [eval_row(name, cfg.guidance, s, paper)
                                          for s in results.values()])
    (out / "eval.md").write_text(table)
    print(table, end="")
    print(f"wrote {doc_path} and {out / 'eval.md'}")
    return doc


def _base_document(cfg: DictConfig, out: Path) -> dict:
    """What a trained policy's eval.json starts from: ``out``'s own eval.json, else a copy
    of its run's (read only); {} for a baseline."""
    if cfg.guidance != "learned":
        return {}
    for src in (out, Path(cfg.run) if cfg.run else None):
        if src is not None and (src / "eval.json").is_file():
            return read_json(src / "eval.json")
    return {}


@hydra.main(config_path="../conf", config_name="evaluate", version_base=None)
def main(cfg: DictConfig) -> None:
    from hydra.core.hydra_config import HydraConfig

    run(cfg, Path(HydraConfig.get().runtime.output_dir))


if __name__ == "__main__":
    from runway_rl.cli import run_hydra

    run_hydra(main)  # a configuration error: one line on stderr, exit status 2
