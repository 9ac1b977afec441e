"""Handcrafted zig-zag baseline (paper Sec. 2.2.5).

Fixed waypoints zig-zag across the width along the length: for every column of
tiles the quad visits a waypoint past the lowest tile's inner edge, then one past the
highest tile's inner edge (alternating which comes first), at the column's centre,
so that reaching a waypoint within ``reach`` m guarantees that the column's end tiles
are touched. It first flies from its initial position to its pattern's first
waypoint. With Q > 1 the columns are cut into Q equal slices, given to the quads in
the order of their initial x. Each axis tracks the current waypoint with a simple
bounded-acceleration law that brakes to stop on it (``control.accel_to`` at a gentle
``brake`` fraction of a_max), and the next waypoint is taken once the quad is within
``reach`` m: the quad slows down at every sharp turn, as the paper's did in flight.
Not fault tolerant: a failed quad's slice is left unfinished.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase

from runway_rl.envs.config import RunwayConfig
from runway_rl.guidance.base import POS, Guidance
from runway_rl.guidance.control import accel_to


def zigzag_waypoints(cfg: RunwayConfig, reach: float) -> torch.Tensor:
    """Waypoints of the whole pattern, [S_L, 2, 2] m: for column j, its low and high
    waypoint (x, y), low first for even j."""
    mask = torch.tensor(cfg.tile_mask(), dtype=torch.bool)
    lx, ly = cfg.tile_size
    j = torch.arange(cfg.tiles_long)
    x = -cfg.length / 2 + (j + 0.5) * lx
    k = torch.arange(cfg.tiles_wide)
    kmin = torch.where(mask, k, cfg.tiles_wide).amin(-1)
    kmax = torch.where(mask, k, -1).amax(-1)
    y_lo = -cfg.width / 2 + (kmin + 1) * ly - reach  # reached within `reach`: y <= inner edge
    y_hi = -cfg.width / 2 + kmax * ly + reach
    low = torch.stack([x, y_lo], -1)
    high = torch.stack([x, y_hi], -1)
    even = (j % 2 == 0).view(-1, 1)
    return torch.stack([torch.where(even, low, high), torch.where(even, high, low)], dim=1)


class ZigzagGuidance(Guidance):
    """The paper's handcrafted zig-zag (see module docstring).

    Args:
        cfg: the task.
        reach: m, waypoint acceptance radius (paper: 2.5 m outdoors); by default
            min(2.5, 0.8 · min(half a column, a tile's width)) so that the guarantee
            above holds on any grid.
        brake: fraction of a_max used to brake towards a waypoint.
    """

    def __init__(self, cfg: RunwayConfig, reach: float | None = None, brake: float = 0.5):
        super().__init__(cfg)
        lx, ly = cfg.tile_size
        limit = min(lx / 2, ly)
        self.reach = min(2.5, 0.8 * limit) if reach is None else float(reach)
        if not 0 < self.reach <= limit:
            raise ValueError(f"reach must lie in (0, {limit:.3g}] m for this grid "
                             f"(half a column, a tile's width), got {self.reach!r}")
        if not 0 < brake <= 1:
            raise ValueError(f"brake must lie in (0, 1], got {brake!r}")
        self.brake = float(brake)
        wp = zigzag_waypoints(cfg, self.reach).reshape(-1, 2)  # [2·S_L, 2] in pattern order
        self.register_buffer("pattern", wp, persistent=False)
        q, n = cfg.n_agents, cfg.tiles_long
        cuts = [round(r * n / q) for r in range(q + 1)]
        self.slices = [(2 * cuts[r], 2 * cuts[r + 1]) for r in range(q)]  # waypoint ranges

    def alloc_state(self, b, q, like) -> None:
        self.idx = torch.zeros(b, q, dtype=torch.long, device=like.device)
        self.first = torch.zeros(b, q, dtype=torch.long, device=like.device)
        self.last = torch.zeros(b, q, dtype=torch.long, device=like.device)

    def reset_worlds(self, fresh: torch.Tensor, td: TensorDictBase) -> None:
        x = td.get(POS)[..., 0]  # [B, Q]
        rank = x.argsort(dim=1).argsort(dim=1)  # slice r goes to the quad r-th along x
        start = torch.tensor([s for s, _ in self.slices], device=x.device)[rank]
        end = torch.tensor([e for _, e in self.slices], device=x.device)[rank]
        f = fresh.view(-1, 1)
        self.first = torch.where(f, start, self.first)
        self.last = torch.where(f, end, self.last)
        self.idx = torch.where(f, start, self.idx)

    def control(self, td: TensorDictBase, pos, vel, path, fresh) -> torch.Tensor:
        c = self.cfg
        now = td.get(POS)
        wp = self.pattern.to(pos)
        # take the next waypoint once the current one is reached (actual position)
        cur = wp[self.idx.clamp_max(wp.shape[0] - 1)]
        reached = ((now - cur).norm(dim=-1) <= self.reach) & (self.idx < self.last)
        self.idx = self.idx + reached.long()
        done = self.idx >= self.last
        goal = wp[self.idx.clamp_max(self.last - 1).clamp_max(wp.shape[0] - 1)]
        goal = torch.where(done.unsqueeze(-1), pos, goal)
        return accel_to(goal - pos, vel, 0.0, c.accel_max, c.vel_max, c.dt,
                        a_brake=self.brake * c.accel_max)


__all__ = ["ZigzagGuidance", "zigzag_waypoints"]
