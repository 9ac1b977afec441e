"""Per-agent reward (paper eq. 9, plus the 2QEP off-area penalty).

r_i = (tiles newly inspected by anyone this step, shared) − c1·exp(−d_i / c2)
      − offrunway_penalty·[quad i is off the area],   0 for a failed quad,
with d_i the distance (m) to the nearest other *working* quad (no term without one).

The env calls these in the "axis first, world last" layout (positions [2, Q, B]) so the
pairwise [Q, Q, B] distances broadcast along the contiguous world dimension.
"""

from __future__ import annotations

import torch

_FAR = 1e30  # m²: added to blocked pairs (self, failed quads); exp(−1e15/c2) = 0


def _nearest_sq(pos_t: torch.Tensor, dead_t: torch.Tensor | None) -> torch.Tensor:
    """Squared distance (m²) to the nearest other working quad, [Q, B]; >= 1e30 if none.

    pos_t [2, Q, B] m; dead_t [Q, B] float (1 = failed) or None (all working).
    """
    q = pos_t.shape[1]
    dx = pos_t[0].unsqueeze(1) - pos_t[0].unsqueeze(0)  # [Q(i), Q(j), B]
    dy = pos_t[1].unsqueeze(1) - pos_t[1].unsqueeze(0)
    blocked = torch.eye(q, dtype=pos_t.dtype, device=pos_t.device).unsqueeze(-1)
    if dead_t is not None:
        blocked = blocked + dead_t.unsqueeze(0)  # j has failed
    return torch.addcmul(dx * dx, dy, dy).add_(blocked, alpha=_FAR).amin(dim=1)


def nearest_working_distance(pos: torch.Tensor, alive: torch.Tensor) -> torch.Tensor:
    """Distance (m) from each quad to the nearest *other* working quad.

    pos [B, Q, 2] m, alive [B, Q] bool. Returns [B, Q]; +inf when there is none.
    """
    d2 = _nearest_sq(pos.permute(2, 1, 0), (~alive).t().to(pos.dtype)).t()
    return d2.sqrt().masked_fill(d2 >= _FAR, float("inf"))


def agent_reward_t(new_tiles: torch.Tensor, pos_t: torch.Tensor, dead_t: torch.Tensor | None,
                   off_area_t: torch.Tensor | None, c1: float, c2: float,
                   off_penalty: float) -> torch.Tensor:
    """new_tiles [B] (shared count), pos_t [2, Q, B] m, dead_t [Q, B] float (1 = failed) or
    None (all working), off_area_t [Q, B] float (1 = off the area) or None (no penalty).
    Returns the reward [Q, B] (0 for failed quads)."""
    q, b = pos_t.shape[1:]
    r = new_tiles.expand(q, b)
    if q > 1 and c1 != 0:
        d = _nearest_sq(pos_t, dead_t).sqrt_()
        r = torch.add(r, d.mul_(-1.0 / c2).exp_(), alpha=-c1)
    if off_penalty and off_area_t is not None:
        r = torch.add(r, off_area_t, alpha=-off_penalty)
    return r if dead_t is None else r * (1 - dead_t)
