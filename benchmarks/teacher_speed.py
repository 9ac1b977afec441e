"""How fast the DAgger teacher flies: the receding planner beside the event planner.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/teacher_speed.py
    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/teacher_speed.py --experiments outdoor1q --margins 0.17 0.2

For each experiment, the coverage planner with the experiment's teacher settings
(``demos.margin``, ``demos.orders``, ``demos.axis_hold``; ``--margins`` overrides the margin)
flies ``--worlds`` worlds of ``--seed`` twice: replanning every step (``replan="step"``, the
teacher DAgger imitates) and planning at events only (``replan="event"``, the baseline's mode,
here at the teacher's margin). Experiments trained with failures also fly quad 0 failing at
20 s. The default seed, 999, is one that no policy is selected or reported on.
``--no-lane-credit`` plans as before session 30 (``CoveragePlanner(lane_credit=False)``).
Prints success % · mean solve time (s); ``--out FILE`` also writes the rows as JSON.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import torch

from runway_rl.evaluation.harness import evaluation_config, fly_seeded_worlds
from runway_rl.evaluation.initial_conditions import parse_failure
from runway_rl.experiments import experiment_env, load_experiment
from runway_rl.guidance.planner import CoveragePlanner
from runway_rl.reporting.records import write_json


def fly(cfg, n_worlds: int, seed: int, failure, **planner_kw) -> dict:
    """Success rate and mean solve time (s, successful flights) of one planner."""
    fail = None if failure is None else parse_failure(list(failure), cfg)
    _, per_world = fly_seeded_worlds(cfg, CoveragePlanner(cfg, **planner_kw), n_worlds, seed,
                                     fail)
    ok = per_world["success"]
    solve = float(per_world["solve_time"][ok].mean()) if bool(ok.any()) else None
    return {"success_rate": float(ok.float().mean()), "solve_time_mean": solve}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--experiments", nargs="+",
                   default=["indoor1q", "indoor2q", "outdoor1q", "outdoor2q"])
    p.add_argument("--margins", type=float, nargs="*", default=None,
                   help="turn margins to fly (default: each experiment's demos.margin)")
    p.add_argument("--worlds", type=int, default=256)
    p.add_argument("--seed", type=int, default=999)
    p.add_argument("--mode", choices=("dynamics", "kinematics"), default="dynamics")
    p.add_argument("--no-lane-credit", action="store_true",
                   help="the receding planner's plans without in_lane (as before session 30)")
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args()
    torch.set_num_threads(1)
    rows = []
    print(f"{args.worlds} worlds of seed {args.seed}, {args.mode} mode, load "
          f"{os.getloadavg()[0]:.2f}; success % · mean solve time s")
    for name in args.experiments:
        demos = load_experiment(name).demos
        cfg = evaluation_config(experiment_env(name), args.mode)
        failures = {"no failure": None}
        if cfg.failure_prob > 0:  # trained with failures: fly one too
            failures["quad 0 fails at 20 s"] = (0, 20.0)
        for margin in args.margins or [float(demos.margin)]:
            kw = {"margin": margin, "orders": demos.orders, "axis_hold": float(demos.axis_hold),
                  **({"lane_credit": False} if args.no_lane_credit else {})}
            for replan in ("step", "event"):
                t0 = time.perf_counter()
                cells = {label: fly(cfg, args.worlds, args.seed, f, replan=replan, **kw)
                         for label, f in failures.items()}
                rows.append({"experiment": name, "replan": replan, **kw, "mode": args.mode,
                             "worlds": args.worlds, "seed": args.seed,
                             "lane_credit": replan == "step" and not args.no_lane_credit,
                             "results": cells})
                print(f"{name:10s} margin {margin:.2f} {replan:5s}: " + " | ".join(
                    f"{label} {100 * r['success_rate']:.1f} · {r['solve_time_mean']:.2f}"
                    for label, r in cells.items()) + f"  ({time.perf_counter() - t0:.0f} s)",
                      flush=True)
    if args.out is not None:
        print("wrote", write_json(args.out, rows))


if __name__ == "__main__":
    main()
