"""The runway inspection task: geometry, coverage, dynamics, failures, observation, reward.

``RunwayInspectionEnv`` is imported on first use (PEP 562): the config alone needs no
torch or TorchRL, so a CLI composes and checks its configuration in ~1 s before they load.
"""

from runway_rl.envs.config import RunwayConfig, preset

__all__ = ["RunwayConfig", "RunwayInspectionEnv", "preset"]


_LAZY = {"RunwayInspectionEnv": "runway_rl.envs.runway_env"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
