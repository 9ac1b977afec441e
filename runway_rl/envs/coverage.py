"""Which tiles a straight flight segment touches (the authors' inspection rule).

A tile counts as inspected when the closed segment from a quad's position before a
step to its position after it touches the closed tile rectangle (boundary included).

The test is the separating-axis theorem, which for a segment and an axis-aligned
rectangle has three candidate axes: x, y (the two bounding boxes must overlap) and the
segment's normal (the rectangle's corners must not all lie strictly on one side of the
segment's line). Every quantity is separable per axis — computed for the S_L + 1 x-edges
and the S_W + 1 y-edges — and only the last combination is [S_L, S_W, ...]: a handful of
float ops, no division, no special case for a quad at rest (it reduces to "the point
lies in the closed tile"). Hand-written: TorchRL has no geometry of this kind.

Layout: the hot path works "axis first, world last" (positions [2, Q, B]) so that every
broadcast runs along the contiguous world dimension; ``segment_hits`` wraps it for
positions [..., 2].
"""

from __future__ import annotations

import numpy as np
import torch

# stands in for ±inf in the folded bounding-box test: far above any |Δ · (edge − p)|
# (m², valid while coordinates stay below ~1e12 m) and far below float32 overflow
_BIG = 1e30


def _outside_penalty(lo: torch.Tensor, hi: torch.Tensor, edges: torch.Tensor) -> torch.Tensor:
    """0 where the closed range [lo, hi] [*N] meets slab [edges[i], edges[i+1]], else −BIG.

    Float ops only (comparisons to bool and torch.where are slow on CPU). Returns [S, *N].
    """
    gap = torch.minimum(edges[1:] - lo, hi - edges[:-1])  # >= 0 iff they overlap
    return gap.sign_().clamp_(max=0).mul_(_BIG)  # sign(−0.0) = −0.0 counts as overlap


def touch_scores(p0: torch.Tensor, p1: torch.Tensor, edges_x: torch.Tensor,
                 edges_y: torch.Tensor) -> torch.Tensor:
    """Touch score of each segment p0 → p1 against each tile: >= 0 iff they touch.

    p0, p1: [2, *N] m (x row, y row; N e.g. (Q, B)). edges_x [S_L + 1] and edges_y
    [S_W + 1] m, shared by all segments — or [S_L + 1, *N] / [S_W + 1, *N], a window of
    consecutive edges per segment. Returns float [S_L, S_W, *N] (m², only its sign
    matters).
    """
    x0, y0, x1, y1 = p0[0], p0[1], p1[0], p1[1]
    col = (-1,) + (1,) * x0.dim()
    ex = edges_x.view(col) if edges_x.dim() == 1 else edges_x
    ey = edges_y.view(col) if edges_y.dim() == 1 else edges_y
    # corner c = (ex_a, ey_b) lies on the side s = dx·(ey_b − y0) − dy·(ex_a − x0)
    # of the segment's line: s = ay_b − bx_a with per-axis terms
    bx = (ex - x0) * (y1 - y0)  # [S_L + 1, *N]
    ay = (ey - y0) * (x1 - x0)  # [S_W + 1, *N]
    bx_lo, bx_hi = torch.minimum(bx[:-1], bx[1:]), torch.maximum(bx[:-1], bx[1:])
    ay_lo, ay_hi = torch.minimum(ay[:-1], ay[1:]), torch.maximum(ay[:-1], ay[1:])
    # the closed bounding boxes must overlap: fold a miss in as bx_hi − BIG (ay_lo + BIG)
    bx_hi += _outside_penalty(torch.minimum(x0, x1), torch.maximum(x0, x1), ex)
    ay_lo -= _outside_penalty(torch.minimum(y0, y1), torch.maximum(y0, y1), ey)
    # not all corners strictly on one side: min_c s <= 0 <= max_c s
    score = bx_hi.unsqueeze(1) - ay_lo.unsqueeze(0)  # −(min_c s)
    return torch.minimum(score, ay_hi.unsqueeze(0) - bx_lo.unsqueeze(1), out=score)


