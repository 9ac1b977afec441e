"""The small, committed artefacts of a trained run, and loading a policy back.

A run directory (and ``results/NAME/``) holds: ``policy.pt`` (actor state dict + what
is needed to rebuild it), ``config.yaml`` (resolved config), ``eval.json`` (final
evaluation) and ``learning_curve.csv`` (periodic evaluation). ``load_policy`` accepts a
run directory, a ``policy.pt`` file or a checkpoint directory.
"""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import torch

from runway_rl.envs import RunwayConfig

POLICY_FILE = "policy.pt"
ARTEFACTS = ("policy.pt", "config.yaml", "eval.json", "learning_curve.csv", "best.json",
             "resumes.yaml")


def save_policy(path: Path, actor, env_cfg: RunwayConfig, hidden, activation: str) -> None:
    torch.save({"actor": actor.state_dict(), "env": env_cfg.to_dict(),
                "hidden": list(hidden), "activation": activation}, path)


def _build_actor(env_cfg: RunwayConfig, hidden, activation: str):
    from runway_rl.d4pg import make_actor
    from runway_rl.envs import RunwayInspectionEnv

    env = RunwayInspectionEnv(env_cfg, batch_size=1)
    return make_actor(env.obs_dim, env.agent_action_spec, hidden=tuple(hidden),
                      activation=activation)


def load_policy(path: str | Path):
    """Return ``(actor, env_cfg)`` from a run dir, a policy file or a checkpoint."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no such run, policy file or checkpoint: {path}")
    policy_file = path / POLICY_FILE if path.is_dir() else path
    if policy_file.is_file():
        blob = torch.load(policy_file, map_location="cpu", weights_only=False)
        env_cfg = RunwayConfig(**blob["env"])
        actor = _build_actor(env_cfg, blob["hidden"], blob["activation"])
        actor.load_state_dict(blob["actor"])
        return actor, env_cfg
    from runway_rl.training.checkpoint import load_checkpoint

    state = load_checkpoint(path)
    env_cfg = RunwayConfig(**state["config"]["env"])
    algo = state["config"]["algo"]
    actor = _build_actor(env_cfg, algo["hidden"], algo["activation"])
    actor.load_state_dict(state["actor"])
    return actor, env_cfg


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


def write_json(path: Path, obj) -> None:
    path.write_text(json.dumps(obj, indent=2, sort_keys=True, default=_jsonable))


def _jsonable(x):
    if isinstance(x, torch.Tensor):
        return x.tolist()
    if isinstance(x, float) and x != x:
        return None
    return str(x)


def export(run_dir: Path, dest: Path) -> None:
    """Copy a run's small artefacts to ``dest`` (e.g. results/indoor1q)."""
    dest.mkdir(parents=True, exist_ok=True)
    for name in ARTEFACTS:
        if (run_dir / name).exists():
            shutil.copy2(run_dir / name, dest / name)
