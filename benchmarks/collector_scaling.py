"""Collection throughput of the ``local`` and ``ray`` backends vs workers (not a test).

Each configuration runs in a fresh process (a second Ray cluster in one process can
hang) and builds its collector exactly as ``runway_rl.train`` does: ``make_collector``
around the Gaussian-exploration policy of the experiment's 400-300 actor, K workers of
B worlds each, sync batches of K·``--frames`` world-steps. After ``--warmup`` batches it
times ``--batches`` rounds of (next batch, ``update_policy_weights_()``), the learner's
two calls, with no learner work in between: the figure is collection alone, the most a
learner could receive.

* ``inproc``: TorchRL's single-process ``Collector`` over one batched env (no worker
  processes, no transport) — the cost of the work itself, K = 1 only.
* ``local``: ``MultiSyncCollector`` over K spawned processes (shared-memory weights).
* ``ray``: ``RayCollector`` over K Ray actors of a local cluster this process starts.

Reported: world-steps per second (frames/s), agent-steps per second, ms per batch, ms per
weight push, and the Ray overhead per batch (ray − local ms per batch at the same K).

    OMP_NUM_THREADS=1 python benchmarks/collector_scaling.py            # the table
    OMP_NUM_THREADS=1 python benchmarks/collector_scaling.py --workers 1 2 4 --out r.json

The JSON record is written only with ``--out FILE`` (the committed one:
``--out benchmarks/results/collector_scaling.json``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve()


def parse(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--backends", nargs="+", default=["inproc", "local", "ray"],
                   choices=["inproc", "local", "ray"])
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--env", default="indoor",
                   help="env preset (conf/env: indoor, outdoor) or experiment (grid4x, ...)")
    p.add_argument("--agents", type=int, default=1)
    p.add_argument("--envs-per-worker", type=int, default=64)
    p.add_argument("--frames", type=int, default=2048, help="world-steps per worker batch")
    p.add_argument("--warmup", type=int, default=3)
    p.add_argument("--batches", type=int, default=20)
    p.add_argument("--repeats", type=int, default=1, help="fresh processes per configuration "
                   "(the best is kept: the machine is shared)")
    p.add_argument("--out", type=Path, default=None,
                   help="write the JSON record to this file (default: print only)")
    p.add_argument("--child", nargs=2, metavar=("BACKEND", "WORKERS"), help=argparse.SUPPRESS)
    return p.parse_args(argv)


def measure(backend: str, workers: int, a: argparse.Namespace) -> dict:
    """Time one configuration in this process; returns its row."""
    import torch

    torch.set_num_threads(1)
    from runway_rl.d4pg import GaussianExploration, make_actor
    from runway_rl.envs import RunwayInspectionEnv, preset
    from runway_rl.training.collector import make_collector, make_env, shutdown_collector

    env_cfg = preset(a.env, n_agents=a.agents)
    proto = RunwayInspectionEnv(env_cfg, batch_size=1)
    actor = make_actor(proto.obs_dim, proto.agent_action_spec, hidden=(400, 300))
    explore = GaussianExploration(actor, proto.agent_action_spec, sigma_scale=1 / 3, decay=1.0)
    t_build = time.perf_counter()
    if backend == "inproc":
        from torchrl.collectors import Collector

        collector = Collector(make_env(env_cfg.to_dict(), a.envs_per_worker, seed=0), explore,
                              frames_per_batch=a.frames, total_frames=-1)
    else:
        collector = make_collector(env_cfg, explore, workers=workers,
                                   envs_per_worker=a.envs_per_worker, frames_per_batch=a.frames,
                                   sync=True, backend=backend, seed=0)
        if backend == "ray":
            collector.update_policy_weights_(explore)
    try:
        it = iter(collector)
        for _ in range(a.warmup):
            next(it)
            collector.update_policy_weights_()
        build_s = time.perf_counter() - t_build
        batch_s, push_s, frames = [], [], 0
        for _ in range(a.batches):
            t0 = time.perf_counter()
            batch = next(it)
            t1 = time.perf_counter()
            collector.update_policy_weights_()
            push_s.append(time.perf_counter() - t1)
            batch_s.append(t1 - t0)
            frames += batch.numel()
    finally:
        shutdown_collector(collector)
    total = sum(batch_s) + sum(push_s)
    return {"backend": backend, "workers": workers, "envs_per_worker": a.envs_per_worker,
            "frames_per_batch": frames // a.batches, "agents": a.agents, "env": a.env,
            "frames_per_s": frames / total, "agent_steps_per_s": frames * a.agents / total,
            "ms_per_batch": 1e3 * sum(batch_s) / a.batches,
            "ms_per_push": 1e3 * sum(push_s) / a.batches, "startup_s": build_s,
            "batches": a.batches}


def run_child(backend: str, workers: int, a: argparse.Namespace) -> dict | None:
    args = [sys.executable, str(HERE), "--child", backend, str(workers), "--env", a.env,
            "--agents", str(a.agents), "--envs-per-worker", str(a.envs_per_worker),
            "--frames", str(a.frames), "--warmup", str(a.warmup), "--batches", str(a.batches)]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    try:
        res = subprocess.run(args, capture_output=True, text=True, timeout=900, env=env,
                             cwd=HERE.parents[1], check=False)
    except subprocess.TimeoutExpired:
        print(f"  {backend} K={workers}: timed out after 900 s", file=sys.stderr)
        return None
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith("{")]
    if res.returncode or not lines:
        print(f"  {backend} K={workers} failed (rc {res.returncode}):\n{res.stderr[-2000:]}",
              file=sys.stderr)
        return None
    return json.loads(lines[-1])


def main(argv=None) -> None:
    a = parse(argv)
    if a.child:
        print(json.dumps(measure(a.child[0], int(a.child[1]), a)))
        return
    rows = []
    for backend in a.backends:
        for k in ([1] if backend == "inproc" else a.workers):
            tries = [r for r in (run_child(backend, k, a) for _ in range(a.repeats)) if r]
            if tries:
                rows.append(max(tries, key=lambda r: r["frames_per_s"]))
                r = rows[-1]
                print(f"  {backend:6s} K={k}: {r['frames_per_s']:9.0f} frames/s", flush=True)
    local = {r["workers"]: r for r in rows if r["backend"] == "local"}
    for r in rows:
        if r["backend"] == "ray" and r["workers"] in local:
            r["ray_overhead_ms_per_batch"] = r["ms_per_batch"] - local[r["workers"]]["ms_per_batch"]
    load = os.getloadavg()[0]
    print(f"\n{a.env}, Q={a.agents}, B={a.envs_per_worker} worlds/worker, "
          f"{a.frames} world-steps per worker batch, {a.batches} timed batches; "
          f"{os.cpu_count()} cores, load {load:.1f}")
    from runway_rl.reporting.tables import markdown_table

    def cells(r: dict) -> list[str]:
        ovh = r.get("ray_overhead_ms_per_batch")
        return [r["backend"], str(r["workers"]), f"{r['frames_per_s']:.0f}",
                f"{r['agent_steps_per_s']:.0f}", f"{r['ms_per_batch']:.1f}",
                f"{r['ms_per_push']:.2f}", "" if ovh is None else f"{ovh:.1f}",
                f"{r['startup_s']:.1f}"]

    print(markdown_table(["backend", "workers", "frames/s", "agent-steps/s", "ms/batch",
                          "ms/weight push", "Ray overhead ms/batch", "startup s"],
                         [cells(r) for r in rows]), end="")
    if a.out is not None:
        from runway_rl.reporting.records import write_json

        write_json(a.out, {"machine": platform.processor() or platform.machine(),
                           "cores": os.cpu_count(), "load": load,
                           "date": time.strftime("%Y-%m-%d %H:%M"), "rows": rows})
        print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
