"""Per-agent observation (paper eq. 5), normalised to about [-1, 1].

Layout of ("agents", "observation") [B, Q, O], O = 4·Q + 2·D·h + S_L·S_W (h = 1 with the
action-history augmentation, Q with ``others_history``, else 0):
own position / p_scale, own velocity / v_max, then for m = 1 … Q−1 the position and
velocity of quad (i + m) mod Q (same scaling), then own last D commanded accelerations /
a_max (oldest first) — with ``others_history`` followed by those of quad (i + m) mod Q for
m = 1 … Q−1 — then the tile state flattened row-major over [S_L, S_W]
(−1 = still to inspect, +1 = inspected or not part of the area).

Why the others' commands: with a command delay, where a quad will be over the next D steps
depends on the commands already sent to it. The coverage planner's split of the area reads
every quad's predicted state; without the others' pending commands in its observation a
quad cannot tell which split the planner chose (indoor 2Q, D = 3: zeroing the others'
delay lines changes the planner's command by a mean squared 0.31–0.42·a_max², as much as the
imitation error that stays; one quad: 0.04). The ground station sends every command, so
it knows them.
"""

from __future__ import annotations

import torch


def cyclic_others(n_agents: int, device=None) -> torch.Tensor:
    """Index [Q, Q−1]: row i lists (i + 1) mod Q, (i + 2) mod Q, … ."""
    i = torch.arange(n_agents, device=device).unsqueeze(1)
    m = torch.arange(1, n_agents, device=device).unsqueeze(0)
    return (i + m) % n_agents


def observation_size(n_agents: int, delay_steps: int, action_history: bool, n_cells: int,
                     others_history: bool = False) -> int:
    hist = 2 * delay_steps * (n_agents if others_history else 1) if action_history else 0
    return 4 * n_agents + hist + n_cells


def kinematics_scale(p_scale: torch.Tensor, v_max: float) -> torch.Tensor:
    """[4]: 1 / p_scale (1/m, x and y), then 1 / v_max twice (s/m): what the observation
    multiplies [pos, vel] by."""
    return torch.cat([1.0 / p_scale, p_scale.new_full((2,), 1.0 / v_max)])


def build_observation(pos: torch.Tensor, vel: torch.Tensor, history: torch.Tensor | None,
                      tiles: torch.Tensor, p_scale: torch.Tensor, v_max: float,
                      a_max: float, others_history: bool = False,
                      scale: torch.Tensor | None = None) -> torch.Tensor:
    """pos, vel [B, Q, 2] (m, m/s); history [B, Q, D, 2] m/s² or None; tiles [B, S_L·S_W]
    float (−1 to inspect, +1 done); p_scale [2] m; others_history: every quad's history,
    own first, in the cyclic order of the kinematics; scale: ``kinematics_scale(p_scale,
    v_max)`` if the caller keeps it (the ground station: three small tensor operations
    fewer per tick). Returns [B, Q, O] float.

    The own + others block of quad i is the window i … i+Q−1 of the doubled list of the
    world's [pos, vel] (cyclic order, as ``cyclic_others``). One concatenation, no strided
    writes (both are slow on CPU for tiny inner dimensions).
    """
    b, q, _ = pos.shape
    if scale is None:
        scale = kinematics_scale(p_scale, v_max)
    kin = torch.cat([pos, vel], dim=-1).mul_(scale)  # [B, Q, 4]
    parts = [torch.cat([kin, kin], dim=1).view(b, 8 * q).unfold(1, 4 * q, 4)[:, :q]]
    if history is not None and history.shape[2] > 0:
        h = (history * (1.0 / a_max)).view(b, q, -1)  # [B, Q, 2D]
        if others_history:
            n = h.shape[-1]
            h = torch.cat([h, h], dim=1).view(b, 2 * q * n).unfold(1, q * n, n)[:, :q]
        parts.append(h)
    parts.append(tiles.unsqueeze(1).expand(b, q, tiles.shape[-1]))
    return torch.cat(parts, dim=-1)
