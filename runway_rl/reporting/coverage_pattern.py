"""How a team shares the area: the degenerate-sweep check of the swarm study.

The paper's swarms learned a degenerate left-right sweep: the quads fly back and forth
along the runway's length, each over most of it, instead of dividing it. For one world's
flight, ``path_metrics`` measures, as means over the quads:

* ``along_share`` — Σ|Δx| / Σ(|Δx| + |Δy|) over the quad's live steps: 1 when it flies
  only along the length (x), 0 only across the width (y);
* ``column_share`` — share of the S_L tile columns (along the length) the quad is over at
  some step (inside the area's rectangle); ``row_share`` the same for the S_W rows;
* ``overlap`` — mean number of quads that are over each column: Q · column_share (1 when
  the quads split the length into disjoint stripes, Q when each covers all of it).

``is_degenerate_sweep``: every quad, on average, is over at least 3/4 of the columns
while flying mostly along the length — the length is not divided. The planner's balanced
stripes give column_share ≈ 1/Q plus the columns crossed on the way in.
"""

from __future__ import annotations

import math

import torch

DEGENERATE_COLUMN_SHARE = 0.75
DEGENERATE_ALONG_SHARE = 0.5


def path_metrics(positions: torch.Tensor, alive: torch.Tensor, edges_x: torch.Tensor,
                 edges_y: torch.Tensor) -> dict[str, float]:
    """Metrics (module docstring) of one world: positions [T+1, Q, 2] m, alive [T+1, Q]
    bool, tile edges along the length edges_x [S_L+1] m and across edges_y [S_W+1] m."""
    pos, live = positions.double(), alive.bool()
    step = (pos[1:] - pos[:-1]).abs() * (live[1:] & live[:-1]).unsqueeze(-1)  # [T, Q, 2]
    moved = step.sum(0)  # [Q, 2]
    total = moved.sum(-1)
    along = torch.where(total > 0, moved[:, 0] / total.clamp_min(1e-12), torch.nan)
    ex, ey = edges_x.double(), edges_y.double()
    x, y = pos[..., 0], pos[..., 1]
    inside = live & (x >= ex[0]) & (x <= ex[-1]) & (y >= ey[0]) & (y <= ey[-1])
    col = (torch.searchsorted(ex, x.contiguous(), right=True) - 1).clamp(0, len(ex) - 2)
    row = (torch.searchsorted(ey, y.contiguous(), right=True) - 1).clamp(0, len(ey) - 2)
    n_q = pos.shape[1]
    cols = torch.zeros(n_q, len(ex) - 1, dtype=torch.bool)
    rows = torch.zeros(n_q, len(ey) - 1, dtype=torch.bool)
    for q in range(n_q):
        cols[q, col[inside[:, q], q]] = True
        rows[q, row[inside[:, q], q]] = True
    column_share = cols.double().mean(-1)
    return {"along_share": _mean(along), "column_share": _mean(column_share),
            "row_share": _mean(rows.double().mean(-1)),
            "overlap": float(cols.double().sum(0).mean())}


def flight_metrics(flight) -> dict[str, float]:
    """``path_metrics`` of a ``record.Flight``, each world cut at its solve time (whole
    flight when unsolved), averaged over the worlds; plus ``n_worlds``, ``n_agents``."""
    dt = flight.env.cfg.dt
    per = []
    for w in range(flight.positions.shape[1]):
        t = float(flight.done_time[w])
        end = flight.positions.shape[0] if math.isnan(t) else round(t / dt) + 1
        per.append(path_metrics(flight.positions[:end, w], flight.alive[:end, w],
                                flight.env.edges_x, flight.env.edges_y))
    out = {k: _mean(torch.tensor([m[k] for m in per])) for k in per[0]}
    out.update(n_worlds=len(per), n_agents=int(flight.positions.shape[2]))
    return out


def is_degenerate_sweep(metrics: dict[str, float]) -> bool:
    """Whether the quads sweep the whole length each instead of dividing it."""
    return (metrics["column_share"] >= DEGENERATE_COLUMN_SHARE
            and metrics["along_share"] >= DEGENERATE_ALONG_SHARE)


def _mean(t: torch.Tensor) -> float:
    t = t[~t.isnan()]
    return float(t.mean()) if t.numel() else math.nan


__all__ = ["flight_metrics", "is_degenerate_sweep", "path_metrics"]
