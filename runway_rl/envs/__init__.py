"""The runway inspection task: geometry, coverage, dynamics, failures, observation, reward."""

from runway_rl.envs.config import RunwayConfig, preset
from runway_rl.envs.runway_env import RunwayInspectionEnv

__all__ = ["RunwayConfig", "RunwayInspectionEnv", "preset"]
