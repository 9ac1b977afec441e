"""Experience collection: K worker processes, each a batched env of B worlds.

Backends (``collector.backend``): ``local`` uses TorchRL's ``MultiSyncCollector``
(``collector.sync=true``: workers wait while the learner updates — reproducible) or
``MultiAsyncCollector`` (each worker collects its next batch while the learner trains).
The policy's weights live in shared memory on CPU; the learner still pushes them
after each round of updates (``push_weights``: TorchRL's ``update_policy_weights_``
with a bounded wait) so that other devices/backends receive them through TorchRL's
weight-update API.
"""

from __future__ import annotations

import os
import signal
import threading
import time

import torch
from torchrl.collectors import MultiAsyncCollector, MultiSyncCollector

from runway_rl.envs import RunwayConfig, RunwayInspectionEnv
from runway_rl.training.collector_settings import BACKENDS, check_collector  # noqa: F401


def default_workers() -> int:
    """cores − 1, at least 1 (one core is left to the learner)."""
    return max(1, (os.cpu_count() or 1) - 1)


def n_workers(workers: int) -> int:
    """The K of ``collector.workers``: as given, or with -1 ``default_workers()``."""
    return workers if workers > 0 else default_workers()


def dead_workers(collector) -> list[str]:
    """Worker processes of a local collector that are no longer alive (with exit codes).

    Reads TorchRL's ``collector.procs`` (the multi-process collectors' list of
    ``multiprocessing.Process``; tests/test_torchrl_internals.py checks it still exists).
    """
    return [f"{p.name} (pid {p.pid}, exit code {p.exitcode})"
            for p in getattr(collector, "procs", []) if not p.is_alive()]


WEIGHT_PUSH_TIMEOUT_S = 60.0  # a push takes milliseconds; this is for a stuck worker


class WeightPushTimeout(RuntimeError):
    """The workers did not acknowledge a weight push in time (or died while it waited)."""


def push_weights(collector, timeout_s: float = WEIGHT_PUSH_TIMEOUT_S,
                 poll_s: float = 0.05) -> None:
    """``collector.update_policy_weights_()`` that cannot hang.

    TorchRL's shared-memory weight sync (``SharedMemWeightSyncScheme.send``) waits for
    every worker's acknowledgement on a queue with no timeout: a worker that dies
    between the learner's liveness check and the push blocks the learner forever. The
    push runs in a helper thread; this waits at most ``timeout_s`` s, checking the
    workers every ``poll_s`` s, and raises ``WeightPushTimeout`` (naming the dead
    workers, if any) instead of waiting on. An error of the push itself is re-raised.
    """
    done, errors = threading.Event(), []

    def push() -> None:
        try:
            collector.update_policy_weights_()
        except BaseException as err:  # noqa: BLE001 - handed to the waiting thread
            errors.append(err)
        finally:
            done.set()

    threading.Thread(target=push, name="runway-weight-push", daemon=True).start()
    deadline = time.monotonic() + timeout_s
    while not done.wait(poll_s):
        dead = dead_workers(collector)
        if dead:
            raise WeightPushTimeout(f"worker(s) {dead} died while the weight push waited "
                                    "for their acknowledgement")
        if time.monotonic() > deadline:
            raise WeightPushTimeout(f"no acknowledgement of the weight push within "
                                    f"{timeout_s:g} s (a worker is stuck)")
    if errors:
        raise errors[0]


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
        if threading.current_thread() is threading.main_thread():  # the learner stops us
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        return make_env(self.env_cfg, self.batch_size, self.seed)


def make_collector(env_cfg: RunwayConfig, policy, *, workers: int, envs_per_worker: int,
                   frames_per_batch: int, threads_per_worker: int = 1, sync: bool = True,
                   seed: int = 0, total_frames: int = -1, backend: str = "local",
                   init_random_frames: int = 0, device: str = "cpu", ray: dict | None = None):
    """A TorchRL multi-process collector yielding batches [K·B, T] (time last).

    ``frames_per_batch`` counts world-steps per worker batch (TorchRL's frames: B·T).
    """
    check_collector(backend, workers, envs_per_worker, frames_per_batch, threads_per_worker)
    cfg = env_cfg.to_dict()
    factories = [_EnvFactory(cfg, envs_per_worker, seed * 1000 + i, threads_per_worker)
                 for i in range(workers)]
    if backend == "ray":
        return make_ray_collector(factories, policy, frames_per_batch=frames_per_batch,
                                  sync=sync, total_frames=total_frames, seed=seed, **(ray or {}))
    cls = MultiSyncCollector if sync else MultiAsyncCollector
    kwargs = {"cat_results": 0} if sync else {}
    collector = cls(
        factories, policy,
        frames_per_batch=frames_per_batch if not sync else frames_per_batch * workers,
        total_frames=total_frames, num_sub_threads=threads_per_worker,
        init_random_frames=init_random_frames or None, device=device,
        storing_device="cpu", **kwargs)
    collector.set_seed(seed)
    return collector


def _import_ray():
    try:
        import ray  # noqa: F401
        from torchrl.collectors.distributed import RayCollector
    except ImportError as err:
        raise ImportError("collector.backend=ray needs Ray: pip install 'runway_rl[distributed]' "
                          f"(or pip install ray) — {err}") from None
    return RayCollector


def make_ray_collector(factories, policy, *, frames_per_batch: int, sync: bool,
                       total_frames: int, seed: int, address: str | None = None,
                       num_cpus_per_worker: float = 1.0, num_gpus_per_worker: float = 0.0):
    """TorchRL ``RayCollector``: one Ray actor per worker, each running a TorchRL
    ``Collector`` over its batched env. ``address=None`` starts a local cluster;
    ``"auto"`` / ``"ray://host:port"`` joins an existing one. Weights reach the actors
    through TorchRL's Ray weight-sync scheme on ``update_policy_weights_()``."""
    RayCollector = _import_ray()
    from torchrl.collectors import Collector

    init = {"address": address} if address else {
        "num_cpus": max(1, round(num_cpus_per_worker * len(factories))),
        "include_dashboard": False, "log_to_driver": False}
    collector = RayCollector(
        factories, policy, collector_class=Collector,
        collector_kwargs={"device": "cpu", "storing_device": "cpu"},
        # sync batches stack every actor's: keep frames_per_batch per worker, as locally
        num_collectors=len(factories),
        frames_per_batch=frames_per_batch * (len(factories) if sync else 1),
        # RayCollector stops at once on total_frames=-1: "unbounded" is a huge number
        total_frames=total_frames if total_frames > 0 else 2 ** 62,
        sync=sync, ray_init_config=init,
        remote_configs={"num_cpus": num_cpus_per_worker, "num_gpus": num_gpus_per_worker,
                        "memory": 1024 ** 3})
    collector.set_seed(seed)
    collector.runway_owns_ray = address is None  # we started the cluster: stop it at the end
    return collector


def shutdown_collector(collector) -> None:
    """Stop the workers (and a Ray cluster this run started); never raises."""
    try:
        if getattr(collector, "runway_owns_ray", False):
            collector.shutdown(shutdown_ray=True)
        else:
            collector.shutdown()
    except Exception as err:  # noqa: BLE001 - shutting down must not mask the real error
        import logging

        logging.getLogger("runway_rl.train").warning("collector shutdown: %s", err)
