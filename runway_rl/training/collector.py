"""Experience collection: K worker processes, each a batched env of B worlds.

Backends (``collector.backend``): ``local`` uses TorchRL's ``MultiSyncCollector``
(``collector.sync=true``: workers wait while the learner updates — reproducible) or
``MultiAsyncCollector`` (each worker collects its next batch while the learner trains).
The policy's weights live in shared memory on CPU; the learner still calls
``collector.update_policy_weights_()`` after each round of updates so that other
devices/backends receive them through TorchRL's weight-update API.
"""

from __future__ import annotations

import os

import torch
from torchrl.collectors import MultiAsyncCollector, MultiSyncCollector

from runway_rl.envs import RunwayConfig, RunwayInspectionEnv

BACKENDS = ("local", "ray", "distributed")


def default_workers() -> int:
    """cores − 1, at least 1 (one core is left to the learner)."""
    return max(1, (os.cpu_count() or 1) - 1)


def make_env(env_cfg: dict, batch_size: int, seed: int | None = None,
             device: str | None = None) -> RunwayInspectionEnv:
    """Module-level env factory (worker processes are spawned: it must be picklable)."""
    return RunwayInspectionEnv(RunwayConfig(**env_cfg), batch_size=batch_size, seed=seed,
                               device=device)


class _EnvFactory:
    """Picklable zero-argument env constructor for one worker."""

    def __init__(self, env_cfg: dict, batch_size: int, seed: int, threads: int):
        self.env_cfg, self.batch_size, self.seed, self.threads = env_cfg, batch_size, seed, threads

    def __call__(self) -> RunwayInspectionEnv:
        torch.set_num_threads(self.threads)
        return make_env(self.env_cfg, self.batch_size, self.seed)


def make_collector(env_cfg: RunwayConfig, policy, *, workers: int, envs_per_worker: int,
                   frames_per_batch: int, threads_per_worker: int = 1, sync: bool = True,
                   seed: int = 0, total_frames: int = -1, backend: str = "local",
                   init_random_frames: int = 0, device: str = "cpu"):
    """A TorchRL multi-process collector yielding batches [K·B, T] (time last).

    ``frames_per_batch`` counts world-steps per worker batch (TorchRL's frames: B·T).
    """
    if backend != "local":
        raise ValueError(f"collector.backend={backend!r} is not available in this version; "
                         f"use 'local' (known backends: {BACKENDS})")
    if frames_per_batch % envs_per_worker:
        raise ValueError(f"collector.frames_per_batch ({frames_per_batch}) must be a multiple "
                         f"of collector.envs_per_worker ({envs_per_worker})")
    cfg = env_cfg.to_dict()
    factories = [_EnvFactory(cfg, envs_per_worker, seed * 1000 + i, threads_per_worker)
                 for i in range(workers)]
    cls = MultiSyncCollector if sync else MultiAsyncCollector
    kwargs = dict(cat_results=0) if sync else {}
    collector = cls(
        factories, policy,
        frames_per_batch=frames_per_batch if not sync else frames_per_batch * workers,
        total_frames=total_frames, num_sub_threads=threads_per_worker,
        init_random_frames=init_random_frames or None, device=device,
        storing_device="cpu", **kwargs)
    collector.set_seed(seed)
    return collector
