"""Evaluation of any guidance on seeded worlds: harness, statistics, lower bound, tables.

The harness loads on first use (PEP 562): the evaluate CLI's config schema
(``cli_config.py``) lives here and must not pull in torch before Hydra's composition.
"""

from runway_rl.lazy_names import lazy_names

_LAZY = {"evaluate": "runway_rl.evaluation.harness", "run_episodes": "runway_rl.evaluation.harness",
         "solve_time_lower_bound": "runway_rl.evaluation.lower_bound"}

__all__ = ["evaluate", "run_episodes", "solve_time_lower_bound"]

__getattr__ = lazy_names(__name__, _LAZY)
