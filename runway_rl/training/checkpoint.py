"""Crash-safe checkpoints of a training run.

Layout under ``<run>/checkpoints/``: ``latest/`` (and ``previous/`` during a swap), each
holding ``state.pt`` (learner networks, targets and optimisers, exploration state,
counters, RNG states, resolved config), ``replay/`` (TorchRL ``ReplayBuffer.dumps``),
``demos/`` (the demonstrations' buffer, when the run has one) and a ``COMPLETE`` marker
written last. A new checkpoint is written to ``tmp/`` and swapped
in by renames, so a SIGKILL at any moment leaves a complete ``latest/`` or
``previous/``: a resumed run loses at most one checkpoint interval.
"""

from __future__ import annotations

import os
import random
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import torch

from runway_rl.training.checkpoint_marker import (  # noqa: F401  (also imported from here)
    MARKER,
    CheckpointError,
    find_checkpoint,
    load_counters,
)


def rng_state() -> dict:
    return {"torch": torch.get_rng_state(), "numpy": np.random.get_state(),
            "python": random.getstate()}


def set_rng_state(state: dict) -> None:
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])


def save_checkpoint(run_dir: str | Path, state: dict[str, Any], replay=None,
                    demos=None) -> Path:
    """Write ``state`` (+ the replay and demonstration buffers) atomically; returns the
    checkpoint dir."""
    root = Path(run_dir) / "checkpoints"
    tmp, latest, previous = root / "tmp", root / "latest", root / "previous"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    torch.save(state, tmp / "state.pt")
    if replay is not None:
        replay.dumps(tmp / "replay")
    if demos is not None:
        demos.dumps(tmp / "demos")
    (tmp / MARKER).write_text(str(state.get("counters", {})))
    _fsync_dir(tmp)
    if previous.exists():
        shutil.rmtree(previous)
    if latest.exists():
        os.replace(latest, previous)
    os.replace(tmp, latest)
    if previous.exists():
        shutil.rmtree(previous)
    return latest


def load_checkpoint(path: str | Path, replay=None, demos=None) -> dict[str, Any]:
    """Read a checkpoint (run dir or checkpoint dir); fills ``replay`` and ``demos``
    (buffers) when given."""
    ckpt = find_checkpoint(path)
    try:
        state = torch.load(ckpt / "state.pt", map_location="cpu", weights_only=False)
    except Exception as err:  # any unpickling failure means corrupt
        raise CheckpointError(f"checkpoint {ckpt / 'state.pt'} is unreadable "
                              f"({type(err).__name__}: {err}); nothing was overwritten") from err
    if not isinstance(state, dict) or "counters" not in state:
        raise CheckpointError(f"checkpoint {ckpt / 'state.pt'} has no training state")
    if replay is not None and state["counters"].get("replay_size", 1) > 0:
        if not (ckpt / "replay").exists():
            raise CheckpointError(f"checkpoint {ckpt} has no replay buffer")
        try:
            replay.loads(ckpt / "replay")
        except Exception as err:
            raise CheckpointError(f"replay buffer in {ckpt / 'replay'} is unreadable "
                                  f"({type(err).__name__}: {err})") from err
    if demos is not None:
        if not (ckpt / "demos").exists():
            raise CheckpointError(f"checkpoint {ckpt} has no demonstration buffer (was the "
                                  "run started with demos=none?)")
        try:
            demos.loads(ckpt / "demos")
        except Exception as err:
            raise CheckpointError(f"demonstration buffer in {ckpt / 'demos'} is unreadable "
                                  f"({type(err).__name__}: {err})") from err
    return state


def _fsync_dir(path: Path) -> None:
    for f in path.iterdir():
        if f.is_file():
            with open(f, "rb") as fh:
                os.fsync(fh.fileno())
