"""Seeded evaluation worlds: initial positions and scripted or random failures.

Drawn with ``envs.worlds`` (the env's own sampler) from private generators seeded by
the caller, independent of any training RNG, so that every guidance and every call
meets the same worlds: positions from ``seed`` (float64, CPU), random failures from
``seed + 1`` (a separate stream: adding a failure leaves the positions unchanged).
"""

from __future__ import annotations

import torch

from runway_rl.envs.config import RunwayConfig
from runway_rl.envs.worlds import parse_failure, sample_failures, sample_starts, scripted_failures


def initial_positions(cfg: RunwayConfig, n_worlds: int, seed: int) -> torch.Tensor:
    """Start positions [n_worlds, Q, 2] m (float64, CPU), at rest."""
    return sample_starts(cfg, n_worlds, torch.Generator().manual_seed(int(seed)), torch.float64)


def failure_steps(cfg: RunwayConfig, n_worlds: int, failure, seed: int) -> torch.Tensor:
    """Env ``"failure_step"`` input [n_worlds, Q] int64 (−1 = never) for a parsed spec.

    (agent, t): that quad fails at step round(t / dt) in every world. "random": as in
    training (``envs.worlds.sample_failures``), from the generator seeded ``seed + 1``;
    ("any", T): the same draw with failure_prob 1 and failure_window T s (a failure in
    every world).
    """
    if failure is None:
        return torch.full((n_worlds, cfg.n_agents), -1, dtype=torch.int64)
    if failure == "random":
        return sample_failures(cfg, n_worlds, torch.Generator().manual_seed(int(seed) + 1))
    if failure[0] == "any":
        return sample_failures(cfg.replace(failure_prob=1.0, failure_window=failure[1]),
                               n_worlds, torch.Generator().manual_seed(int(seed) + 1))
    return scripted_failures(cfg, n_worlds, *failure)


__all__ = ["failure_steps", "initial_positions", "parse_failure"]
