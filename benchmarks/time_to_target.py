"""Time to target: how long a training recipe takes to a held 90 % evaluation success.

    # train (one run after the other; each is a plain `python -m runway_rl.train`)
    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/time_to_target.py train \
        --recipes new paper --tasks indoor1q outdoor1q --seeds 0 1 --root runs/ttt
    # summarise finished (or killed) runs: table, JSON with --out, figure with --figure
    .venv/bin/python benchmarks/time_to_target.py summarize runs/ttt/*/* \
        --figure figures/time_to_target.png --out benchmarks/results/time_to_target.json

A run's learning curve is its periodic evaluation (``eval.n_worlds`` worlds of
``eval.curve_seed``, dynamics mode, failures as in training); with DAgger it includes the
actor after each round's fit (rows marked ``dagger_round``, from session 15 on; earlier runs
have one row after DAgger). Reported per run:
wall-clock (s since training started: collection, updates, periodic evaluations; the
evaluation before the first batch excluded) and updates until the success rate is
>= 90 % in 3 consecutive evaluations (the first of the three), the best periodic success,
and the final numbers of the exported policy on the 256 ``eval.seed`` worlds (eval.json,
dynamics mode). Runs whose eval.json is missing (killed) are read from their checkpoint.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# recipe -> overrides on top of each task's experiment config
RECIPES = {
    "paper": ["algo=d4pg", "demos=none"],  # the paper's Appendix A as is
    "fast": ["algo=d4pg_fast", "demos=none"],  # the default before the recipe work
    "new": ["algo=d4pg_finetune", "demos=planner_dagger"],  # the default (conf/config.yaml)
    # without demonstrations: the old default + the critic's LayerNorm
    "new_nodemos": ["algo=d4pg_fast", "algo.critic_layer_norm=true", "demos=none"],
    # demonstrations in the replay with Q-filtered BC, no DAgger (RLPD / DDPGfD style)
    "replay_demos": ["algo=d4pg_fast", "algo.critic_layer_norm=true", "demos=planner"],
}
# training budget per task (updates) for the recipes without DAgger; "new" (the default)
# trains for its experiment's own budget (conf/experiment/, conf/config.yaml)
BUDGET = {"indoor1q": 30_000, "outdoor1q": 60_000, "indoor2q": 40_000,
          "outdoor2q": 100_000, "outdoor2qf": 100_000}


# legend names of run folders (the parent directory of a run names its recipe)
LABELS = {"results": "new (default; results/)", "new": "new (default)",
          "fast": "fast (the previous default)", "paper": "paper (algo=d4pg)",
          "new400": "new, 400-300 actor", "greedy_replay": "fast + LN + greedy demos in replay",
          "fast_100k": "previous default, 100 k updates (AMD EPYC)"}


def held_target(curve: list[dict], target: float = 0.9, hold: int = 3):
    """First curve row from which ``hold`` consecutive evaluations reach ``target``."""
    run = 0
    for i, row in enumerate(curve):
        run = run + 1 if (row.get("success_rate") or 0.0) >= target else 0
        if run == hold:
            return curve[i - hold + 1]
    return None


def read_run(run_dir: Path) -> dict:
    """Curve and final numbers of a run directory (finished, or from its checkpoint)."""
    import csv

    curve_file, eval_file = run_dir / "learning_curve.csv", run_dir / "eval.json"
    if curve_file.is_file():
        with open(curve_file, newline="") as fh:
            curve = [{k: float(v) for k, v in r.items() if v not in ("", None)}
                     for r in csv.DictReader(fh)]
    else:
        from runway_rl.training.checkpoint import load_checkpoint

        curve = load_checkpoint(run_dir)["curve"]
    final = None
    if eval_file.is_file():
        final = json.loads(eval_file.read_text())["results"]["dynamics"]
    import yaml

    cfg = yaml.safe_load((run_dir / "config.yaml").read_text())
    return {"run": str(run_dir), "name": cfg["name"], "seed": cfg["seed"], "curve": curve,
            "final": final}


def summarize_run(info: dict) -> dict:
    curve = info["curve"]
    hit = held_target(curve)
    last = curve[-1] if curve else {}
    best = max((r.get("success_rate") or 0.0 for r in curve), default=0.0)
    f = info["final"] or {}
    return {"run": info["run"], "task": info["name"], "seed": info["seed"],
            "target_wall_s": hit["wall_s"] if hit else None,
            "target_updates": int(hit["updates"]) if hit else None,
            "updates": int(last.get("updates", 0)), "wall_s": last.get("wall_s"),
            "best_periodic_success": best,
            "final_success": f.get("success_rate"), "final_solve_s": f.get("solve_time_mean"),
            "final_n_worlds": f.get("n_worlds")}


def _fmt(x, spec):
    return "—" if x is None else format(x, spec)


def table(rows: list[dict]) -> str:
    head = ("| run | task | seed | to >= 90 % x3: min | updates | trained: min | updates | "
            "best periodic % | final success % | final solve s |\n|" + "---|" * 10)
    lines = [head]
    for r in rows:
        lines.append(
            f"| {Path(r['run']).parent.name}/{Path(r['run']).name} | {r['task']} | {r['seed']} "
            f"| {_fmt(r['target_wall_s'] and r['target_wall_s'] / 60, '.1f')} "
            f"| {_fmt(r['target_updates'], 'd')} | {_fmt(r['wall_s'] and r['wall_s'] / 60, '.1f')} "
            f"| {r['updates']} | {100 * r['best_periodic_success']:.0f} "
            f"| {_fmt(r['final_success'] and 100 * r['final_success'], '.1f')} "
            f"| {_fmt(r['final_solve_s'], '.1f')} |")
    return "\n".join(lines)


def figure(infos: list[dict], path: Path) -> None:
    """Success vs training wall-clock, one line per run, a panel per task."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = sorted({i["name"] for i in infos})
    fig, axes = plt.subplots(1, len(tasks), figsize=(5.5 * len(tasks), 4), squeeze=False)
    for ax, task in zip(axes[0], tasks):
        for info in (i for i in infos if i["name"] == task):
            xs = [r["wall_s"] / 60 for r in info["curve"]]
            ys = [100 * (r.get("success_rate") or 0.0) for r in info["curve"]]
            recipe = Path(info["run"]).parent.name
            ax.plot(xs, ys, label=f"{LABELS.get(recipe, recipe)}, seed {info['seed']}")
        ax.axhline(90, color="grey", lw=0.8, ls="--")
        ax.set(title=task, xlabel="training wall-clock (min, 2-core CPU)",
               ylabel="periodic evaluation success (%)", ylim=(-2, 102))
        ax.legend(fontsize=7)
    fig.tight_layout()
    from runway_rl.reporting.save import write_figure

    write_figure(fig, path, dpi=120)
    print(f"figure: {path}")


