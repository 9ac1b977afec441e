"""Evaluation of any guidance on seeded worlds: harness, statistics, lower bound, tables."""

from runway_rl.evaluation.harness import evaluate, run_episodes
from runway_rl.evaluation.lower_bound import solve_time_lower_bound

__all__ = ["evaluate", "run_episodes", "solve_time_lower_bound"]
