"""Throughput of RunwayInspectionEnv in agent-steps per second (not a test).

Kinematics mode, D = 3, outdoor runway, random actions (drawn before timing, so the
figure is the env's and not the random generator's). For every (grid, Q, B) it times

* ``step``:  ``env.step(td)`` through TorchRL, then ``td = out["next"]`` (what users get);
* ``smr``:   ``env.step_and_maybe_reset(td)`` (what a collector calls, auto-resets included);
* ``raw``:   ``env._step(td)`` alone (the env's own work, no TorchRL bookkeeping).

Each figure is the best of ``--repeats`` timed runs, the modes interleaved (the machine
is shared; the best run is the least disturbed one). ``--procs N`` runs N independent processes with
``--threads`` intra-op threads each, all at once, and reports their summed throughput
(the all-core figure; one env per worker is how collectors scale).

    OMP_NUM_THREADS=1 python benchmarks/env_throughput.py                # 1 core
    OMP_NUM_THREADS=1 python benchmarks/env_throughput.py --procs 2      # 2 cores
    OMP_NUM_THREADS=2 python benchmarks/env_throughput.py --threads 2    # 1 process, 2 threads
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import platform
import time

GRIDS = {"8x4": "outdoor", "24x12": "grid9x"}  # conf/env or conf/experiment names


def parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--worlds", type=int, nargs="+", default=[1, 64, 1024, 4096])
    p.add_argument("--agents", type=int, nargs="+", default=[1, 2, 12])
    p.add_argument("--grids", nargs="+", default=list(GRIDS), choices=list(GRIDS))
    p.add_argument("--modes", nargs="+", default=["step", "smr", "raw"],
                   choices=["step", "smr", "raw"])
    p.add_argument("--threads", type=int, default=1, help="intra-op threads per process")
    p.add_argument("--procs", type=int, default=1, help="independent processes run at once")
    p.add_argument("--budget", type=float, default=2e6,
                   help="agent-steps per timed run (sets the number of steps)")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--clock", choices=["wall", "cpu"], default="wall",
                   help="wall: what a user sees; cpu: this thread's CPU time (robust to "
                        "other processes sharing the cores, for --threads 1 only)")
    return p.parse_args()


def time_config(grid: str, q: int, b: int, modes: list[str], budget: float,
                repeats: int, clock) -> dict[str, float]:
    """Best agent-steps/s of each mode for one (grid, Q, B)."""
    import torch

    from runway_rl.envs import RunwayInspectionEnv, preset

    cfg = preset(GRIDS[grid], n_agents=q, delay_steps=3, dynamics="kinematics",
                 failure_prob=0.0)
    env = RunwayInspectionEnv(cfg, batch_size=b, seed=0)
    gen = torch.Generator().manual_seed(0)
    pool = [(torch.rand(b, q, 2, generator=gen) * 2 - 1) * cfg.accel_max for _ in range(8)]
    n = int(max(10, min(1000, budget / (b * q))))

    def run(mode: str, steps: int) -> float:
        td = env.reset()
        t0 = clock()
        for i in range(steps):
            td["agents", "action"] = pool[i % len(pool)]
            if mode == "step":
                td = env.step(td)["next"]
            elif mode == "smr":
                _, td = env.step_and_maybe_reset(td)
            else:
                td = env._step(td)
        return clock() - t0

    for mode in modes:
        run(mode, min(n, 20))  # warm-up
    best = dict.fromkeys(modes, float("inf"))
    for _ in range(repeats):  # interleaved: every mode sees the same machine load
        for mode in modes:
            best[mode] = min(best[mode], run(mode, n))
    return {mode: b * q * n / t for mode, t in best.items()}


def worker(args: argparse.Namespace, barrier, queue) -> None:
    import torch

    torch.set_num_threads(args.threads)  # deliberate: never more threads than cores
    results = {}
    for grid in args.grids:
        for q in args.agents:
            for b in args.worlds:
                if barrier is not None:
                    barrier.wait()  # all processes time the same config together
                clock = time.perf_counter if args.clock == "wall" else time.thread_time
                results[(grid, q, b)] = time_config(grid, q, b, args.modes, args.budget,
                                                    args.repeats, clock)
    queue.put(results)


def main() -> None:
    args = parse()
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    if args.procs == 1:
        worker(args, None, queue)
        runs = [queue.get()]
    else:
        barrier = ctx.Barrier(args.procs)
        procs = [ctx.Process(target=worker, args=(args, barrier, queue))
                 for _ in range(args.procs)]
        for p in procs:
            p.start()
        runs = [queue.get() for _ in procs]
        for p in procs:
            p.join()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"{args.procs} process(es) x {args.threads} thread(s), {args.clock} clock, "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}, load(1 min) {load:.2f}")
    from runway_rl.reporting.tables import markdown_table

    columns = ["grid", "Q", "B", *(f"{m} (M agent-steps/s)" for m in args.modes)]
    print(markdown_table(columns, [
        [grid, str(q), str(b), *(f"{sum(r[(grid, q, b)][m] for r in runs) / 1e6:.3f}"
                                 for m in args.modes)]
        for grid, q, b in runs[0]]), end="")


if __name__ == "__main__":
    main()
