"""Guidance modules: read the env's keys, write ("agents", "action") [B, Q, 2] m/s².

``make_guidance(name, env_cfg, **kw)`` builds a classical baseline by name.
"""

from __future__ import annotations

from runway_rl.envs.config import RunwayConfig
from runway_rl.guidance.base import Guidance
from runway_rl.guidance.greedy import GreedyGuidance
from runway_rl.guidance.planner import CoveragePlanner
from runway_rl.guidance.rollout import RolloutPlanner
from runway_rl.guidance.zigzag import ZigzagGuidance

GUIDANCES = {"zigzag": ZigzagGuidance, "planner": CoveragePlanner, "greedy": GreedyGuidance,
             "rollout": RolloutPlanner}


def make_guidance(name: str, env_cfg: RunwayConfig, **kw) -> Guidance:
    """A baseline guidance by name (see ``GUIDANCES``) for the task ``env_cfg``."""
    if name not in GUIDANCES:
        raise ValueError(f"unknown guidance {name!r}; known guidances: {sorted(GUIDANCES)}")
    return GUIDANCES[name](env_cfg, **kw)


__all__ = [
    "GUIDANCES",
    "CoveragePlanner",
    "GreedyGuidance",
    "Guidance",
    "RolloutPlanner",
    "ZigzagGuidance",
    "make_guidance",
]
