"""A lower bound on the solve time (s) of each world, from its initial conditions.

The argument (valid for any guidance, learned or not):

* Each axis of a quad is a double integrator starting at rest with |a| <= a_max and
  |v| <= v_max (per axis; in "dynamics" mode the velocity can overshoot by up to
  a_max·dt, so v_max + a_max·dt is used there). With a command delay of D steps the
  first D applied accelerations are zero: nothing moves before D·dt.
* To touch a tile, a quad must be inside the tile's x-range and y-range at the same
  moment, so it needs at least the larger of the two one-axis times to reach them.
* Every tile must be touched by some quad. For any two tiles t1, t2 either one quad
  touches both — it must visit both x-ranges and both y-ranges, a one-axis problem
  solved exactly (go to the nearer extreme and back) — or two different quads touch
  one each. The bound is the largest, over tile pairs, of the cheapest way to do so.
* A failure can only make the task harder, so the bound without failure holds.
* The episode ends on a step boundary: the bound is rounded up to a multiple of dt.

It captures the travel to the area and across it; it ignores the turns a full coverage
needs, so it is loose when many passes are required (indoors). Cost
O(B·Q·T²) with T tiles (tiles on the mask's border only when T > 64).
"""

from __future__ import annotations

import torch

from runway_rl.envs.config import RunwayConfig
from runway_rl.envs.geometry import tile_edges
from runway_rl.envs.motion import rest_to_free, rest_to_rest


def _interval_dist(p: torch.Tensor, lo: torch.Tensor, hi: torch.Tensor) -> torch.Tensor:
    """Distance (m) from p [..., 1] to intervals [lo, hi] [S]: [..., S]."""
    return (lo - p).clamp_min(0.0) + (p - hi).clamp_min(0.0)


def _pair_time(p: torch.Tensor, lo: torch.Tensor, hi: torch.Tensor, a: float,
               v: float) -> torch.Tensor:
    """Least time (s) for a 1-D double integrator at rest at p [..., 1] to visit both
    intervals i and j of [lo, hi] [S]. Returns [..., S, S]."""
    left = torch.minimum(torch.minimum(hi.view(-1, 1), hi.view(1, -1)), p.unsqueeze(-1))
    right = torch.maximum(torch.maximum(lo.view(-1, 1), lo.view(1, -1)), p.unsqueeze(-1))
    pp = p.unsqueeze(-1)
    span = rest_to_free(right - left, a, v)
    return torch.minimum(rest_to_rest(pp - left, a, v), rest_to_rest(right - pp, a, v)) + span


def _border_tiles(mask: torch.Tensor) -> torch.Tensor:
    """Tiles of mask [S_L, S_W] with a missing 4-neighbour (or on the grid's edge)."""
    m = torch.nn.functional.pad(mask, (1, 1, 1, 1), value=False)
    inner = m[1:-1, 1:-1] & m[:-2, 1:-1] & m[2:, 1:-1] & m[1:-1, :-2] & m[1:-1, 2:]
    return mask & ~inner


def solve_time_lower_bound(cfg: RunwayConfig, init_pos: torch.Tensor,
                           dynamics: str | None = None) -> torch.Tensor:
    """Lower bound (s) on the solve time of each world.

    cfg: the task; init_pos [B, Q, 2] m, quads at rest; dynamics overrides cfg.dynamics.
    Returns [B] float64 (s), a multiple of cfg.dt.
    """
    mode = cfg.dynamics if dynamics is None else dynamics
    if init_pos.dim() != 3 or init_pos.shape[-1] != 2:
        raise ValueError(f"init_pos must have shape [B, Q, 2], got {list(init_pos.shape)}")
    a = cfg.accel_max
    v = cfg.vel_max + (a * cfg.dt if mode == "dynamics" else 0.0)
    p = init_pos.to(torch.float64)
    dev = p.device
    ex, ey = tile_edges(cfg.length, cfg.width, cfg.tiles_long, cfg.tiles_wide,
                        dtype=torch.float64, device=dev)
    mask = torch.tensor(cfg.tile_mask(), dtype=torch.bool, device=dev)
    keep = _border_tiles(mask) if int(mask.sum()) > 64 else mask
    cols, rows = keep.nonzero(as_tuple=True)  # the tiles used, [T]

    px, py = p[..., 0:1], p[..., 1:2]  # [B, Q, 1]
    tx1 = rest_to_free(_interval_dist(px, ex[:-1], ex[1:]), a, v)  # [B, Q, S_L]
    ty1 = rest_to_free(_interval_dist(py, ey[:-1], ey[1:]), a, v)  # [B, Q, S_W]
    single = torch.maximum(tx1[..., cols], ty1[..., rows])  # [B, Q, T]
    tx2 = _pair_time(px, ex[:-1], ex[1:], a, v)  # [B, Q, S_L, S_L]
    ty2 = _pair_time(py, ey[:-1], ey[1:], a, v)
    both = torch.maximum(tx2[..., cols[:, None], cols[None, :]],
                         ty2[..., rows[:, None], rows[None, :]])  # [B, Q, T, T]
    best = both.amin(dim=1)  # one quad touches both tiles
    q = p.shape[1]
    if q > 1:  # or two different quads, one tile each
        top = single.topk(2, dim=1, largest=False)
        t1, i1 = top.values[:, 0], top.indices[:, 0]  # [B, T]
        t2 = top.values[:, 1]
        same = i1.unsqueeze(-1) == i1.unsqueeze(-2)
        diff = torch.where(
            same,
            torch.minimum(torch.maximum(t1.unsqueeze(-1), t2.unsqueeze(-2)),
                          torch.maximum(t2.unsqueeze(-1), t1.unsqueeze(-2))),
            torch.maximum(t1.unsqueeze(-1), t1.unsqueeze(-2)))
        best = torch.minimum(best, diff)
    bound = best.flatten(1).amax(dim=-1) + cfg.delay_steps * cfg.dt
    steps = torch.ceil(bound / cfg.dt - 1e-9)
    return steps * cfg.dt


def corner_reference(cfg: RunwayConfig) -> float:
    """The bound for one quad at rest at the area's lower corner (s), for tables."""
    p = torch.tensor([[[-cfg.length / 2, -cfg.width / 2]]], dtype=torch.float64)
    one = cfg.replace(n_agents=1)
    return float(solve_time_lower_bound(one, p)[0])


__all__ = ["corner_reference", "solve_time_lower_bound"]
