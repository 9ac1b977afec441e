"""Planar motion of the quadrotors over one time step, batched over [..., 2].

Two models (paper Sec. 2 / PAPER.md "Dynamics"):

* ``kinematics_step``: ideal controller, the applied acceleration is integrated exactly
  (double integrator) with each velocity component clipped to ±v_max. The clip is
  integrated exactly too: a component that saturates mid-step moves at constant speed
  for the rest of the step.
* ``dynamics_step``: point mass of mass m driven by a force from the integral
  acceleration controller u_t = u_{t-1} + K_I (a_cmd − a_meas), a_meas = Δv/dt of the
  last step (N), with the authors' rule that zeroes a commanded component which would
  push an over-limit velocity further. No velocity clip: overshoot is possible.
"""

from __future__ import annotations

import torch


def kinematics_step(pos: torch.Tensor, vel: torch.Tensor, acc: torch.Tensor,
                    dt: float, vel_max: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Exact clipped double integrator.

    pos [..., 2] m, vel [..., 2] m/s (|v| <= v_max per axis), acc [..., 2] m/s².
    Returns (new position m, new velocity m/s).
    """
    v_free = vel + acc * dt
    v_new = v_free.clamp(-vel_max, vel_max)
    # time at which the saturated component reaches the bound (dt where unsaturated)
    safe_acc = torch.where(acc == 0, torch.ones_like(acc), acc)
    t_sat = torch.where(v_free == v_new, torch.full_like(acc, dt),
                        ((v_new - vel) / safe_acc).clamp(0.0, dt))
    pos_new = pos + vel * t_sat + 0.5 * acc * t_sat * t_sat + v_new * (dt - t_sat)
    return pos_new, v_new


def dynamics_step(pos: torch.Tensor, vel: torch.Tensor, force: torch.Tensor,
                  a_cmd: torch.Tensor, a_meas: torch.Tensor, *, dt: float,
                  vel_max: float, mass: float, k_i: float, zero_overspeed: bool = True
                  ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Point mass with the integral acceleration controller.

    pos [..., 2] m, vel [..., 2] m/s, force [..., 2] N (controller state u_{t-1}),
    a_cmd [..., 2] m/s² (already delayed), a_meas [..., 2] m/s² (Δv/dt of the last step).
    Returns (position m, velocity m/s, force N, measured acceleration m/s² of this step).
    """
    if zero_overspeed:
        over = (vel.abs() > vel_max) & (torch.sign(a_cmd) == torch.sign(vel))
        a_cmd = torch.where(over, torch.zeros_like(a_cmd), a_cmd)
    force = force + k_i * (a_cmd - a_meas)
    acc = force / mass
    pos_new = pos + vel * dt + 0.5 * acc * dt * dt
    vel_new = vel + acc * dt
    return pos_new, vel_new, force, acc
