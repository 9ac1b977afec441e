"""Fly several trained policies of one task as one policy, and evaluate it.

    python -m runway_rl.ensemble "runs=[results/indoor1q_improved12x128,results/indoor1q_improved12x128_seed1,...]" \\
        out=results/indoor1q_median5

Evaluates the ensemble as training evaluates its exported policy: the members'
``eval.seed`` worlds (``eval.final_n_worlds`` of them), the same modes, with the classical
baselines on the same worlds (``baselines=false`` skips them). Then it writes
``out/ensemble.json`` (the member run directories, relative to ``out``, and ``combine:
median``), ``out/eval.json`` and ``out/eval.md``: an interrupted run writes nothing. ``out``
must not exist yet or be empty: nothing is overwritten. The config is checked before torch
loads. ``run=out`` then works wherever a run directory does (evaluate, export, guide).
The members must fly one task and share their evaluation worlds (both checked, naming the
member that differs).
"""

from __future__ import annotations

import logging
from pathlib import Path

import hydra
from omegaconf import DictConfig

import runway_rl.runtime.cli_config  # noqa: F401 - registers the config schemas
from runway_rl.training.config_error import ConfigError
from runway_rl.training.ensemble_file import check_combine, run_config

log = logging.getLogger("runway_rl.ensemble")
EVAL_KEYS = ("seed", "final_n_worlds", "dynamics", "failure")  # what the members must share


def check(cfg: DictConfig) -> tuple[list[Path], Path]:
    """(member dirs, out dir) of a valid config; a ConfigError naming the key otherwise."""
    runs = [Path(r) for r in cfg.runs]
    if not runs:
        raise ConfigError("runs must list the member run directories, e.g. "
                          "\"runs=[results/a,results/b,results/c]\"")
    missing = [str(r) for r in runs if not r.is_dir()]
    if missing:
        raise ConfigError(f"runs: no such run directory: {', '.join(missing)}")
    if len({r.resolve() for r in runs}) != len(runs):
        raise ConfigError(f"runs lists a directory twice: {[str(r) for r in runs]}")
    if not cfg.out:
        raise ConfigError("out=<directory> is required: where the ensemble is written")
    out = Path(cfg.out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ConfigError(f"out={out} already exists and is not an empty directory "
                          "(nothing is overwritten; choose another out=)")
    if cfg.threads < 1:
        raise ConfigError(f"threads must be >= 1 (got {cfg.threads})")
    try:
        check_combine(cfg.combine)
    except ValueError as err:
        raise ConfigError(str(err)) from None
    return runs, out


def shared_eval(runs: list[Path]):
    """The first member's training config, after checking every member evaluates on the
    same worlds (``EVAL_KEYS`` of ``eval``)."""
    configs = []
    for r in runs:
        if not (r / "config.yaml").is_file():
            raise ConfigError(f"runs: {r} has no config.yaml (not a trained run directory)")
        configs.append(run_config(r))
    first = configs[0]
    for r, c in zip(runs[1:], configs[1:], strict=True):
        for k in EVAL_KEYS:
            if c.eval.get(k) != first.eval.get(k):
                raise ConfigError(f"runs: {r} evaluates on other worlds than {runs[0]} "
                                  f"(eval.{k}: {c.eval.get(k)} against {first.eval.get(k)})")
    return first


def run(cfg: DictConfig) -> dict:
    """Write and evaluate the ensemble (see module docstring); returns its eval.json."""
    runs, out = check(cfg)
    train_cfg = shared_eval(runs)
    import torch

    from runway_rl.reporting.paper import paper_row, paper_times
    from runway_rl.reporting.tables import EVAL_COLUMNS, eval_row, markdown_table
    from runway_rl.training import artifacts
    from runway_rl.training.loop import baseline_evaluation, final_evaluation

    torch.set_num_threads(int(cfg.threads))
    try:
        actor, env_cfg = artifacts.ensemble_of(runs, out)
    except ValueError as err:
        raise ConfigError(f"runs: {err}") from None
    log.info("evaluating the median of %d members on %d worlds of seed %d", len(runs),
             train_cfg.eval.final_n_worlds, train_cfg.eval.seed)
    results = final_evaluation(actor, env_cfg, train_cfg)
    doc = {"name": str(train_cfg.name), "ensemble": {"combine": cfg.combine,
                                                     "members": [str(r) for r in runs]},
           "results": results, "seed": int(train_cfg.eval.seed),
           "n_worlds": int(train_cfg.eval.final_n_worlds)}
    if cfg.baselines:
        doc["baselines"] = baseline_evaluation(env_cfg, train_cfg)
    # written only now: an interrupted evaluation leaves out/ as it was
    path = artifacts.write_ensemble(out, runs, cfg.combine)
    artifacts.write_json(out / "eval.json", doc)
    paper = paper_times(paper_row(str(train_cfg.name), "learned"))
    table = markdown_table(EVAL_COLUMNS, [eval_row(doc["name"], f"median of {len(runs)}", s, paper)
                                          for s in results.values()])
    (out / "eval.md").write_text(table)
    print(table, end="")
    print(f"wrote {path}, {out / 'eval.json'} and {out / 'eval.md'}")
    return doc


@hydra.main(config_path="../conf", config_name="ensemble", version_base=None)
def main(cfg: DictConfig) -> None:
    run(cfg)


if __name__ == "__main__":
    from runway_rl.cli import run_hydra

    run_hydra(main)  # a configuration error: one line on stderr, exit status 2
