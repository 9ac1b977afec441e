"""The inspected-tile map kept from received positions, with the env's own coverage rule.

Same state and rule as ``RunwayInspectionEnv``: tiles [1, S_L·S_W] float 0/1 (1 =
inspected or outside the area), marked where the closed segment from each working quad's
position at the previous tick to its position now touches a tile. A quad that is not
working (failed, or rejoining at this tick) sweeps nothing (the env shrinks a failed quad's
segment to its park point, outside the grid).

A quad moves ~1 m per tick over tiles of 0.5-15 m that it inspected on entering them, so
``mark`` first lists, in plain Python floats, the tiles still to inspect that meet a
working quad's segment's bounding box, widened by a thousandth of a tile (far above float32
rounding): most ticks there is none. Exact: a touched tile always meets the segment's
bounding box (the separating-axis test's first two axes). It tests those few tiles with
``envs.coverage.segment_touches_tile``, the env's rule in scalars (the same decision to the
bit as the env's ``inspect_tiles``, tested), instead of the ~25 tensor operations of
``inspect_tiles`` for one world (0.2-0.6 ms at 5 Hz). A non-finite or huge (> 1e9 m)
position goes to ``inspect_tiles`` itself.
"""

from __future__ import annotations

import math

import torch

from runway_rl.envs.coverage import segment_touches_tile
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
        self.signed = self.tiles * 2 - 1  # the same as the observation holds them: −1 / +1
        self.n_done = int(self.tiles.sum())  # tiles at 1 (inspected or outside the area)
        self._done = self.tiles[0].bool().tolist()  # the same, as Python bools
        # per axis: first edge (m), tile size (m), tiles (the env's edges are uniform)
        self._axes = [(float(e[0]), float(e[-1] - e[0]) / (e.numel() - 1), e.numel() - 1)
                      for e in (self.edges_x.double(), self.edges_y.double())]
        self._ex, self._ey = self.edges_x.tolist(), self.edges_y.tolist()  # m, exact values
        self._dtype = self.edges_x.dtype
        self.skipped = 0  # marks that found no tile to inspect in any bounding box
        self.fallbacks = 0  # marks left to the env's test (a non-finite or huge position)

    def mark(self, p0: torch.Tensor, p1: torch.Tensor, working) -> list[int]:
        """Mark the tiles touched by p0 -> p1 [Q, 2] m of the working quads (``working``:
        Q bools). Returns the flat indices (row-major over [S_L, S_W]) of the newly
        inspected tiles, ascending."""
        if self.n_done >= self.n_cells:
            return []
        new, tested = self.touched(p0, p1, working)
        if new is None:  # unsure: the env's test on the whole grid
            self.fallbacks += 1
            return self._mark_with_env(p0, p1, working)
        if not new:
            self.skipped += not tested
            return []
        done, row, signed = self._done, self.tiles[0], self.signed[0]
        for i in new:
            done[i] = True
            row[i] = signed[i] = 1.0
        self.n_done += len(new)
        return new

    def touched(self, p0: torch.Tensor, p1: torch.Tensor,
                working) -> tuple[list[int] | None, bool]:
        """(Flat indices, ascending, of the tiles still to inspect that a working quad's
        segment p0 -> p1 [Q, 2] m touches, or None if unsure: a non-finite or huge
        position; whether some such tile met a segment's bounding box). Marks nothing."""
        (x0, sx, nx), (y0, sy, ny) = self._axes
        s_w, done, ex, ey = ny, self._done, self._ex, self._ey
        dtype = self._dtype if p0.dtype == self._dtype else torch.promote_types(p0.dtype,
                                                                                self._dtype)
        found: set[int] = set()
        tested = False
        for (ax, ay), (bx, by), ok in zip(p0.tolist(), p1.tolist(), working, strict=True):
            if not ok:
                continue
            if not max(abs(ax), abs(ay), abs(bx), abs(by)) <= _HUGE:  # NaN too
                return None, tested
            cols = _cells(min(ax, bx), max(ax, bx), x0, sx, nx)
            rows = _cells(min(ay, by), max(ay, by), y0, sy, ny)
            for j in cols:
                for k in rows:
                    i = j * s_w + k
                    if done[i] or i in found:
                        continue
                    tested = True
                    if segment_touches_tile(ax, ay, bx, by, ex[j], ex[j + 1], ey[k], ey[k + 1],
                                            dtype):
                        found.add(i)
        return sorted(found), tested

    def _mark_with_env(self, p0: torch.Tensor, p1: torch.Tensor, working) -> list[int]:
        """``mark`` by the env's ``inspect_tiles`` on every tile (a quad not working is shrunk
        to the park point, as the env does)."""
        if not all(working):
            w = torch.tensor(list(working)).view(-1, 1)
            p0, p1 = torch.where(w, p0, self.park), torch.where(w, p1, self.park)
        inspect_tiles(self.tiles, transposed(p0.unsqueeze(0)), transposed(p1.unsqueeze(0)),
                      self.edges_x, self.edges_y)
        done = self._done
        new = [i for i, v in enumerate(self.tiles[0].tolist()) if v and not done[i]]
        for i in new:
            done[i] = True
        self.n_done += len(new)
        self.signed = self.tiles * 2 - 1
        return new

    def warm(self, pos: torch.Tensor) -> None:
        """Run the tile test at pos [Q, 2] m without marking anything: its code and data are
        then in the caches for the next ``mark``."""
        self.touched(pos, pos, [True] * pos.shape[0])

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
_HUGE = 1e9  # m: positions beyond go to the env's test (the scalar rule holds below ~1e12 m)


def _cells(lo: float, hi: float, first: float, size: float, n: int) -> range:
    """Indices of the tiles [first + j·size, first + (j+1)·size] that may meet [lo, hi] m
    (finite; widened by ``_SLACK`` tiles each side, kept inside 0..n−1; empty if none)."""
    u, v = (lo - first) / size - _SLACK, (hi - first) / size + _SLACK
    return range(max(0, math.floor(u)), min(n - 1, math.floor(v)) + 1)


__all__ = ["TileMap"]
