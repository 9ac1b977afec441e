"""The small, committed artefacts of a trained run, and loading a policy back.

A run directory (and ``results/NAME/``) holds: ``policy.pt`` (actor state dict + what
is needed to rebuild it), ``config.yaml`` (resolved config), ``eval.json`` (final
evaluation) and ``learning_curve.csv`` (periodic evaluation). ``load_policy`` accepts a
run directory, a ``policy.pt`` file or a checkpoint directory, and an ensemble's directory:
``ensemble.json`` naming trained run directories (relative to it), flown as one policy
(``d4pg.median_ensemble``; written by ``python -m runway_rl.ensemble``).
"""

from __future__ import annotations

import csv
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import torch

from runway_rl.envs import RunwayConfig
from runway_rl.reporting.records import write_json  # the one JSON writer (eval.json, best.json)
from runway_rl.training.ensemble_file import (
    ENSEMBLE_FILE,
    check_combine,
    ensemble_members,
    is_ensemble,
    run_config,
)

POLICY_FILE = "policy.pt"
ARTEFACTS = ("policy.pt", "config.yaml", "eval.json", "learning_curve.csv", "best.json",
             "resumes.yaml")
__all__ = ["ARTEFACTS", "ENSEMBLE_FILE", "POLICY_FILE", "PolicyArtefact", "ensemble_members",
           "ensemble_of", "export", "load_ensemble", "load_policy", "read_curve", "run_config",
           "write_curve", "write_ensemble", "write_json"]


def actor_hidden(algo) -> list[int]:
    """The actor's hidden sizes of an ``algo`` config: ``actor_hidden``, else ``hidden``."""
    return list(algo.get("actor_hidden") or algo["hidden"])


@dataclass(frozen=True)
class PolicyArtefact:
    """What rebuilds an actor: the task (its observation and action bounds) and the
    network's shape. ``build()`` makes a fresh actor, ``save(path, actor)`` writes
    ``policy.pt`` (state dict + this), ``PolicyArtefact.load(path)`` reads one back."""

    env: RunwayConfig
    hidden: tuple[int, ...]
    activation: str = "relu"

    @classmethod
    def of_config(cls, cfg, env_cfg: RunwayConfig) -> PolicyArtefact:
        """The artefact of a training config (``cfg.algo``) on the task ``env_cfg``."""
        return cls(env_cfg, tuple(actor_hidden(cfg.algo)), str(cfg.algo.activation))

    def build(self, final_init: float | None = 3e-3):
        from runway_rl.d4pg import make_actor
        from runway_rl.envs import RunwayInspectionEnv

        env = RunwayInspectionEnv(self.env, batch_size=1)
        return make_actor(env.obs_dim, env.agent_action_spec, hidden=self.hidden,
                          activation=self.activation, final_init=final_init)

    def save(self, path: Path, actor) -> None:
        torch.save({"actor": actor.state_dict(), "env": self.env.to_dict(),
                    "hidden": list(self.hidden), "activation": self.activation}, path)

    @classmethod
    def load(cls, path: Path):
        """``(actor, artefact)`` from a ``policy.pt`` file."""
        blob = torch.load(path, map_location="cpu", weights_only=False)
        art = cls(RunwayConfig(**blob["env"]), tuple(blob["hidden"]), blob["activation"])
        actor = art.build()
        actor.load_state_dict(blob["actor"])
        return actor, art


def load_policy(path: str | Path):
    """Return ``(actor, env_cfg)`` from a run dir, a policy file or a checkpoint."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no such run, policy file or checkpoint: {path}")
    if is_ensemble(path):
        return load_ensemble(path)
    policy_file = path / POLICY_FILE if path.is_dir() else path
    if policy_file.is_file():
        actor, art = PolicyArtefact.load(policy_file)
        return actor, art.env
    from runway_rl.training.checkpoint import load_checkpoint

    state = load_checkpoint(path)
    algo = state["config"]["algo"]
    art = PolicyArtefact(RunwayConfig(**state["config"]["env"]), tuple(actor_hidden(algo)),
                         algo["activation"])
    actor = art.build()
    actor.load_state_dict(state["actor"])
    return actor, art.env


def write_ensemble(out: Path, members, combine: str = "median") -> Path:
    """Write ``out/ensemble.json``: the member run directories (stored relative to ``out``)
    and how their actions combine. Checks that every member loads and that all fly one task."""
    out = Path(out)
    check_combine(combine)
    members = [Path(m) for m in members]
    _load_members(members, out)  # raises, naming the member, before anything is written
    doc = {"combine": combine, "members": [os.path.relpath(m.resolve(), out.resolve())
                                           for m in members]}
    return write_json(out / ENSEMBLE_FILE, doc)


def load_ensemble(path: Path):
    """``(MedianEnsembleActor, env_cfg)`` of the ensemble in directory ``path``."""
    return ensemble_of(ensemble_members(path), path)


def ensemble_of(members, where: Path | str = "(new)"):
    """``(MedianEnsembleActor, env_cfg)`` of member run directories (``where`` names the
    ensemble in errors)."""
    from runway_rl.d4pg.median_ensemble import MedianEnsembleActor

    actors, env_cfg = _load_members([Path(m) for m in members], Path(where))
    return MedianEnsembleActor(actors), env_cfg


def _load_members(members: list[Path], where: Path):
    """The members' actors and their one task; a ValueError naming the member that is
    missing, is itself an ensemble, or was trained on another task."""
    if not members:
        raise ValueError(f"ensemble {where}: no members")
    actors, env_cfg = [], None
    for m in members:
        if not (m / POLICY_FILE).is_file():
            what = "an ensemble" if is_ensemble(m) else f"no {POLICY_FILE}"
            raise ValueError(f"ensemble {where}: member {m} is not a trained run ({what})")
        actor, cfg = load_policy(m)
        if env_cfg is None:
            env_cfg, first = cfg, m
        elif cfg.to_dict() != env_cfg.to_dict():
            a, b = env_cfg.to_dict(), cfg.to_dict()
            key = next(k for k in a if a[k] != b.get(k))
            raise ValueError(f"ensemble {where}: member {m} was trained on another task than "
                             f"{first} ({key}: {b.get(key)!r} against {a[key]!r})")
        actors.append(actor.eval())
    return actors, env_cfg


def write_curve(path: Path, rows: list[dict]) -> None:
    """Learning curve CSV: one row per evaluation (union of keys as columns)."""
    if not rows:
        return
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)


def read_curve(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return [{k: (float(v) if v not in ("", None) else None) for k, v in r.items()}
                for r in csv.DictReader(fh)]


def without_dagger_rounds(rows: list[dict]) -> list[dict]:
    """A curve's rows less DAgger's per-round evaluations (rows with a ``dagger_round``):
    they all sit at 0 updates and 0 episodes, so curves drawn against those skip them."""
    return [r for r in rows if r.get("dagger_round") is None]


def export(run_dir: Path, dest: Path) -> None:
    """Copy a run's small artefacts to ``dest`` (e.g. results/indoor1q); an artefact the
    run lacks (e.g. ``resumes.yaml`` of a run never resumed) is removed from ``dest``, so
    that nothing of an earlier export stays beside the new one."""
    dest.mkdir(parents=True, exist_ok=True)
    for name in ARTEFACTS:
        if (run_dir / name).exists():
            shutil.copy2(run_dir / name, dest / name)
        elif (dest / name).exists():
            (dest / name).unlink()
