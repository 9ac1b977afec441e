"""How often this host takes the core away from a running thread (not a test).

The ground station's p99 tick latency (``guide_latency.py``) is set on some VMs by stalls of
the virtual CPU, not by the tick's code. This measures the host alone, with no project code in
the timed part, on the pinned core:

1. **Stall scan**: a thread reads ``time.perf_counter`` back to back for ``--scan-s`` seconds;
   every gap between two reads above 50 µs is a time the thread did not run. Reported: gaps
   per second above 0.1 / 0.5 / 1 / 3 ms, the longest, the share of the time lost, and the
   core's steal time from ``/proc/stat`` over the scan (ms).
2. **Null ticks**: a fixed piece of pure-Python arithmetic (no memory traffic worth caching,
   calibrated to ``--work-ms`` of CPU on this host) paced exactly as
   ``GuidanceLoop.run`` paces a tick: sleep until ``--prewarm-ms`` before the slot, busy-wait
   to it (``RealClock.spin_until``), run the work, garbage collection off. Its wall time's
   p50 / p99 / max and the share of ticks over 1 ms say which p99 a tick of that CPU cost can
   reach on this host, whatever its code.

    OMP_NUM_THREADS=1 python benchmarks/host_jitter.py --core 1 --out benchmarks/results/host_jitter.json
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import sys
import time
from pathlib import Path

from guide_latency import machine, pct


def parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--core", type=int, default=1, help="CPU core to pin to (-1: no pinning)")
    p.add_argument("--scan-s", type=float, default=30.0, help="length of the stall scan (s)")
    p.add_argument("--work-ms", type=float, nargs="+", default=[0.25, 0.5, 0.8],
                   help="CPU cost of a null tick (ms), one row each")
    p.add_argument("--ticks", type=int, default=300, help="null ticks per row")
    p.add_argument("--rate-hz", type=float, default=5.0, help="tick rate (the loop's 1/dt)")
    p.add_argument("--prewarm-ms", type=float, default=10.0, help="busy wait before each tick")
    p.add_argument("--out", type=Path, default=None, help="write the JSON record here")
    return p.parse_args()


def steal_ms(core: int) -> float | None:
    """The core's cumulative steal time (ms) from /proc/stat; None where not readable."""
    try:
        for line in Path("/proc/stat").read_text().splitlines():
            f = line.split()
            if f and f[0] == f"cpu{core}" and len(f) > 8:
                return int(f[8]) * 1e3 / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError):
        return None
    return None


def stall_scan(seconds: float, core: int) -> dict:
    """Gaps (ms) between back-to-back perf_counter reads over ``seconds`` (see module doc);
    the steal time is the pinned core's (None when not pinned: core < 0)."""
    gaps, clock = [], time.perf_counter
    s0 = steal_ms(core) if core >= 0 else None
    t0 = last = clock()
    end = t0 + seconds
    while last < end:
        now = clock()
        if now - last > 50e-6:
            gaps.append((now - last) * 1e3)
        last = now
    span = last - t0
    s1 = steal_ms(core) if core >= 0 else None
    per_s = {f">{th:g}ms": sum(g > th for g in gaps) / span for th in (0.1, 0.5, 1.0, 3.0)}
    return {"seconds": span, "gaps_per_s": per_s, "max_ms": max(gaps, default=0.0),
            "lost_share": sum(gaps) / 1e3 / span,
            "steal_ms": None if s0 is None or s1 is None else s1 - s0}


def work(n: int) -> float:
    """n iterations of scalar arithmetic (no allocation beyond ints and floats)."""
    x = 0.0
    for i in range(n):
        x += (i & 7) * 0.5
    return x


def calibrate(work_ms: float) -> int:
    """Iterations of ``work`` that take ``work_ms`` of thread CPU time (median of 21 warm runs)."""
    n = 20000
    samples = []
    for _ in range(21):
        t0 = time.thread_time()
        work(n)
        samples.append(time.thread_time() - t0)
    per_iter = sorted(samples)[10] / n
    return max(1, round(work_ms / 1e3 / per_iter))


def null_ticks(work_ms: float, ticks: int, rate_hz: float, prewarm_ms: float) -> dict:
    """Paced null ticks (see module doc): wall and CPU ms per tick."""
    from runway_rl.runtime.clock import RealClock

    n = calibrate(work_ms)
    clock, dt, lead = RealClock(), 1.0 / rate_hz, prewarm_ms / 1e3
    wall, cpu = [], []
    gc.collect()
    gc.disable()
    try:
        t_next = clock.now() + dt
        for _ in range(ticks):
            clock.sleep_until(t_next - lead)
            clock.spin_until(t_next)
            w0, c0 = time.perf_counter(), time.thread_time()
            work(n)
            wall.append((time.perf_counter() - w0) * 1e3)
            cpu.append((time.thread_time() - c0) * 1e3)
            t_next += dt
    finally:
        gc.enable()
    return {"work_ms": work_ms, "iterations": n, "ticks": ticks,
            "wall_ms": {"p50": pct(wall, 50), "p99": pct(wall, 99), "max": max(wall)},
            "cpu_ms": {"p50": pct(cpu, 50), "p99": pct(cpu, 99)},
            "share_over_1ms": sum(w > 1.0 for w in wall) / ticks}


def main() -> None:
    args = parse()
    if args.core >= 0 and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.core})
    info = machine()
    print(f"{info['cpu']}, {info['cores']} cores; pinned to core {args.core}; load: "
          f"{info['uptime']}")
    scan = stall_scan(args.scan_s, args.core)
    print(f"stall scan {scan['seconds']:.1f} s: gaps per s " + ", ".join(
        f"{k} {v:.2f}" for k, v in scan["gaps_per_s"].items())
        + f"; longest {scan['max_ms']:.2f} ms; lost {100 * scan['lost_share']:.3f} %; "
        f"steal {scan['steal_ms']} ms", flush=True)
    rows = []
    print(f"{'work ms':>7} {'p50 ms':>7} {'p99 ms':>7} {'max ms':>7} {'cpu p50':>7} "
          f"{'cpu p99':>7} {'>1 ms':>6}")
    for w in args.work_ms:
        r = null_ticks(w, args.ticks, args.rate_hz, args.prewarm_ms)
        rows.append(r)
        print(f"{w:7.2f} {r['wall_ms']['p50']:7.3f} {r['wall_ms']['p99']:7.3f} "
              f"{r['wall_ms']['max']:7.2f} {r['cpu_ms']['p50']:7.3f} {r['cpu_ms']['p99']:7.3f} "
              f"{100 * r['share_over_1ms']:5.1f}%", flush=True)
    info["uptime_after"] = machine()["uptime"]
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"machine": info, "command": " ".join(sys.argv),
                                        "core": args.core, "rate_hz": args.rate_hz,
                                        "prewarm_ms": args.prewarm_ms, "scan": scan,
                                        "rows": rows}, indent=2))
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
