"""The collector section's settings and their check, without TorchRL (``collector.py``
builds the collectors; a config check reads this before torch loads)."""

from __future__ import annotations

BACKENDS = ("local", "ray")


def check_collector(backend: str, workers: int, envs_per_worker: int, frames_per_batch: int,
                    threads_per_worker: int = 1) -> None:
    """ValueError naming the ``collector.*`` key of a bad collector setting (workers
    already resolved, or -1 for cores − 1)."""
    def need(ok: bool, key: str, what: str, value) -> None:
        if not ok:
            raise ValueError(f"collector.{key} {what} (got {value!r})")

    need(backend in BACKENDS, "backend", f"must be one of {BACKENDS}", backend)
    need(workers == -1 or workers >= 1, "workers", "must be -1 (auto) or >= 1", workers)
    need(envs_per_worker >= 1, "envs_per_worker", "must be >= 1", envs_per_worker)
    need(frames_per_batch >= envs_per_worker and frames_per_batch % envs_per_worker == 0,
         "frames_per_batch", f"must be a positive multiple of envs_per_worker "
         f"({envs_per_worker})", frames_per_batch)
    need(threads_per_worker >= 1, "threads_per_worker", "must be >= 1", threads_per_worker)


__all__ = ["BACKENDS", "check_collector"]
