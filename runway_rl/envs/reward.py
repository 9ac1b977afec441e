"""Per-agent reward (paper eq. 9, plus the 2QEP off-area penalty)."""

from __future__ import annotations

import torch


def nearest_working_distance(pos: torch.Tensor, alive: torch.Tensor) -> torch.Tensor:
    """Distance (m) from each quad to the nearest *other* working quad.

    pos [B, Q, 2] m, alive [B, Q] bool. Returns [B, Q]; +inf when there is none.
    """
    d = torch.cdist(pos, pos) if pos.shape[1] > 1 else pos.new_full(pos.shape[:2] + (1,), 0.0)
    q = pos.shape[1]
    eye = torch.eye(q, dtype=torch.bool, device=pos.device)
    blocked = eye | ~alive.unsqueeze(1)  # [B, Q(i), Q(j)]: j is i itself or j is dead
    d = d.masked_fill(blocked, float("inf"))
    return d.min(dim=-1).values


def agent_reward(new_tiles: torch.Tensor, pos: torch.Tensor, alive: torch.Tensor,
                 off_area: torch.Tensor, c1: float, c2: float, off_penalty: float) -> torch.Tensor:
    """new_tiles [B] (tiles newly inspected by anyone, shared), pos [B, Q, 2] m,
    alive / off_area [B, Q] bool. Returns [B, Q, 1]; 0 for failed quads.

    r_i = new_tiles − c1·exp(−d_min,i / c2) − off_penalty·[i is off the area].
    """
    d_min = nearest_working_distance(pos, alive)
    r = new_tiles.unsqueeze(-1) - c1 * torch.exp(-d_min / c2)
    if off_penalty:
        r = r - off_penalty * off_area.to(r.dtype)
    r = torch.where(alive, r, torch.zeros_like(r))
    return r.unsqueeze(-1)
