"""Keep the best policy a run has evaluated (``eval.select=best``).

D4PG's deterministic policy oscillates: success on the periodic evaluation can drop
from 50 % to 10 % within 10 k updates (``results/indoor1q`` of session 1). Every
periodic evaluation scores the online actor and, when ``eval.target_policy``, the target
(Polyak-averaged) actor; the best score so far is written to ``best_policy.pt`` with
``best.json`` describing it. Selection runs on the worlds of ``eval.curve_seed``; the final
evaluation reports on the disjoint worlds of ``eval.seed``, so the reported numbers are
not the ones the policy was picked on.

Score: (success rate, mean return) compared lexicographically.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from runway_rl.training import artifacts

BEST_POLICY = "best_policy.pt"
BEST_JSON = "best.json"


def score(stats: dict) -> tuple[float, float]:
    return float(stats.get("success_rate") or 0.0), float(stats.get("mean_return") or 0.0)


class BestPolicy:
    """Tracks the best evaluated actor of a run in ``run_dir`` (survives a resume);
    ``artefact`` (``artifacts.PolicyArtefact``) says how its policy file is written."""

    def __init__(self, run_dir: Path, artefact: artifacts.PolicyArtefact):
        self.run_dir, self.artefact = Path(run_dir), artefact
        path = self.run_dir / BEST_JSON
        self.info: dict | None = json.loads(path.read_text()) if path.is_file() else None

    @property
    def best_score(self) -> tuple[float, float] | None:
        return None if self.info is None else score(self.info)

    def offer(self, actor, stats: dict, updates: int, which: str) -> bool:
        """Save ``actor`` if ``stats`` beats the best so far; returns whether it did."""
        if self.info is not None and score(stats) <= self.best_score:
            return False
        tmp = self.run_dir / (BEST_POLICY + ".tmp")
        self.artefact.save(tmp, actor)
        os.replace(tmp, self.run_dir / BEST_POLICY)  # atomic: never a half-written policy
        self.info = {"updates": int(updates), "actor": which,
                     "success_rate": float(stats.get("success_rate") or 0.0),
                     "mean_return": float(stats.get("mean_return") or 0.0),
                     "solve_time_mean": stats.get("solve_time_mean"),
                     "n_worlds": stats.get("n_worlds")}
        tmp_json = self.run_dir / (BEST_JSON + ".tmp")
        artifacts.write_json(tmp_json, self.info)
        os.replace(tmp_json, self.run_dir / BEST_JSON)
        return True

    def load_into(self, actor) -> bool:
        """Load the best weights into ``actor``; False when none was saved."""
        path = self.run_dir / BEST_POLICY
        if self.info is None or not path.is_file():
            return False
        import torch

        actor.load_state_dict(torch.load(path, map_location="cpu", weights_only=False)["actor"])
        return True
