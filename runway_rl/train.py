"""Train D4PG guidance: ``python -m runway_rl.train [+experiment=NAME] [key=value ...]``.

The command line: Hydra composes the config against the typed schema (an unknown key or
a wrong type fails there, in ~1 s: torch and TorchRL are not loaded yet), ``prepare_run``
checks the values and picks the run directory (``resume=RUN_DIR`` continues a killed run),
then the loop of ``training/loop.py`` trains. The loop's names (``train``,
``run_evaluation``, ``baseline_evaluation``, ...) can still be imported from here.
"""

from __future__ import annotations

from pathlib import Path

import hydra
from omegaconf import DictConfig

from runway_rl.training import schema  # noqa: F401  (schema registers base_train)

CONF_DIR = str(Path(__file__).resolve().parents[1] / "conf")  # the repo's conf/


@hydra.main(config_path=CONF_DIR, config_name="config", version_base=None)
def main(cfg: DictConfig) -> None:
    from runway_rl.training.resume import prepare_run

    cfg, run_dir, resume = prepare_run(cfg)
    from runway_rl.training.loop import train

    result = train(cfg, run_dir, resume=resume)
    d = result["results"]["dynamics"]
    print(f"done: {result['counters']['updates']} updates, {result['counters']['frames']} frames, "
          f"{result['counters']['wall_s']:.0f} s; eval (dynamics, {d.get('n_worlds')} worlds): "
          f"success {d.get('success_rate')}, solve time {d.get('solve_time_mean')} s; "
          f"run dir {run_dir}")


def __getattr__(name: str):
    """The training loop's names (``from runway_rl.train import train``), loaded on first use."""
    if name.startswith("__"):
        raise AttributeError(name)
    from runway_rl.training import loop

    try:
        return getattr(loop, name)
    except AttributeError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


if __name__ == "__main__":
    from runway_rl.cli import run_hydra

    run_hydra(main)  # a configuration error: one line on stderr, exit status 2
