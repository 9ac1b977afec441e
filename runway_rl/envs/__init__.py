"""The runway inspection task: geometry, coverage, dynamics, failures, observation, reward.

``RunwayInspectionEnv`` is imported on first use (PEP 562): the config alone needs no
torch or TorchRL, so a CLI composes and checks its configuration in ~1 s before they load.
"""

from runway_rl.envs.config import RunwayConfig, preset
from runway_rl.lazy_names import lazy_names

__all__ = ["RunwayConfig", "RunwayInspectionEnv", "preset"]


_LAZY = {"RunwayInspectionEnv": "runway_rl.envs.runway_env"}

__getattr__ = lazy_names(__name__, _LAZY)
