"""Per-agent observation (paper eq. 5), normalised to about [-1, 1].

Layout of ("agents", "observation") [B, Q, O], O = 4·Q + 2·D·h + S_L·S_W (h = 1 with the
action-history augmentation, else 0):
own position / p_scale, own velocity / v_max, then for m = 1 … Q−1 the position and
velocity of quad (i + m) mod Q (same scaling), then own last D commanded accelerations /
a_max (oldest first), then the tile state flattened row-major over [S_L, S_W]
(−1 = still to inspect, +1 = inspected or not part of the area).
"""

from __future__ import annotations

import torch


def cyclic_others(n_agents: int, device=None) -> torch.Tensor:
    """Index [Q, Q−1]: row i lists (i + 1) mod Q, (i + 2) mod Q, … ."""
    i = torch.arange(n_agents, device=device).unsqueeze(1)
    m = torch.arange(1, n_agents, device=device).unsqueeze(0)
    return (i + m) % n_agents


def observation_size(n_agents: int, delay_steps: int, action_history: bool, n_cells: int) -> int:
    return 4 * n_agents + (2 * delay_steps if action_history else 0) + n_cells


def build_observation(pos: torch.Tensor, vel: torch.Tensor, history: torch.Tensor | None,
                      tiles_done: torch.Tensor, others: torch.Tensor, p_scale: torch.Tensor,
                      v_max: float, a_max: float) -> torch.Tensor:
    """pos, vel [B, Q, 2] (m, m/s); history [B, Q, D, 2] m/s² or None; tiles_done
    [B, S_L, S_W] bool (True also for tiles outside the area); others [Q, Q−1];
    p_scale [2] m. Returns [B, Q, O] float."""
    b, q, _ = pos.shape
    kin = torch.cat([pos / p_scale, vel / v_max], dim=-1)  # [B, Q, 4]
    parts = [kin]
    if q > 1:
        parts.append(kin[:, others].reshape(b, q, 4 * (q - 1)))
    if history is not None and history.shape[2] > 0:
        parts.append((history / a_max).reshape(b, q, -1))
    tiles = (tiles_done.reshape(b, 1, -1).to(pos.dtype) * 2 - 1).expand(b, q, -1)
    parts.append(tiles)
    return torch.cat(parts, dim=-1)
