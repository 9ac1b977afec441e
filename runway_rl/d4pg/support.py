"""The critic's value support: [v_min, v_max] from the task's tile count. Plain Python, so
a config's ``algo.v_*`` is checked before torch loads."""

from __future__ import annotations


def support_bounds(n_tiles: int, v_margin: float = 0.0, v_min: float | None = None,
                   v_max: float | None = None) -> tuple[float, float]:
    """Support [v_min, v_max] of the critic: by default [−v_margin, n_tiles].

    The undiscounted return of an episode is at most the number of existing tiles
    (``env.n_tiles``: it follows the grid and its shape, 288 for 24 x 12); proximity and
    off-area penalties push it slightly below 0, hence the configurable margin.
    Explicit ``v_min`` / ``v_max`` override the defaults (Hydra ``null`` = default).
    """
    if not isinstance(n_tiles, int) or n_tiles < 1:
        raise ValueError(f"n_tiles must be an integer >= 1 (got {n_tiles!r})")
    if not v_margin >= 0:
        raise ValueError(f"v_margin must be >= 0 (got {v_margin!r})")
    lo = -float(v_margin) if v_min is None else float(v_min)
    hi = float(n_tiles) if v_max is None else float(v_max)
    if not lo < hi:
        raise ValueError(f"v_min must be < v_max (got v_min={lo}, v_max={hi})")
    return lo, hi


__all__ = ["support_bounds"]
