"""Which tiles a straight flight segment touches (the authors' inspection rule).

A tile counts as inspected when the closed segment from a quad's position before a
step to its position after it touches the closed tile rectangle (boundary included).
The test is Liang–Barsky clipping, separable per axis: the parameter interval
t ∈ [0, 1] during which the segment lies in a tile's x-range is computed for the
tiles_long x-ranges, the same for the tiles_wide y-ranges, and the segment touches
tile [j, k] iff the two intervals overlap. Cost O(B·Q·(S_L + S_W + S_L·S_W)), no loop.
"""

from __future__ import annotations

import torch


def _axis_interval(p0: torch.Tensor, d: torch.Tensor, edges: torch.Tensor):
    """Entry/exit parameters of p0 + t·d in each slab [edges[i], edges[i+1]].

    p0, d: [...] (one axis, m); edges: [S + 1] m. Returns (t_in, t_out), each [..., S],
    clipped to [0, 1]; an empty intersection has t_in > t_out.
    """
    lo, hi = edges[:-1], edges[1:]
    p0 = p0.unsqueeze(-1)
    d = d.unsqueeze(-1)
    moving = d != 0
    safe_d = torch.where(moving, d, torch.ones_like(d))
    ta = (lo - p0) / safe_d
    tb = (hi - p0) / safe_d
    t_in = torch.minimum(ta, tb).clamp_min(0.0)
    t_out = torch.maximum(ta, tb).clamp_max(1.0)
    inside = (p0 >= lo) & (p0 <= hi)
    t_in = torch.where(moving, t_in, torch.where(inside, 0.0, 2.0))
    t_out = torch.where(moving, t_out, torch.where(inside, 1.0, -1.0))
    return t_in, t_out


def segment_hits(p0: torch.Tensor, p1: torch.Tensor, edges_x: torch.Tensor,
                 edges_y: torch.Tensor) -> torch.Tensor:
    """Tiles touched by the segments p0 → p1.

    p0, p1: [..., 2] m. edges_x [S_L + 1], edges_y [S_W + 1] m.
    Returns bool [..., S_L, S_W].
    """
    d = p1 - p0
    xin, xout = _axis_interval(p0[..., 0], d[..., 0], edges_x)
    yin, yout = _axis_interval(p0[..., 1], d[..., 1], edges_y)
    t_in = torch.maximum(xin.unsqueeze(-1), yin.unsqueeze(-2))
    t_out = torch.minimum(xout.unsqueeze(-1), yout.unsqueeze(-2))
    return t_in <= t_out


def tile_index(pos: torch.Tensor, edges_x: torch.Tensor, edges_y: torch.Tensor):
    """Tile indices (j, k) containing pos [..., 2] m, and whether pos is over the grid."""
    lx = edges_x[1] - edges_x[0]
    ly = edges_y[1] - edges_y[0]
    j = torch.floor((pos[..., 0] - edges_x[0]) / lx).long()
    k = torch.floor((pos[..., 1] - edges_y[0]) / ly).long()
    nl, nw = edges_x.numel() - 1, edges_y.numel() - 1
    # a point on the far edge belongs to the last tile
    j = torch.where(pos[..., 0] == edges_x[-1], nl - 1, j)
    k = torch.where(pos[..., 1] == edges_y[-1], nw - 1, k)
    on_grid = (j >= 0) & (j < nl) & (k >= 0) & (k < nw)
    return j.clamp(0, nl - 1), k.clamp(0, nw - 1), on_grid


def over_area(pos: torch.Tensor, edges_x: torch.Tensor, edges_y: torch.Tensor,
              mask: torch.Tensor) -> torch.Tensor:
    """Whether pos [..., 2] m lies over an existing tile of mask [S_L, S_W]. Bool [...]."""
    j, k, on_grid = tile_index(pos, edges_x, edges_y)
    return on_grid & mask[j, k]
