"""Planar motion of the quadrotors over one time step, batched over [..., 2].

Two models (paper Sec. 2 / docs/paper.md "Dynamics"):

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

    pos [..., 2] m, vel [..., 2] m/s, acc [..., 2] m/s². Returns (new position m, new
    velocity m/s). A component that saturates at time t_s of the step cruises at ±v_max
    for the remaining τ = dt − t_s = e / a, with e = v_free − v_new the clipped-off
    velocity (τ = 0 when nothing saturates). A component already beyond ±v_max and not
    braking back under it is clipped at once (τ = dt).
    """
    v_free = torch.add(vel, acc, alpha=dt)
    v_new = v_free.clamp(-vel_max, vel_max)
    # e/a: 0/0 (a = 0, nothing clipped) -> 0; e/±0 = ±inf (a = 0, over the bound) -> dt
    tau = (v_free - v_new).div_(acc).nan_to_num_(0.0, dt, dt).clamp_(0.0, dt)
    t_s = dt - tau
    pos_new = torch.addcmul(pos, vel, t_s).addcmul_(acc, t_s * t_s, value=0.5)
    return pos_new.addcmul_(v_new, tau), v_new


def dynamics_step(pos: torch.Tensor, vel: torch.Tensor, force: torch.Tensor,
                  a_cmd: torch.Tensor, a_meas: torch.Tensor, *, dt: float,
                  vel_max: float, mass: float, k_i: float, zero_overspeed: bool = True
                  ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Point mass with the integral acceleration controller.

    pos [..., 2] m, vel [..., 2] m/s, force [..., 2] N (controller state u_{t-1}),
    a_cmd [..., 2] m/s² (already delayed), a_meas [..., 2] m/s² (Δv/dt of the last step).
    Returns (position m, velocity m/s, force N, measured acceleration m/s² of this step).
    """
    if zero_overspeed:  # |v| > v_max and the command has the sign of v
        over = (vel.abs() > vel_max) & (a_cmd * vel > 0)
        a_cmd = a_cmd * (~over).to(a_cmd.dtype)
    force = force + k_i * (a_cmd - a_meas)
    acc = force / mass
    pos_new = pos + vel * dt + 0.5 * acc * dt * dt
    vel_new = vel + acc * dt
    return pos_new, vel_new, force, acc
