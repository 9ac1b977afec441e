"""An ensemble's directory: ``ensemble.json`` names trained run directories (relative to it)
and how their actions combine. Reading it needs no torch, so that the CLIs can resolve an
ensemble's task (``cli.task_name``) and check a config before torch loads; the actors are
built by ``training.artifacts.load_ensemble``.
"""

from __future__ import annotations

import json
from pathlib import Path

ENSEMBLE_FILE = "ensemble.json"
COMBINES = ("median",)  # how the members' actions combine (d4pg/median_ensemble.py)


def check_combine(combine: str) -> str:
    """``combine`` if it is one of ``COMBINES``, else a ValueError naming the choices."""
    if combine not in COMBINES:
        raise ValueError(f"combine must be one of {list(COMBINES)} (got {combine!r})")
    return combine


def is_ensemble(path: str | Path) -> bool:
    return (Path(path) / ENSEMBLE_FILE).is_file()


def ensemble_members(path: str | Path) -> list[Path]:
    """The member run directories of the ensemble in directory ``path``."""
    path = Path(path)
    try:
        doc = json.loads((path / ENSEMBLE_FILE).read_text())
        members, combine = list(doc["members"]), doc.get("combine", "median")
    except (json.JSONDecodeError, KeyError, TypeError) as err:
        raise ValueError(f"{path / ENSEMBLE_FILE}: not an ensemble file ({err})") from None
    try:
        check_combine(combine)
    except ValueError as err:
        raise ValueError(f"{path / ENSEMBLE_FILE}: {err}") from None
    return [path / m for m in members]


def run_config(path: str | Path):
    """The training config (config.yaml) of a run directory; of its first member for an
    ensemble (the members share their evaluation settings)."""
    from omegaconf import OmegaConf

    path = Path(path)
    if is_ensemble(path):
        path = ensemble_members(path)[0]
    return OmegaConf.load(path / "config.yaml")


__all__ = ["COMBINES", "ENSEMBLE_FILE", "check_combine", "ensemble_members", "is_ensemble",
           "run_config"]
