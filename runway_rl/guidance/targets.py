"""Greedy target choice: which pending tile each quad flies to, and the point to aim at.

Vectorised over [B, Q] with no loop (written by hand; TorchRL has nothing similar).
A tile is "claimed" by the working quad that can reach it first (per-axis minimum
time from its predicted state, a Voronoi partition in time); each quad targets the
claimed tile it reaches first, or, if it claims none, the pending tile it reaches first.
The aim point is the point of the tile nearest to the quad, moved ``inset`` m inside.
"""

from __future__ import annotations

import torch

from runway_rl.envs.motion import min_time_touch


def tile_boxes(edges_x: torch.Tensor, edges_y: torch.Tensor):
    """Per-tile bounds, each [S_L·S_W] m, row-major over [S_L, S_W]: (x0, x1, y0, y1)."""
    nl, nw = edges_x.numel() - 1, edges_y.numel() - 1
    x0 = edges_x[:-1].repeat_interleave(nw)
    x1 = edges_x[1:].repeat_interleave(nw)
    y0 = edges_y[:-1].repeat(nl)
    y1 = edges_y[1:].repeat(nl)
    return x0, x1, y0, y1


def aim_points(pos: torch.Tensor, boxes, inset: float) -> torch.Tensor:
    """Point of each tile nearest to each quad, ``inset`` m inside the tile.

    pos [B, Q, 2] m; boxes from ``tile_boxes``. Returns [B, Q, T, 2] m.
    """
    x0, x1, y0, y1 = boxes
    ix = torch.minimum(torch.full_like(x0, inset), (x1 - x0) / 2)
    iy = torch.minimum(torch.full_like(y0, inset), (y1 - y0) / 2)
    ax = torch.maximum(torch.minimum(pos[..., 0:1], x1 - ix), x0 + ix)
    ay = torch.maximum(torch.minimum(pos[..., 1:2], y1 - iy), y0 + iy)
    return torch.stack([ax, ay], dim=-1)


def reach_times(pos: torch.Tensor, vel: torch.Tensor, points: torch.Tensor,
                a_max: float, v_max: float) -> torch.Tensor:
    """Least time (s) for each quad to reach each point: max over the two axes of the
    one-axis minimum time. pos, vel [B, Q, 2]; points [B, Q, T, 2]. Returns [B, Q, T]."""
    t = min_time_touch(points - pos.unsqueeze(2), vel.unsqueeze(2).expand_as(points),
                       a_max, v_max)
    return t.amax(dim=-1)


def greedy_targets(pos: torch.Tensor, vel: torch.Tensor, alive: torch.Tensor,
                   pending: torch.Tensor, boxes, inset: float, a_max: float,
                   v_max: float):
    """Target of each quad.

    pos, vel [B, Q, 2]; alive [B, Q] bool; pending [B, T] bool (tiles still to inspect).
    Returns (aim point [B, Q, 2] m, tile index [B, Q] long, has_target [B, Q] bool).
    """
    pts = aim_points(pos, boxes, inset)
    t = reach_times(pos, vel, pts, a_max, v_max)  # [B, Q, T]
    inf = torch.finfo(t.dtype).max
    ok = pending.unsqueeze(1) & alive.unsqueeze(-1)
    t = torch.where(ok, t, inf)
    owner = t.argmin(dim=1, keepdim=True)  # [B, 1, T]: quad that reaches each tile first
    q_idx = torch.arange(pos.shape[1], device=pos.device).view(1, -1, 1)
    claimed = ok & (owner == q_idx)
    t_claimed = torch.where(claimed, t, inf)
    has_claim = claimed.any(dim=-1, keepdim=True)
    choice = torch.where(has_claim, t_claimed, t).argmin(dim=-1)  # [B, Q]
    aim = pts.gather(2, choice.view(*choice.shape, 1, 1).expand(-1, -1, 1, 2)).squeeze(2)
    has_target = ok.any(dim=-1)
    return aim, choice, has_target


__all__ = ["aim_points", "greedy_targets", "reach_times", "tile_boxes"]
