"""One-axis control laws and minimum times for a double integrator with bounds.

Every axis of a quad is an independent double integrator (the per-axis bounds of the
paper): |a| <= a_max (m/s²), |v| <= v_max (m/s). All functions are elementwise on
tensors of any shape (typically [B, Q]) and written by hand: TorchRL has no
bounded-acceleration point-to-point controller.

* ``min_time_touch``  — least time (s) to reach a point, any final velocity.
* ``min_time_stop``   — least time (s) to reach a point and be at rest there.
* ``rest_to_rest``    — least time (s) for a rest-to-rest move of a distance.
* ``accel_to``        — time-optimal one-step law (m/s²) that reaches a point with a
  given speed, written for piecewise-constant accelerations held over a step dt.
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


def accel_to(err: torch.Tensor, vel: torch.Tensor, v_arrive: torch.Tensor | float,
             a_max: float, v_max: float, dt: float, a_brake: float | None = None
             ) -> torch.Tensor:
    """Largest acceleration (m/s²) towards a point ``err`` (m) away such that after
    this step of ``dt`` s the quad can still brake at ``a_brake`` to pass the point at
    no more than ``v_arrive`` (m/s, >= 0). Bang-bang in effect: full thrust, then
    braking along the brake curve, and for a stop (v_arrive = 0) the two-step deadbeat
    pair once it is within the bounds, so that the quad lands at rest with no chatter.

    err, vel: same shape; v_arrive a float or a tensor of that shape. Returns a tensor of err's shape,
    within [−a_max, a_max] and keeping |v| <= v_max after the step.
    """
    a_b = a_max if a_brake is None else a_brake
    vt = v_arrive if isinstance(v_arrive, (int, float)) else v_arrive.to(vel.dtype)
    # direction towards the target; at the target, oppose the motion
    s = torch.sign(err)
    s = torch.where(s == 0, torch.where(vel > 0, -1.0, 1.0).to(vel.dtype), s)
    e, u = err.abs(), s * vel
    # g(a) = (u + a·dt)² − vt² − 2·a_b·(e − u·dt − a·dt²/2) <= 0, take the largest root
    qa = dt * dt
    qb = 2 * dt * u + a_b * dt * dt
    qc = u * u - vt * vt - 2 * a_b * (e - u * dt)
    disc = qb * qb - 4 * qa * qc
    root = (torch.sqrt(disc.clamp_min(0.0)) - qb) / (2 * qa)
    acc = torch.where(disc >= 0, root, -a_max)
    acc = torch.minimum(acc, (v_max - u) / dt).clamp(-a_max, a_max)
    acc = s * torch.maximum(acc, (-v_max - u) / dt)
    # last two steps of a stop: the deadbeat pair (a1, a2) landing at rest on the point
    a1 = (err - 1.5 * dt * vel) / (dt * dt)
    land = (a1.abs() <= a_max) & ((a1 + vel / dt).abs() <= a_max)
    if not isinstance(vt, float):
        land = land & (vt == 0)
    elif vt != 0:
        return acc
    return torch.where(land, a1, acc)


def track_velocity(v_des: torch.Tensor, vel: torch.Tensor, a_max: float, v_max: float,
                   dt: float) -> torch.Tensor:
    """Acceleration (m/s²) that brings ``vel`` to ``v_des`` (clipped to ±v_max) in one
    step of ``dt`` s where the bound allows."""
    v = v_des.clamp(-v_max, v_max)
    return ((v - vel) / dt).clamp(-a_max, a_max)


__all__ = [
    "accel_to",
    "min_time_stop",
    "min_time_touch",
    "rest_to_free",
    "rest_to_rest",
    "track_velocity",
]