def train(args) -> None:
    for recipe in args.recipes:
        for task in args.tasks:
            for seed in args.seeds:
                run = Path(args.root) / recipe / f"{task}_s{seed}"
                if (run / "eval.json").exists():
                    print(f"done already: {run}")
                    continue
                budget = args.updates or (None if recipe == "new" else BUDGET[task])
                cap = [f"trainer.max_updates={budget}"] if budget else []
                over = [f"+experiment={task}", f"seed={seed}", *RECIPES[recipe], *cap,
                        "trainer.progress=false", f"hydra.run.dir={run}", *args.extra]
                if (run / "checkpoints" / "latest").exists():
                    over = [f"resume={run}", *cap]
                print("python -m runway_rl.train " + " ".join(over), flush=True)
                env = {**os.environ, "OMP_NUM_THREADS": "1"}
                subprocess.run([sys.executable, "-m", "runway_rl.train", *over], cwd=ROOT,
                               env=env, check=True)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("train", help="train recipes x tasks x seeds, one after the other")
    t.add_argument("--recipes", nargs="+", default=["new"], choices=sorted(RECIPES))
    t.add_argument("--tasks", nargs="+", default=["indoor1q", "outdoor1q"])
    t.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    t.add_argument("--updates", type=int, default=None, help="override the task's budget")
    t.add_argument("--root", default="runs/ttt")
    t.add_argument("extra", nargs="*", help="more overrides for every run")
    s = sub.add_parser("summarize", help="table (and JSON / figure) of run directories")
    s.add_argument("runs", nargs="+")
    s.add_argument("--out", default=None, help="write the rows as JSON here")
    s.add_argument("--figure", default=None, help="success vs wall-clock figure (PNG/PDF)")
    args = p.parse_args()
    if args.cmd == "train":
        train(args)
        return
    infos = [read_run(Path(r)) for r in args.runs if (Path(r) / "config.yaml").is_file()]
    rows = [summarize_run(i) for i in infos]
    print(table(rows))
    if args.out:
        from runway_rl.reporting.records import write_json

        write_json(Path(args.out), rows)
    if args.figure:
        figure(infos, Path(args.figure))


if __name__ == "__main__":
    main()
