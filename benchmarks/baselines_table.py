"""Table-1-style table of the three baselines beside the paper's numbers and the bound.

    .venv/bin/python benchmarks/baselines_table.py                # all cases, 256 worlds
    .venv/bin/python benchmarks/baselines_table.py --n-worlds 64 --cases outdoor1q

Cases (the issue's "Done when"): indoor 1Q / 2Q, outdoor 1Q / 2Q without and with quad 0
failing at 20 s, C and L shapes (outdoor geometry, 2 quads), each in kinematics and
dynamics mode, on the seeded worlds of the training's final evaluation (eval.seed,
256 worlds). A second table runs the planner from the start points of PAPER.md's
"coverage-time reference points" (what is physically achievable).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import torch

from runway_rl.envs import RunwayInspectionEnv, preset
from runway_rl.evaluation import evaluate
from runway_rl.evaluation.harness import run_episodes
from runway_rl.evaluation.report import markdown_table, paper_times, table_row, write_json
from runway_rl.guidance import make_guidance
from runway_rl.paper import paper_row
from runway_rl.training.schema import EvalConfig

# name: (preset, overrides, failure, paper case key)
CASES = {
    "indoor1q": ("indoor", {}, None, "indoor1q"),
    "indoor2q": ("indoor", {"n_agents": 2}, None, "indoor2q"),
    "outdoor1q": ("outdoor", {}, None, "outdoor1q"),
    "outdoor2qn": ("outdoor", {"n_agents": 2}, None, "outdoor2qn"),
    "outdoor2q": ("outdoor", {"n_agents": 2}, (0, 20.0), "outdoor2q"),
    "shape_c": ("outdoor", {"n_agents": 2, "shape": "C"}, None, "shape_c"),
    "shape_l": ("outdoor", {"n_agents": 2, "shape": "L"}, None, "shape_l"),
}
GUIDANCES = ("zigzag", "planner", "greedy")
# PAPER.md reference points: (preset, start as fractions of (L/2, W/2), time no delay / D = 3)
REFERENCE = [
    ("outdoor 1Q, corner", "outdoor", [[-1.0, -1.0]], (25.6, 26.2)),
    ("outdoor 1Q, centre", "outdoor", [[0.0, 0.0]], (34.4, 35.0)),
    ("indoor 1Q, corner", "indoor", [[-1.0, -1.0]], (9.0, 9.6)),
    ("indoor 1Q, centre", "indoor", [[0.0, 0.0]], (9.4, 10.0)),
]


def baselines(cases, modes, n_worlds: int, seed: int) -> tuple[list, dict]:
    rows, raw = [], {}
    for case in cases:
        base, kw, failure, key = CASES[case]
        cfg = preset(base, **kw)
        for g in GUIDANCES:
            paper = paper_times(paper_row(key, g, failure=failure is not None))
            for mode in modes:
                t0 = time.perf_counter()
                s = evaluate(cfg, make_guidance(g, cfg), n_worlds=n_worlds, seed=seed,
                             dynamics=mode, failure=failure)
                s["wall_s"] = time.perf_counter() - t0
                raw[f"{case}/{g}/{mode}"] = s
                rows.append(table_row(case, g, s, paper))
                print(f"{case:11s} {g:8s} {mode:10s} success {s['success_rate']:.3f} "
                      f"time {s['solve_time_mean']} ({s['wall_s']:.1f} s)", flush=True)
    return rows, raw


def reference_points() -> list[list[str]]:
    rows = []
    for label, base, start, ref in REFERENCE:
        for d, ref_t in zip((0, 3), ref):
            cfg = preset(base, delay_steps=d)
            half = torch.tensor([cfg.length / 2, cfg.width / 2], dtype=torch.float64)
            init = (torch.tensor(start, dtype=torch.float64) * half).unsqueeze(0)
            env = RunwayInspectionEnv(cfg, batch_size=1, seed=0)
            w = run_episodes(env, make_guidance("planner", cfg), init, torch.full((1, 1), -1))
            ours = float(w["solve_time"][0]) if bool(w["success"][0]) else float("nan")
            rows.append([label, str(d), f"{ref_t:.1f}", f"{ours:.1f}", f"{ours - ref_t:+.1f}"])
    return rows


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-worlds", type=int, default=EvalConfig().final_n_worlds)
    ap.add_argument("--seed", type=int, default=EvalConfig().seed)
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--modes", nargs="+", default=["kinematics", "dynamics"])
    ap.add_argument("--out", type=Path, default=None, help="also write baselines.{md,json}")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    rows, raw = baselines(args.cases, args.modes, args.n_worlds, args.seed)
    table = markdown_table(rows)
    ref = reference_points()
    ref_md = ("| reference start | delay D | achievable s (PAPER.md) | planner s | planner − "
              "achievable s |\n|---|---|---|---|---|\n"
              + "".join("| " + " | ".join(r) + " |\n" for r in ref))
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
