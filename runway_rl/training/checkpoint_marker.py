"""Where a run's newest complete checkpoint is, and its counters, read from the marker file
that a checkpoint writes last (``checkpoint.py``). No torch: ``resume=`` checks a run
directory before the training's imports.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

MARKER = "COMPLETE"


class CheckpointError(RuntimeError):
    """A checkpoint is missing or unreadable (nothing was overwritten)."""


def find_checkpoint(path: str | Path) -> Path:
    """The newest complete checkpoint dir for a run dir or a checkpoint dir."""
    path = Path(path)
    if not path.exists():
        raise CheckpointError(f"no such run or checkpoint: {path}")
    if (path / MARKER).exists():
        return path
    for name in ("latest", "previous"):
        cand = path / "checkpoints" / name
        if (cand / MARKER).exists():
            return cand
    raise CheckpointError(f"no complete checkpoint under {path} "
                          f"(expected {path}/checkpoints/latest/{MARKER})")


def load_counters(path: str | Path) -> dict[str, Any]:
    """The counters of the newest complete checkpoint, read from its marker (cheap: the
    state and replay are not loaded); {} when the marker holds none."""
    import ast

    try:
        found = ast.literal_eval((find_checkpoint(path) / MARKER).read_text())
    except (ValueError, SyntaxError):
        return {}
    return found if isinstance(found, dict) else {}


__all__ = ["MARKER", "CheckpointError", "find_checkpoint", "load_counters"]
