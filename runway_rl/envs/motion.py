"""Minimum times (s) of one axis of a quad: a double integrator with per-axis bounds.

Every axis is independent (the paper's per-axis limits): |a| <= a_max (m/s²),
|v| <= v_max (m/s). Elementwise on tensors of any shape (typically [B, Q]). Used by the
solve-time lower bound (``evaluation/lower_bound.py``) and by the baselines' planning
(``guidance/``); hand-written, TorchRL has nothing of this kind.

* ``rest_to_rest``   — a move of a distance from rest to rest;
* ``rest_to_free``   — a move of a distance from rest, any final velocity;
* ``min_time_touch`` — reach a point from a given velocity, any final velocity;
* ``min_time_stop``  — reach a point from a given velocity and be at rest there.
"""

from __future__ import annotations

import torch


def rest_to_rest(dist: torch.Tensor, a_max: float, v_max: float) -> torch.Tensor:
    """Least time (s) to move ``dist`` (m, >= 0) from rest to rest."""
    d = dist.clamp_min(0.0)
    tri = 2.0 * torch.sqrt(d / a_max)
    trap = d / v_max + v_max / a_max
    return torch.where(d <= v_max * v_max / a_max, tri, trap)


def rest_to_free(dist: torch.Tensor, a_max: float, v_max: float) -> torch.Tensor:
    """Least time (s) to move ``dist`` (m, >= 0) from rest, any final velocity."""
    return _from_speed(dist.clamp_min(0.0), torch.zeros_like(dist), a_max, v_max)


def _from_speed(dist: torch.Tensor, u: torch.Tensor, a_max: float, v_max: float):
    """Time to cover dist >= 0 starting with speed u >= 0 towards it, accelerating."""
    vm = torch.maximum(u, torch.full_like(u, v_max))
    d_acc = (vm * vm - u * u) / (2 * a_max)
    t_short = (torch.sqrt(u * u + 2 * a_max * dist) - u) / a_max
    t_long = (vm - u) / a_max + (dist - d_acc) / vm
    return torch.where(dist <= d_acc, t_short, t_long)


def min_time_touch(err: torch.Tensor, vel: torch.Tensor, a_max: float,
                   v_max: float) -> torch.Tensor:
    """Least time (s) to reach a point ``err`` = target − position (m) away from
    velocity ``vel`` (m/s), final velocity free."""
    s = torch.where(err >= 0, 1.0, -1.0).to(vel.dtype)
    u = s * vel  # speed towards the target
    away = (-u).clamp_min(0.0)  # moving away: stop first (away / a s, away² / 2a m further)
    extra = away * away / (2 * a_max)
    return away / a_max + _from_speed(err.abs() + extra, u.clamp_min(0.0), a_max, v_max)


def min_time_stop(err: torch.Tensor, vel: torch.Tensor, a_max: float,
                  v_max: float) -> torch.Tensor:
    """Least time (s) to reach a point ``err`` (m) away and be at rest there."""
    dist = err.abs()
    s = torch.where(err >= 0, 1.0, -1.0).to(vel.dtype)
    u = s * vel
    stop_d = u * u / (2 * a_max)
    # accelerate towards, then brake (possible when u <= 0 or the stop fits)
    peak = torch.sqrt(a_max * dist + 0.5 * u * u)
    t_tri = (peak - u) / a_max + peak / a_max
    d_cap = (2 * v_max * v_max - u * u) / (2 * a_max)  # distance of a capped profile
    t_trap = (v_max - u) / a_max + v_max / a_max + (dist - d_cap) / v_max
    t_direct = torch.where(peak <= v_max, t_tri, t_trap)
    # too fast to stop in time: brake, then come back rest-to-rest
    t_over = u / a_max + rest_to_rest(stop_d - dist, a_max, v_max)
    overshoot = (u > 0) & (stop_d > dist)
    return torch.where(overshoot, t_over, t_direct)


__all__ = ["min_time_stop", "min_time_touch", "rest_to_free", "rest_to_rest"]
