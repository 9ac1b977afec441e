"""What one tick without a new state costs a flight at the ground station: lockstep flights
(manual clock, JSON over 127.0.0.1) of evaluation worlds, with the vehicles stalled for one
step after tick K (no step, no state: what a real-time SITL whose steps move later does) or
the states of tick K lost on the way, or 5 % of all packets lost each way (``drop@0.05``:
SITL's ``link.drop_rate``, seeded by the world), or only the setpoints / only the states
(``drop_setpoints@0.05``, ``drop_states@0.05``: ``link.drop_on``), under
``guide no_new_state=keep``, ``=decide`` and ``=predict``; the drops also with each setpoint sent twice
(``guide setpoint_copies=2``: the rows ``keep+2``, ``decide+2``, ``predict+2``).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/guide_missed_state.py --run results/indoor1q --worlds 32 --out FILE
    .venv/bin/python benchmarks/guide_missed_state.py --plot benchmarks/results/guide_missed_state_s22.json --figure figures/guide_missed_state.png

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
    p.add_argument("--figure", type=Path, default=None,
                   help="draw the mean extra solve time per event and mode here (PNG)")
    p.add_argument("--plot", type=Path, default=None,
                   help="fly nothing: draw --figure from this JSON record")
    return p.parse_args()


FIGURE_EVENTS = [("lost@10", "states of\ntick 10 lost"), ("drop_states@0.05", "5 % of the\nstates lost"),
                 ("drop_setpoints@0.05", "5 % of the\nsetpoints lost"),
                 ("drop@0.05", "5 % lost\neach way"), ("stall@10", "a stall\nafter tick 10")]
FIGURE_MODES = [("keep", "keep, 1 copy"), ("decide", "decide, 1 copy"), ("keep+2", "keep, 2 copies"),
                ("predict+2", "predict, 2 copies (default)")]


def figure(record: dict, path: Path) -> None:
    """Bars: mean extra solve time (s) over the undisturbed flights per event and mode, one
    panel per guidance; a dot marks the worst flight, a cross an unfinished one. Modes a
    record lacks for an event (the copies only fly the drops) fall back to their one-copy row."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = record["results"]
    labels = sorted({k.split("|")[0] for k in rows})
    fig, axes = plt.subplots(1, len(labels), figsize=(6.5 * len(labels), 4.2), squeeze=False)
    width = 0.8 / len(FIGURE_MODES)
    for ax, label in zip(axes[0], labels, strict=True):
        for m, (mode, name) in enumerate(FIGURE_MODES):
            xs, means, worst, unfinished = [], [], [], []
            for e, (event, _) in enumerate(FIGURE_EVENTS):
                row = rows.get(f"{label}|{event}|{mode}") or rows.get(
                    f"{label}|{event}|{mode.split('+')[0]}")
                if row is None or row["mean_extra_s"] is None:
                    continue
                x = e + (m - (len(FIGURE_MODES) - 1) / 2) * width
                xs.append(x)
                means.append(row["mean_extra_s"])
                worst.append(row["max_extra_s"])
                if row["finished"] < len(row["solve_s"]):
                    unfinished.append(x)
            bars = ax.bar(xs, means, width, label=name)
            ax.plot(xs, worst, "o", ms=3, color=bars.patches[0].get_facecolor() if bars.patches
                    else "k", alpha=0.6)
            ax.plot(unfinished, [0.0] * len(unfinished), "x", color="k", ms=7,
                    label="a flight unfinished" if unfinished and m == 0 else None)
        ax.set_xticks(range(len(FIGURE_EVENTS)), [n for _, n in FIGURE_EVENTS], fontsize=8)
        ax.set_yscale("symlog", linthresh=0.1)
        ax.set_ylim(bottom=0.0)
        ax.set_ylabel("extra solve time, s (bars: mean; dots: worst)")
        name = (f"trained policy ({label.split(':', 2)[-1]})" if label.startswith("learned")
                else label)
        ax.set_title(f"{name}: {record['worlds']} indoor 1Q worlds, lockstep", fontsize=10)
        ax.axhline(0.0, color="k", lw=0.5)
    axes[0][0].legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    print(f"wrote {path}")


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
    if args.plot is not None:
        if args.figure is None:
            raise SystemExit("--plot needs --figure FILE")
        figure(json.loads(args.plot.read_text()), args.figure)
        return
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
    if args.figure:
        figure(record, args.figure)


if __name__ == "__main__":
    main()
