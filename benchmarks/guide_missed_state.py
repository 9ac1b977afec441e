"""What one tick without a new state costs a flight at the ground station: lockstep flights
(manual clock, JSON over 127.0.0.1) of evaluation worlds, with the vehicles stalled for one
step after tick K (no step, no state: what a real-time SITL whose steps move later does) or
the states of tick K lost on the way, or 5 % of all packets lost each way (``drop@0.05``:
SITL's ``link.drop_rate``, seeded by the world), or only the setpoints / only the states
(``drop_setpoints@0.05``, ``drop_states@0.05``: ``link.drop_on``), under
``guide no_new_state=keep``, ``=decide`` and ``=predict``; the drops also with each setpoint sent twice
(``guide setpoint_copies=2``: the rows ``keep+2``, ``decide+2``, ``predict+2``).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/guide_missed_state.py --run results/indoor1q --worlds 32 --out FILE

Prints, per guidance, event and mode, the solve times (s, mean and worst increase over the
undisturbed flight of the same world) and how many flights finished. Deterministic: the
flights take CPU time only, so the numbers do not depend on the machine.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from guide_latency import machine  # (same folder)

EVENTS = ("none", "stall@2", "stall@10", "lost@2", "lost@10", "drop@0.05",
          "drop_setpoints@0.05", "drop_states@0.05")
DROP_ON = {"drop": "both", "drop_setpoints": "setpoints", "drop_states": "states"}


def parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--run", default="results/indoor1q", help="the trained policy (and task)")
    p.add_argument("--guidances", nargs="+", default=["learned", "planner"])
    p.add_argument("--worlds", type=int, default=32, help="evaluation worlds 0..N-1 (eval.seed)")
    p.add_argument("--events", nargs="+", default=list(EVENTS), choices=EVENTS)
    p.add_argument("--modes", nargs="+", default=["keep", "decide", "predict"],
                   choices=["keep", "decide", "predict"], help="guide no_new_state")
    p.add_argument("--copies", nargs="+", type=int, default=[1, 2],
                   help="setpoint_copies to fly the drops with (the others: 1; without a drop 2 flies the same)")
    p.add_argument("--core", type=int, default=1, help="CPU core to pin to (-1: no pinning)")
    p.add_argument("--out", type=Path, default=None, help="write the JSON record here")
    return p.parse_args()


def solve_time(guidance, cfg, world: int, event: str, mode: str, copies: int = 1) -> float | None:
    """Solve time (s; None if unfinished) of one lockstep flight with ``event``, each
    setpoint sent ``copies`` times."""
    from runway_rl.evaluation.initial_conditions import initial_positions
    from runway_rl.runtime.lockstep import fly_world
    from runway_rl.runtime.sim_vehicles import LinkFaults
    from runway_rl.training.schema import EvalConfig

    start = initial_positions(cfg, world + 1, EvalConfig.seed)[world]
    kind, _, at = event.partition("@")
    k = int(at) if kind in ("stall", "lost") else -1
    faults = (LinkFaults(drop_rate=float(at), drop_on=DROP_ON[kind], seed=world)
              if kind in DROP_ON else None)

    def lose(tick: int, loop, vehicles) -> None:  # the states of tick k never arrive
        if kind == "lost" and tick == k:
            loop.link.receive()

    summary, _, _ = fly_world(guidance, cfg, start, faults=faults, on_tick=lose,
                              stalls={k} if kind == "stall" else (), no_new_state=mode,
                              setpoint_copies=copies)
    return summary["solve_time"]


def main() -> None:
    args = parse()
    if args.core >= 0:
        os.sched_setaffinity(0, {args.core})
    import torch

    torch.set_num_threads(1)
    from runway_rl.runtime.guidances import load_guidance

    record = {"machine": machine(), "run": args.run, "worlds": args.worlds, "results": {}}
    for name in args.guidances:
        guidance, cfg, label = load_guidance(name, run=args.run)
        cfg = cfg.replace(dynamics="dynamics")
        base = [solve_time(guidance, cfg, w, "none", "keep") for w in range(args.worlds)]
        for event in ["none"] + [e for e in args.events if e != "none"]:
            copies = args.copies if event.partition("@")[0] in DROP_ON else [1]
            runs = [(m, c) for m in (args.modes if event != "none" else ("keep",))
                    for c in copies]
            for mode, c in runs:
                times = base if event == "none" else [
                    solve_time(guidance, cfg, w, event, mode, c) for w in range(args.worlds)]
                if c != 1:
                    mode = f"{mode}+{c}"
                done = [(t, b) for t, b in zip(times, base, strict=True)
                        if t is not None and b is not None]
                extra = [t - b for t, b in done]
                row = {"solve_s": times, "finished": sum(t is not None for t in times),
                       "mean_s": statistics.fmean(t for t, _ in done) if done else None,
                       "mean_extra_s": statistics.fmean(extra) if extra else None,
                       "max_extra_s": max(extra) if extra else None}
                record["results"][f"{label}|{event}|{mode}"] = row
                print(f"{label:32s} {event:19s} {mode:8s} finished {row['finished']}/{args.worlds}"
                      f"  mean {row['mean_s']:.2f} s  extra mean {row['mean_extra_s']:+.2f}"
                      f" max {row['max_extra_s']:+.2f} s", flush=True)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(record, indent=1))


if __name__ == "__main__":
    main()
