"""Greedy guidance: every step, each working quad flies to its nearest pending tile.

The simplest fault-tolerant baseline. Tiles are shared out by a vectorised greedy
(``targets.greedy_targets``: each tile goes to the quad that reaches it first, each quad
takes its first-reached claimed tile), and each axis flies there time-optimally
(``control.accel_to``: full acceleration, braking only as much as needed to pass the
aim point at ``pass_speed`` m/s split between the axes in proportion to their errors).
A failed quad simply stops claiming tiles, so the others take over its share.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase

from runway_rl.envs.config import RunwayConfig
from runway_rl.guidance.base import ALIVE, Guidance
from runway_rl.guidance.control import accel_to
from runway_rl.guidance.targets import greedy_targets, tile_boxes


def fly_to(aim: torch.Tensor, pos: torch.Tensor, vel: torch.Tensor, pass_speed: float,
           cfg: RunwayConfig) -> torch.Tensor:
    """Per-axis time-optimal command [..., 2] m/s² towards aim [..., 2] m, passing it at
    up to ``pass_speed`` m/s along the larger error (proportionally less on the other)."""
    err = aim - pos
    share = err.abs() / err.abs().amax(dim=-1, keepdim=True).clamp_min(1e-6)
    return accel_to(err, vel, pass_speed * share, cfg.accel_max, cfg.vel_max, cfg.dt)


class GreedyGuidance(Guidance):
    """Nearest-pending-tile guidance.

    Args:
        cfg: the task.
        inset: m, how far inside a tile the aim point lies (default 10 % of the
            smaller tile side).
        pass_speed: m/s, speed allowed when reaching the aim point (default v_max / 2).
    """

    def __init__(self, cfg: RunwayConfig, inset: float | None = None,
                 pass_speed: float | None = None):
        super().__init__(cfg)
        lx, ly = cfg.tile_size
        self.inset = 0.1 * min(lx, ly) if inset is None else float(inset)
        self.pass_speed = 0.5 * cfg.vel_max if pass_speed is None else float(pass_speed)
        if self.inset < 0 or self.pass_speed < 0:
            raise ValueError(f"inset and pass_speed must be >= 0 (got {self.inset}, "
                             f"{self.pass_speed})")
        self._boxes = tile_boxes(self.edges_x, self.edges_y)

    def control(self, td: TensorDictBase, pos, vel, path, fresh) -> torch.Tensor:
        b, q = pos.shape[:2]
        alive = td.get(ALIVE).reshape(b, q)
        pending = self.pending_after(td.get("inspected"), path, alive)
        boxes = tuple(t.to(pos.device, pos.dtype) for t in self._boxes)
        aim, _, has = greedy_targets(pos, vel, alive, pending, boxes, self.inset,
                                     self.cfg.accel_max, self.cfg.vel_max)
        aim = torch.where(has.unsqueeze(-1), aim, pos)  # nothing left: stop here
        return fly_to(aim, pos, vel, self.pass_speed, self.cfg)


__all__ = ["GreedyGuidance", "fly_to"]
