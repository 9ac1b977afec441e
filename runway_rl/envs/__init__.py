"""The runway inspection task: geometry, coverage, dynamics, failures, observation, reward."""

from runway_rl.envs.config import PRESETS, RunwayConfig, preset
from runway_rl.envs.runway_env import RunwayInspectionEnv

__all__ = ["PRESETS", "RunwayConfig", "RunwayInspectionEnv", "preset"]
