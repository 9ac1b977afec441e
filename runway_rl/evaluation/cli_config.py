"""Typed schema of ``conf/evaluate.yaml``: the training schema plus the evaluation keys.

Registered in Hydra's ConfigStore as ``base_evaluate``; the training schema's sections
(env, eval, ...) are reused so that ``+experiment=NAME`` overlays work unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore

from runway_rl.training.schema import TrainConfig

GUIDANCE_CHOICES = ("learned", "zigzag", "planner", "greedy", "rollout")


@dataclass
class EvaluateConfig(TrainConfig):
    guidance: str = "learned"  # learned | zigzag | planner | greedy | rollout
    run: str | None = None  # run directory of a trained policy (guidance=learned)
    checkpoint: str | None = None  # or a policy file / checkpoint
    failure: Any | None = None  # null | random | anyT | [agent, time_s]
    n_worlds: int = 256
    modes: list[str] = field(default_factory=lambda: ["kinematics", "dynamics"])
    out: str | None = None  # output directory (default: Hydra's run dir, never the run's)


ConfigStore.instance().store(name="base_evaluate", node=EvaluateConfig)

__all__ = ["GUIDANCE_CHOICES", "EvaluateConfig"]
