"""Replay buffer factory: TorchRL's prioritised (Schaul et al. 2016) or uniform replay.

Items are flat per-agent n-step transitions [N] (``transitions.py``). Prioritised
replay samples item i with probability (|td_error_i| + eps)^alpha / sum, adds
"priority_weight" [N] = (p_i / p_min)^(−beta) and "index" [N] to each sample;
``buffer.update_tensordict_priority(sample)`` reads the loss's "td_error" [N] back.
Checkpoint with ``buffer.dumps(path)`` / ``buffer.loads(path)``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import torch
from torchrl.data import (
    LazyMemmapStorage,
    PrioritizedSampler,
    RandomSampler,
    TensorDictPrioritizedReplayBuffer,
    TensorDictReplayBuffer,
)

from runway_rl.d4pg.gather_storage import GatherTensorStorage

STORAGES = ("tensor", "memmap")


def make_replay_buffer(capacity: int = 1_000_000, batch_size: int = 256,
                       prioritized: bool = True, alpha: float = 0.6, beta: float = 0.4,
                       eps: float = 1e-5, storage: str = "tensor", scratch_dir=None,
                       device="cpu", generator: torch.Generator | None = None,
                       clear_scratch: bool = False) -> TensorDictReplayBuffer:
    """A ``TensorDictPrioritizedReplayBuffer`` (``prioritized=True``) or a uniform
    ``TensorDictReplayBuffer`` on ``GatherTensorStorage`` ("tensor", in RAM: TorchRL's
    ``LazyTensorStorage`` with faster batch reads) or
    ``LazyMemmapStorage`` ("memmap", files under ``scratch_dir``) of ``capacity`` items.

    ``scratch_dir`` must be empty or absent: TorchRL's memmap storage refuses to reuse
    existing files (a second buffer on the same folder, or the leftovers of a killed run
    being resumed, fail on the first write). ``clear_scratch=True`` deletes the folder's
    contents first; its content is redundant with a ``dumps`` checkpoint.

    Sampling draws from ``generator`` when given; otherwise TorchRL's prioritised sampler
    draws from NumPy's global RNG (``np.random``) and the uniform one from torch's: seed
    (and checkpoint) those.
    """
    if not isinstance(capacity, int) or capacity < 1:
        raise ValueError(f"capacity must be an integer >= 1 (got {capacity!r})")
    if not isinstance(batch_size, int) or batch_size < 1:
        raise ValueError(f"batch_size must be an integer >= 1 (got {batch_size!r})")
    if storage not in STORAGES:
        raise ValueError(f"storage must be one of {STORAGES} (got {storage!r})")
    if storage == "memmap":
        if scratch_dir is not None and Path(scratch_dir).exists() and any(Path(scratch_dir).iterdir()):
            if not clear_scratch:
                raise ValueError(f"scratch_dir {str(scratch_dir)!r} is not empty (a live "
                                 "buffer or a previous run's files); pass clear_scratch=True "
                                 "to delete its contents, or use another folder")
            shutil.rmtree(scratch_dir)
        store = LazyMemmapStorage(capacity, scratch_dir=scratch_dir, device=device)
    else:
        if scratch_dir is not None:
            raise ValueError("scratch_dir is only used with storage='memmap'")
        store = GatherTensorStorage(capacity, device=device)
    if not prioritized:
        return TensorDictReplayBuffer(storage=store, sampler=RandomSampler(),
                                      batch_size=batch_size, generator=generator)
    if not alpha >= 0:
        raise ValueError(f"alpha must be >= 0 (got {alpha!r})")
    if not beta >= 0:
        raise ValueError(f"beta must be >= 0 (got {beta!r})")
    if not eps > 0:
        raise ValueError(f"eps must be > 0 (got {eps!r})")
    return TensorDictPrioritizedReplayBuffer(alpha=alpha, beta=beta, eps=eps, storage=store,
                                             batch_size=batch_size, priority_key="td_error",
                                             generator=generator)


def set_beta(buffer: TensorDictReplayBuffer, beta: float) -> None:
    """Set the importance-sampling exponent of a prioritised buffer (no-op if uniform)."""
    if not beta >= 0:
        raise ValueError(f"beta must be >= 0 (got {beta!r})")
    if isinstance(buffer.sampler, PrioritizedSampler):
        buffer.sampler.beta = float(beta)


def annealed_beta(progress: float, start: float = 0.4, end: float = 1.0) -> float:
    """Linear beta schedule: ``start`` at progress 0, ``end`` at progress >= 1."""
    p = min(max(float(progress), 0.0), 1.0)
    return start + (end - start) * p
