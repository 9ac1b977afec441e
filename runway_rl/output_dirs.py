"""A fresh output directory per process: ``${new_dir:PATH}`` in conf/'s ``hydra.run.dir``.

Hydra names a run's directory after the second it started (``outputs/NAME/DATE_TIME``), so
two runs started in the same second (a script that launches two seeds, two shells) would
write into one directory: their checkpoints, curves and exported policy mixed, the last
writer's kept. ``new_dir(PATH)`` creates ``PATH``, or if it exists ``PATH_1``, ``PATH_2``, …,
the first it can create: ``os.mkdir`` is atomic, so each process gets a directory of its own,
and an existing directory is never reused. The answer is memoised per process and path
(Hydra may resolve its run directory more than once).
"""

from __future__ import annotations

import os

_CLAIMED: dict[str, str] = {}


def new_dir(path: str) -> str:
    """``path`` or ``path_K`` (K = 1, 2, …): the first that did not exist, created now."""
    path = str(path)
    if path not in _CLAIMED:
        parent = os.path.dirname(path)
        if parent:
            os.makedirs(parent, exist_ok=True)
        k = 0
        while True:
            candidate = path if k == 0 else f"{path}_{k}"
            try:
                os.mkdir(candidate)
            except FileExistsError:
                k += 1
                continue
            _CLAIMED[path] = candidate
            break
    return _CLAIMED[path]


__all__ = ["new_dir"]