def _round_to(dtype: torch.dtype):
    """Rounds a Python float to ``dtype`` (float32: a numpy float32 scalar, whose arithmetic
    rounds each operation as torch's float32 kernels do)."""
    if dtype == torch.float32:
        return np.float32
    if dtype == torch.float64:
        return float
    raise TypeError(f"segment_touches_tile: dtype must be float32 or float64 (got {dtype})")


def segment_touches_tile(x0: float, y0: float, x1: float, y1: float, ex0: float, ex1: float,
                         ey0: float, ey1: float, dtype: torch.dtype = torch.float32) -> bool:
    """``touch_scores``' rule for one segment (x0, y0) → (x1, y1) and one tile [ex0, ex1] x
    [ey0, ey1] (m), in Python scalars: True iff ``touch_scores`` scores them >= 0.

    For the ground station, which tests a handful of tiles per tick and would otherwise pay
    ~25 tensor operations for them. Bit for bit the same decision (tested against
    ``touch_scores`` on segments that end on edges and corners): the inputs must be finite
    values of ``dtype`` with magnitudes below ~1e12 m (as ``touch_scores``' own); every
    product is rounded to ``dtype`` as torch rounds it (one exact double operation then one
    rounding to float32 is float32's own result), and a difference's sign is its operands'
    order, so the bounding-box terms and the final ``min_c s <= 0 <= max_c s`` are
    comparisons.
    """
    if not (ex0 <= max(x0, x1) and min(x0, x1) <= ex1
            and ey0 <= max(y0, y1) and min(y0, y1) <= ey1):
        return False
    r = _round_to(dtype)
    dx, dy = r(x1 - x0), r(y1 - y0)
    b0, b1 = r(r(ex0 - x0) * dy), r(r(ex1 - x0) * dy)  # bx at the tile's two x-edges
    a0, a1 = r(r(ey0 - y0) * dx), r(r(ey1 - y0) * dx)  # ay at its two y-edges
    return max(b0, b1) >= min(a0, a1) and max(a0, a1) >= min(b0, b1)


def segment_hits(p0: torch.Tensor, p1: torch.Tensor, edges_x: torch.Tensor,
                 edges_y: torch.Tensor) -> torch.Tensor:
    """Tiles touched by the segments p0 → p1.

    p0, p1: [..., 2] m. edges_x [S_L + 1], edges_y [S_W + 1] m.
    Returns bool [..., S_L, S_W].
    """
    score = touch_scores(p0.movedim(-1, 0), p1.movedim(-1, 0), edges_x, edges_y)
    return (score >= 0).movedim((0, 1), (-2, -1)).contiguous()


def over_area(pos: torch.Tensor, edges_x: torch.Tensor, edges_y: torch.Tensor,
              mask: torch.Tensor) -> torch.Tensor:
    """Whether pos [..., 2] m lies in the closed union of the tiles of mask [S_L, S_W].

    A point on an edge between an existing and a missing tile is over the area, as is a
    point on the outer boundary. Returns bool [...].
    """
    x, y = pos[..., 0].unsqueeze(0), pos[..., 1].unsqueeze(0)
    ex = edges_x.view((-1,) + (1,) * (x.dim() - 1))
    ey = edges_y.view((-1,) + (1,) * (y.dim() - 1))
    in_col = ((x >= ex[:-1]) & (x <= ex[1:])).to(pos.dtype)  # [S_L, ...]
    in_row = ((y >= ey[:-1]) & (y <= ey[1:])).to(pos.dtype)  # [S_W, ...]
    # number of existing tiles containing the point: in_colᵀ · mask · in_row
    n_w = in_row.shape[0]
    per_row = mask.to(pos.dtype).t() @ in_col.reshape(in_col.shape[0], -1)  # [S_W, prod(...)]
    return (per_row.view(n_w, *x.shape[1:]) * in_row).sum(0) > 0
