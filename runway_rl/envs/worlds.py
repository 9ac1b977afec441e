"""Random worlds — start positions and failure schedules — and failure specs.

One sampler for the env's resets and for the seeded evaluation worlds
(``evaluation/initial_conditions.py``): each draws from the caller's
``torch.Generator`` in a fixed order, so a generator state fixes the worlds.

* starts: uniform over ±init_extent·(L, W) around the area's centre, at rest;
* failures (Q > 1, failure_prob > 0): with probability failure_prob one quad, chosen
  uniformly, fails at a step uniform in [0, failure_window / dt); −1 = never.

A failure spec is None (no failure), "random" (drawn as above), "anyT" (e.g. "any60": in
every world one quad, chosen uniformly, fails at a step uniform in [0, T / dt), i.e. the
above with failure_prob 1 and failure_window T s) or (agent index, time s);
``parse_failure`` is the one parser of it (env evaluation, CLIs, config validation).
"""

from __future__ import annotations

import torch

from runway_rl.envs.config import RunwayConfig
from runway_rl.envs.failure_spec import parse_failure


def start_half_extent(cfg: RunwayConfig, dtype: torch.dtype = torch.float32,
                      device=None) -> torch.Tensor:
    """Half-size (m) of the box the starts are drawn from: init_extent·(L, W), [2]."""
    half = torch.tensor([cfg.length / 2, cfg.width / 2], dtype=dtype, device=device)
    return 2 * cfg.init_extent * half


def sample_starts(cfg: RunwayConfig, n: int, generator: torch.Generator,
                  dtype: torch.dtype = torch.float32, device=None) -> torch.Tensor:
    """Start positions [n, Q, 2] m, uniform in ±``start_half_extent``."""
    u = torch.rand(n, cfg.n_agents, 2, generator=generator, device=device, dtype=dtype)
    return (u * 2 - 1) * start_half_extent(cfg, dtype, device)


def sample_failures(cfg: RunwayConfig, n: int, generator: torch.Generator,
                    device=None) -> torch.Tensor:
    """Failure steps [n, Q] int64 (−1 = never), drawn as in training (module docstring).

    Draws nothing when no failure can happen (Q = 1 or failure_prob = 0).
    """
    q = cfg.n_agents
    out = torch.full((n, q), -1, dtype=torch.int64, device=device)
    if q < 2 or cfg.failure_prob <= 0:
        return out
    window = max(1, round(cfg.failure_window / cfg.dt))
    u = torch.rand(n, generator=generator, device=device)
    who = torch.randint(0, q, (n,), generator=generator, device=device)
    when = torch.randint(0, window, (n,), generator=generator, device=device)
    out[torch.arange(n, device=device), who] = torch.where(u < cfg.failure_prob, when, -1)
    return out


def scripted_failures(cfg: RunwayConfig, n: int, agent: int, time_s: float) -> torch.Tensor:
    """Failure steps [n, Q] int64: quad ``agent`` fails at step round(time_s / dt) in every
    world (it flies steps 0 … s−1); the others never."""
    out = torch.full((n, cfg.n_agents), -1, dtype=torch.int64)
    out[:, agent] = round(time_s / cfg.dt)
    return out


__all__ = ["parse_failure", "sample_failures", "sample_starts", "scripted_failures",
           "start_half_extent"]
