"""Tile geometry: which tiles exist (shape masks) and where their edges lie.

Tile [j, k] spans x in [-L/2 + j·lx, -L/2 + (j+1)·lx] and y in [-W/2 + k·ly, -W/2 + (k+1)·ly]
(m), with lx = L / tiles_long and ly = W / tiles_wide.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import torch


def shape_mask(shape: Any, tiles_long: int, tiles_wide: int) -> list[list[bool]]:
    """Boolean mask [tiles_long][tiles_wide] for a named shape or an explicit mask.

    "rect": every tile. "C": the middle half of the length is cut away on the +y half
    (a C opening towards +y). "L": the quadrant x > 0, y > 0 is cut away.
    """
    if isinstance(shape, str):
        nl, nw = tiles_long, tiles_wide
        if shape == "rect":
            return [[True] * nw for _ in range(nl)]
        if shape == "C":
            if nl < 3 or nw < 2:
                raise ValueError(f"'C' needs at least 3x2 tiles (got {nl}x{nw})")
            arm = max(1, nl // 4)
            return [[not (arm <= j < nl - arm and k >= nw // 2) for k in range(nw)]
                    for j in range(nl)]
        if shape == "L":
            if nl < 2 or nw < 2:
                raise ValueError(f"'L' needs at least 2x2 tiles (got {nl}x{nw})")
            return [[not (j >= nl // 2 and k >= nw // 2) for k in range(nw)]
                    for j in range(nl)]
        raise ValueError(f"must be 'rect', 'C', 'L' or a boolean mask (got {shape!r})")
    try:
        rows = [[bool(v) for v in row] for row in shape]
    except TypeError:
        raise ValueError(f"must be 'rect', 'C', 'L' or a boolean mask (got {shape!r})") from None
    if len(rows) != tiles_long or any(len(r) != tiles_wide for r in rows):
        raise ValueError(
            f"mask must have shape [tiles_long={tiles_long}, tiles_wide={tiles_wide}] "
            f"(got {len(rows)} rows of lengths {sorted({len(r) for r in rows})})")
    if not any(any(r) for r in rows):
        raise ValueError("mask has no tile (every entry is False)")
    return rows


def tile_edges(length: float, width: float, tiles_long: int, tiles_wide: int,
               dtype: torch.dtype | None = None, device=None):
    """Tile edges along x [tiles_long + 1] and y [tiles_wide + 1], in m (dtype default
    float64). torch is imported here: the shape masks, which every config checks, need none."""
    import torch

    dtype = torch.float64 if dtype is None else dtype
    ex = torch.linspace(-length / 2, length / 2, tiles_long + 1, dtype=dtype, device=device)
    ey = torch.linspace(-width / 2, width / 2, tiles_wide + 1, dtype=dtype, device=device)
    return ex, ey
