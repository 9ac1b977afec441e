"""Seeded evaluation worlds: initial positions and scripted failures.

Drawn from a private ``torch.Generator`` seeded by the caller, independent of any
training RNG, so that every guidance and every call meets the same worlds. The
positions follow the env's own start distribution (uniform over
±init_extent·(L, W) around the centre, at rest); failures are drawn on a separate
stream so that adding a failure leaves the positions unchanged.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch

from runway_rl.envs.config import RunwayConfig


def initial_positions(cfg: RunwayConfig, n_worlds: int, seed: int) -> torch.Tensor:
    """Start positions [n_worlds, Q, 2] m (float64, CPU)."""
    g = torch.Generator().manual_seed(int(seed))
    half = torch.tensor([cfg.length, cfg.width], dtype=torch.float64) * cfg.init_extent
    u = torch.rand(n_worlds, cfg.n_agents, 2, generator=g, dtype=torch.float64)
    return (2 * u - 1) * half


def parse_failure(failure: Any, cfg: RunwayConfig):
    """Normalise a failure spec: None, "random" or (agent index, time s)."""
    if failure is None or (isinstance(failure, str) and failure.lower() in ("none", "null")):
        return None
    if isinstance(failure, str):
        if failure == "random":
            return "random"
        raise ValueError(f"failure must be None, 'random' or (agent, time_s), got {failure!r}")
    if not isinstance(failure, Sequence) and not hasattr(failure, "__len__"):
        raise ValueError(f"failure must be None, 'random' or (agent, time_s), got {failure!r}")
    items = list(failure)
    if len(items) != 2:
        raise ValueError(f"failure must be (agent, time_s), got {failure!r}")
    agent, t = items
    if float(agent) != int(agent) or not 0 <= int(agent) < cfg.n_agents:
        raise ValueError(f"failure agent must be an index in [0, {cfg.n_agents}), got {agent!r}")
    if cfg.n_agents < 2:
        raise ValueError("a failure needs n_agents >= 2 (the only quad would be lost)")
    if not float(t) >= 0:
        raise ValueError(f"failure time must be >= 0 s, got {t!r}")
    return int(agent), float(t)


def failure_steps(cfg: RunwayConfig, n_worlds: int, failure, seed: int) -> torch.Tensor:
    """Env ``"failure_step"`` input [n_worlds, Q] int64 (−1 = never) for a parsed spec.

    (agent, t): that quad fails at step round(t / dt) in every world (it flies steps
    0 … s−1). "random": as in training, with probability failure_prob one quad chosen
    uniformly fails at a step uniform in [0, failure_window / dt).
    """
    q = cfg.n_agents
    out = torch.full((n_worlds, q), -1, dtype=torch.int64)
    if failure is None:
        return out
    if failure == "random":
        if q < 2 or cfg.failure_prob <= 0:
            return out
        g = torch.Generator().manual_seed(int(seed) + 1)
        window = max(1, round(cfg.failure_window / cfg.dt))
        fails = torch.rand(n_worlds, generator=g) < cfg.failure_prob
        who = torch.randint(0, q, (n_worlds,), generator=g)
        when = torch.randint(0, window, (n_worlds,), generator=g)
        out[torch.arange(n_worlds), who] = torch.where(fails, when, -1)
        return out
    agent, t = failure
    out[:, agent] = round(t / cfg.dt)
    return out


__all__ = ["failure_steps", "initial_positions", "parse_failure"]
