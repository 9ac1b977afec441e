"""Mark the tiles touched by the working quads' segments of one step, for B worlds.

Two exact ways to apply the closed segment–tile rule of ``coverage.touch_scores``:

* dense: every tile against every segment, [S_L, S_W, Q, B] — best for small grids;
* windowed: each segment only against the tiles of its bounding box widened by one
  tile on each side (the one-tile margin absorbs rounding in locating the box), then
  scattered into the grid — best when that window is much smaller than the grid
  (24 x 12 tiles: about 4 x 5 candidates instead of 288).

Both score a tile with the same arithmetic, so they mark the same tiles (tested). The
window size is the largest over the batch (one ``.item()`` per axis per step).
Hand-written: TorchRL has nothing of this kind.
"""

from __future__ import annotations

import torch

from runway_rl.envs.coverage import touch_scores

_WINDOW_GAIN = 4  # windowed only if the grid has this many times more tiles than the window


def _window(lo: torch.Tensor, hi: torch.Tensor, edges: torch.Tensor):
    """First cell [*N] (long) and width (int) of the cells overlapping [lo, hi] [*N] m,
    widened by one cell each side and kept inside the grid."""
    n = edges.numel() - 1
    size = (edges[-1] - edges[0]) / n
    first = ((lo - edges[0]) / size).floor_().clamp_(0, n - 1).long() - 1
    last = ((hi - edges[0]) / size).floor_().clamp_(0, n - 1).long() + 1
    width = min(n, int((last - first).max()) + 1)
    return first.clamp_(0, n - width), width


def _gather(edges: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    return edges.index_select(0, index.view(-1)).view(index.shape)


def inspect_tiles(tiles: torch.Tensor, p0: torch.Tensor, p1: torch.Tensor,
                  edges_x: torch.Tensor, edges_y: torch.Tensor) -> torch.Tensor:
    """Set to 1, in place, the tiles touched by the segments p0 → p1; returns ``tiles``.

    tiles [B, S_L·S_W] float 0/1 (row-major over [S_L, S_W]); p0, p1 [2, Q, B] m (a
    failed quad's segment must lie outside the grid, e.g. shrunk to the park point);
    edges_x [S_L + 1], edges_y [S_W + 1] m.
    """
    b = tiles.shape[0]
    s_l, s_w = edges_x.numel() - 1, edges_y.numel() - 1
    q = p0.shape[1]
    # a window spans at least 3 cells per axis (the margins): small grids go dense at once
    nx = ny = None
    if min(3, s_l) * min(3, s_w) * _WINDOW_GAIN <= s_l * s_w:
        jx, nx = _window(torch.minimum(p0[0], p1[0]), torch.maximum(p0[0], p1[0]), edges_x)
        ky, ny = _window(torch.minimum(p0[1], p1[1]), torch.maximum(p0[1], p1[1]), edges_y)
    if nx is None or nx * ny * _WINDOW_GAIN > s_l * s_w:  # dense
        score = touch_scores(p0, p1, edges_x, edges_y)
        best = score.amax(dim=2) if q > 1 else score[:, :, 0]  # [S_L, S_W, B]
        touched = best.sign_().add_(1).clamp_(max=1).view(s_l * s_w, b)  # 1 where >= 0
        return torch.maximum(tiles, touched.t(), out=tiles)
    steps_x = torch.arange(nx + 1, device=tiles.device).view(-1, 1, 1)
    steps_y = torch.arange(ny + 1, device=tiles.device).view(-1, 1, 1)
    score = touch_scores(p0, p1, _gather(edges_x, jx + steps_x), _gather(edges_y, ky + steps_y))
    hit = score.sign_().add_(1).clamp_(max=1)  # [nx, ny, Q, B]
    # flat index of tile (j, k) of world w in tiles: w·S + j·S_W + k
    row = (jx * s_w + torch.arange(b, device=tiles.device) * (s_l * s_w)) + steps_x[:-1] * s_w
    flat = row.unsqueeze(1) + (ky + steps_y[:-1]).unsqueeze(0)  # [nx, ny, Q, B]
    tiles.view(-1).scatter_reduce_(0, flat.view(-1), hit.view(-1), reduce="amax")
    return tiles
