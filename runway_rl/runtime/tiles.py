"""The inspected-tile map kept from received positions, with the env's own coverage code.

Same state and rule as ``RunwayInspectionEnv``: tiles [1, S_L·S_W] float 0/1 (1 =
inspected or outside the area), marked by ``envs.inspection.inspect_tiles`` with the closed
segment from each working quad's position at the previous tick to its position now. A
quad that is not working (failed, or rejoining at this tick) contributes a segment shrunk
to the env's park point, outside the grid, as the env does for failed quads.

Most ticks inspect nothing new (a quad moves ~1 m per tick over tiles of 0.5-15 m that it
inspected on entering them), so ``mark`` first asks, in plain Python floats, whether any
tile still to inspect meets a working quad's segment's bounding box, widened by a thousandth
of a tile (far above float32 rounding); only then does it run the env's test. Exact: a
touched tile always meets the segment's bounding box (the separating-axis test's first two
axes), so a skip changes nothing.
"""

from __future__ import annotations

import math

import torch

from runway_rl.envs.inspection import inspect_tiles
from runway_rl.envs.runway_env import RunwayInspectionEnv
from runway_rl.envs.state import transposed


class TileMap:
    """Tile state of one world from the quads' segments (see module docstring)."""

    def __init__(self, env: RunwayInspectionEnv):
        """Edges, mask and park point of ``env``; nothing inspected yet."""
        self.edges_x, self.edges_y = env.edges_x, env.edges_y
        self.mask = env.mask  # [S_L, S_W] bool
        self.park = env.park  # [2] m
        self.shape = tuple(env.mask.shape)
        self.n_cells = self.shape[0] * self.shape[1]
        self.tiles = (~env.mask).to(env.edges_x.dtype).reshape(1, -1).clone()
        self.n_done = int(self.tiles.sum())  # tiles at 1 (inspected or outside the area)
        self._done = self.tiles[0].bool().tolist()  # the same, as Python bools
        # per axis: first edge (m), tile size (m), tiles (the env's edges are uniform)
        self._axes = [(float(e[0]), float(e[-1] - e[0]) / (e.numel() - 1), e.numel() - 1)
                      for e in (self.edges_x.double(), self.edges_y.double())]
        self.skipped = 0  # marks that the bounding-box check answered alone

    def mark(self, p0: torch.Tensor, p1: torch.Tensor, working) -> list[int]:
        """Mark the tiles touched by p0 -> p1 [Q, 2] m of the working quads (``working``:
        Q bools). Returns the flat indices (row-major over [S_L, S_W]) of the newly
        inspected tiles."""
        if not all(working):
            w = torch.tensor(list(working)).view(-1, 1)
            p0, p1 = torch.where(w, p0, self.park), torch.where(w, p1, self.park)
        if self.n_done >= self.n_cells:
            return []
        if not self.may_inspect(p0, p1, working):
            self.skipped += 1
            return []
        inspect_tiles(self.tiles, transposed(p0.unsqueeze(0)), transposed(p1.unsqueeze(0)),
                      self.edges_x, self.edges_y)
        done = self._done
        new = [i for i, v in enumerate(self.tiles[0].tolist()) if v and not done[i]]
        for i in new:
            done[i] = True
        self.n_done += len(new)
        return new

    def may_inspect(self, p0: torch.Tensor, p1: torch.Tensor, working) -> bool:
        """Whether a tile still to inspect meets the widened bounding box of a working
        quad's segment p0 -> p1 [Q, 2] m (see module docstring); True if unsure (a
        non-finite position)."""
        (x0, sx, nx), (y0, sy, ny) = self._axes
        s_w, done = ny, self._done
        for (ax, ay), (bx, by), ok in zip(p0.tolist(), p1.tolist(), working, strict=True):
            if not ok:
                continue
            cols = _cells(min(ax, bx), max(ax, bx), x0, sx, nx)
            rows = _cells(min(ay, by), max(ay, by), y0, sy, ny)
            if cols is None or rows is None:
                return True
            if any(not done[j * s_w + k] for j in cols for k in rows):
                return True
        return False

    def warm(self, pos: torch.Tensor) -> None:
        """Run the tile test at pos [Q, 2] m on a scratch copy (no effect on the map): its
        code and data are then in the caches for the next ``mark``."""
        p = transposed(pos.unsqueeze(0))
        inspect_tiles(self.tiles.clone(), p, p, self.edges_x, self.edges_y)

    @property
    def inspected(self) -> torch.Tensor:
        """[1, S_L, S_W] bool, as the env's "inspected" (outside tiles count as done)."""
        return self.tiles.bool().view(1, *self.shape)

    @property
    def done(self) -> bool:
        return self.n_done >= self.n_cells

    @property
    def n_left(self) -> int:
        return self.n_cells - self.n_done


_SLACK = 1e-3  # tiles: widening of the bounding-box check (float32 rounding is ~1e-6 of it)


def _cells(lo: float, hi: float, first: float, size: float, n: int) -> range | None:
    """Indices of the tiles [first + j·size, first + (j+1)·size] that may meet [lo, hi] m
    (widened by ``_SLACK`` tiles each side, kept inside 0..n−1; empty if none); None if
    lo or hi is not finite."""
    u, v = (lo - first) / size - _SLACK, (hi - first) / size + _SLACK
    if not (math.isfinite(u) and math.isfinite(v)):
        return None
    return range(max(0, math.floor(u)), min(n - 1, math.floor(v)) + 1)


__all__ = ["TileMap"]
