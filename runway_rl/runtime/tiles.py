"""The inspected-tile map kept from received positions, with the env's own coverage code.

Same state and rule as ``RunwayInspectionEnv``: tiles [1, S_L·S_W] float 0/1 (1 =
inspected or outside the area), marked by ``envs.inspection.inspect_tiles`` with the closed
segment from each working quad's position at the previous tick to its position now. A
quad that is not working (failed, or rejoining at this tick) contributes a segment shrunk
to the env's park point, outside the grid, as the env does for failed quads.
"""

from __future__ import annotations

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

    def mark(self, p0: torch.Tensor, p1: torch.Tensor, working) -> list[int]:
        """Mark the tiles touched by p0 -> p1 [Q, 2] m of the working quads (``working``:
        Q bools). Returns the flat indices (row-major over [S_L, S_W]) of the newly
        inspected tiles."""
        if not all(working):
            w = torch.tensor(list(working)).view(-1, 1)
            p0, p1 = torch.where(w, p0, self.park), torch.where(w, p1, self.park)
        if self.n_done >= self.n_cells:
            return []
        old = self.tiles.clone()
        inspect_tiles(self.tiles, transposed(p0.unsqueeze(0)), transposed(p1.unsqueeze(0)),
                      self.edges_x, self.edges_y)
        n_done = int(self.tiles.sum())
        if n_done == self.n_done:
            return []
        self.n_done = n_done
        return (self.tiles[0] > old[0]).nonzero().flatten().tolist()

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


__all__ = ["TileMap"]
