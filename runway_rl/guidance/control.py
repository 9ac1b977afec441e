"""One-axis control laws for a double integrator with bounds (the baselines' pilots).

Every axis of a quad is an independent double integrator (the per-axis bounds of the
paper): |a| <= a_max (m/s²), |v| <= v_max (m/s). All functions are elementwise on
tensors of any shape (typically [B, Q]) and written by hand: TorchRL has no
bounded-acceleration point-to-point controller.

* ``accel_to``        — time-optimal one-step law (m/s²) that reaches a point with a
  given speed, written for piecewise-constant accelerations held over a step dt;
* ``track_velocity``  — one-step velocity tracking (m/s²).

The minimum times they rest on (``min_time_touch``, ``min_time_stop``, ``rest_to_rest``,
``rest_to_free``) live one floor down, in ``runway_rl.envs.motion`` (the lower bound
uses them too), and are re-exported here.
"""

from __future__ import annotations

import torch

from runway_rl.envs.motion import min_time_stop, min_time_touch, rest_to_free, rest_to_rest


def accel_to(err: torch.Tensor, vel: torch.Tensor, v_arrive: torch.Tensor | float,
             a_max: float, v_max: float, dt: float, a_brake: float | None = None
             ) -> torch.Tensor:
    """Largest acceleration (m/s²) towards a point ``err`` (m) away such that after
    this step of ``dt`` s the quad can still brake at ``a_brake`` to pass the point at
    no more than ``v_arrive`` (m/s, >= 0). Bang-bang in effect: full thrust, then
    braking along the brake curve, and for a stop (v_arrive = 0) the two-step deadbeat
    pair once it is within the bounds, so that the quad lands at rest with no chatter.

    err, vel: same shape; v_arrive a float or a tensor of that shape. Returns a tensor of
    err's shape, within [−a_max, a_max] and keeping |v| <= v_max after the step.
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
