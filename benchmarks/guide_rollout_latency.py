"""Tick latency of the lookahead guidance (``guide guidance=rollout run=RUN``) at the ground
station: lockstep flights (manual clock, JSON over 127.0.0.1) of evaluation worlds, each
tick's receive -> observation -> lookahead -> send time from the loop.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/guide_rollout_latency.py --core 1 --run results/indoor1q --worlds 0 1 2 3 4

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/guide_rollout_latency.py --core 1 --run results/outdoor1q --worlds 0 1 --budget 0.7

Lockstep measures the work of a tick, not real-time jitter (``guide_latency.py`` does that
for the trained policies). Prints p50 / p99 / max ms per world and over all ticks, and the
share of ticks over dt (a 5 Hz loop skips slots there). ``--budget`` is ``guide
rollout_budget``: the share of dt (wall s, lockstep at real time) a decision may take; the
decisions that ran out of it before any copy finished (the base's command) are counted.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from guide_latency import machine, pct  # (same folder)


def parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--run", default="results/indoor1q", help="the policy the lookahead is over")
    p.add_argument("--worlds", type=int, nargs="+", default=[0, 1, 2, 3, 4],
                   help="evaluation worlds (eval.seed) flown, one flight each")
    p.add_argument("--core", type=int, default=1, help="CPU core to pin to (-1: no pinning)")
    p.add_argument("--budget", type=float, default=None,
                   help="guide rollout_budget: share of dt per decision (default: none)")
    p.add_argument("--out", type=Path, default=None, help="write the JSON record here")
    return p.parse_args()


def fly_rollout(run: str, world: int, budget: float | None = None) -> tuple[list[float], dict]:
    """(latencies s of every decision tick, the loop's summary) of one lockstep flight."""
    from runway_rl.evaluation.initial_conditions import initial_positions
    from runway_rl.runtime.guidances import load_guidance
    from runway_rl.runtime.lockstep import fly_world
    from runway_rl.training.schema import EvalConfig

    guidance, cfg, _ = load_guidance("rollout", run=run, rollout_budget=budget)
    cfg = cfg.replace(dynamics="dynamics")
    start = initial_positions(cfg, world + 1, EvalConfig.seed)[world]  # eval.seed's worlds
    summary, loop, _ = fly_world(guidance, cfg, start)
    return list(loop.latencies), summary | {"dt": cfg.dt, "decisions": guidance.decisions,
                                            "fallbacks": guidance.fallbacks}


def main() -> None:
    args = parse()
    if args.core >= 0 and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.core})
    import torch

    torch.set_num_threads(1)
    info = machine()
    print(f"{info['cpu']}, {info['cores']} cores; pinned to core {args.core}; load: "
          f"{info['uptime']}")
    rows, every, dt = [], [], None
    for w in args.worlds:
        lat, summary = fly_rollout(args.run, w, args.budget)
        dt = summary["dt"]
        ms = [1e3 * t for t in lat]
        every += ms
        rows.append({"world": w, "solve_time": summary["solve_time"], "ticks": len(ms),
                     "p50_ms": pct(ms, 50), "p99_ms": pct(ms, 99), "max_ms": max(ms),
                     "first_tick_ms": ms[0], "over_dt": sum(m > 1e3 * dt for m in ms),
                     "decisions": summary["decisions"], "fallbacks": summary["fallbacks"]})
        r = rows[-1]
        print(f"world {w}: solve {r['solve_time']} s, {r['ticks']} ticks, p50 {r['p50_ms']:.1f} "
              f"ms, p99 {r['p99_ms']:.1f}, max {r['max_ms']:.1f}, first {r['first_tick_ms']:.1f}, "
              f"{r['over_dt']} over dt, {r['fallbacks']} of {r['decisions']} decisions out of "
              f"time", flush=True)
    over = sum(m > 1e3 * dt for m in every)
    print(f"all {len(every)} ticks: p50 {pct(every, 50):.1f} ms, p99 {pct(every, 99):.1f}, "
          f"max {max(every):.1f}; {over} ({100 * over / len(every):.1f} %) over dt = {dt} s")
    info["uptime_after"] = machine()["uptime"]
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"machine": info, "command": " ".join(sys.argv),
                                        "run": args.run, "budget": args.budget, "rows": rows,
                                        "all": {"ticks": len(every), "p50_ms": pct(every, 50),
                                                "p99_ms": pct(every, 99), "max_ms": max(every),
                                                "over_dt": over}}, indent=2))


if __name__ == "__main__":
    main()
