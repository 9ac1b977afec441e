"""Table-1-style table of the three baselines beside the paper's numbers and the bound.

    .venv/bin/python benchmarks/baselines_table.py                # all cases, 256 worlds
    .venv/bin/python benchmarks/baselines_table.py --n-worlds 64 --cases outdoor1q

Cases: the tasks of the experiments indoor1q, indoor2q, outdoor1q, outdoor2qn (2 quads,
no failure), outdoor2q with quad 0 failing at 20 s, shape_c and shape_l (conf/experiment/),
each in kinematics and dynamics mode, on the seeded worlds of the training's final
evaluation (eval.seed, eval.final_n_worlds of conf/eval). A second table runs the planner
from the start points of docs/paper.md's "coverage-time reference points" (what is
physically achievable). Prints both; ``--out DIR`` also writes baselines.{md,json}.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import torch

from runway_rl.envs import RunwayInspectionEnv
from runway_rl.evaluation import evaluate
from runway_rl.evaluation.harness import run_episodes
from runway_rl.experiments import compose_config, experiment_env
from runway_rl.guidance import make_guidance
from runway_rl.reporting.paper import REFERENCE_POINTS, paper_row, paper_times
from runway_rl.reporting.records import write_json
from runway_rl.reporting.tables import EVAL_COLUMNS, eval_row, markdown_table

# experiment name: the scripted failure it is flown with (the task is the experiment's env)
CASES = {"indoor1q": None, "indoor2q": None, "outdoor1q": None, "outdoor2qn": None,
         "outdoor2q": (0, 20.0), "shape_c": None, "shape_l": None}
GUIDANCES = ("zigzag", "planner", "greedy")
REFERENCE_COLUMNS = ["reference start", "delay D", "achievable s (docs/paper.md)", "planner s",
                     "planner − achievable s"]


def baselines(cases, modes, n_worlds: int, seed: int) -> tuple[list, dict]:
    rows, raw = [], {}
    for case in cases:
        failure, cfg = CASES[case], experiment_env(case)
        for g in GUIDANCES:
            paper = paper_times(paper_row(case, g, failure=failure is not None))
            for mode in modes:
                t0 = time.perf_counter()
                s = evaluate(cfg, make_guidance(g, cfg), n_worlds=n_worlds, seed=seed,
                             dynamics=mode, failure=failure)
                s["wall_s"] = time.perf_counter() - t0
                raw[f"{case}/{g}/{mode}"] = s
                rows.append(eval_row(case, g, s, paper))
                print(f"{case:11s} {g:8s} {mode:10s} success {s['success_rate']:.3f} "
                      f"time {s['solve_time_mean']} ({s['wall_s']:.1f} s)", flush=True)
    return rows, raw


def reference_points() -> list[list[str]]:
    rows = []
    for label, case, start, ref in REFERENCE_POINTS:
        for d, ref_t in zip((0, 3), ref):
            cfg = experiment_env(case, delay_steps=d)
            half = torch.tensor([cfg.length / 2, cfg.width / 2], dtype=torch.float64)
            init = (torch.tensor(start, dtype=torch.float64) * half).unsqueeze(0)
            env = RunwayInspectionEnv(cfg, batch_size=1, seed=0)
            w = run_episodes(env, make_guidance("planner", cfg), init, torch.full((1, 1), -1))
            ours = float(w["solve_time"][0]) if bool(w["success"][0]) else float("nan")
            rows.append([label, str(d), f"{ref_t:.1f}", f"{ours:.1f}", f"{ours - ref_t:+.1f}"])
    return rows


def main(argv=None) -> None:
    ev = compose_config().eval
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-worlds", type=int, default=ev.final_n_worlds)
    ap.add_argument("--seed", type=int, default=ev.seed)
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--modes", nargs="+", default=["kinematics", "dynamics"])
    ap.add_argument("--out", type=Path, default=None, help="also write baselines.{md,json}")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    rows, raw = baselines(args.cases, args.modes, args.n_worlds, args.seed)
    table = markdown_table(EVAL_COLUMNS, rows)
    ref_md = markdown_table(REFERENCE_COLUMNS, reference_points())
    wall = time.perf_counter() - t0
    machine = (f"{platform.node() or 'host'}: {platform.processor() or platform.machine()}, "
               f"{os.cpu_count()} CPUs, torch {torch.__version__}, 1 thread")
    print()
    print(table)
    print(ref_md)
    print(f"{len(rows)} evaluations of {args.n_worlds} worlds (seed {args.seed}) in {wall:.0f} s"
          f" on {machine}")
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "baselines.md").write_text(table + "\n" + ref_md)
        write_json(args.out / "baselines.json", {"machine": machine, "seed": args.seed,
                                                 "n_worlds": args.n_worlds, "wall_s": wall,
                                                 "results": raw})
        print(json.dumps({"wrote": [str(args.out / "baselines.md"),
                                    str(args.out / "baselines.json")]}))


if __name__ == "__main__":
    main()
