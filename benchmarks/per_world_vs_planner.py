"""Per world: how much faster or slower a trained policy flies than the planner.

A mean solve time hides where the time goes. This flies the policy and the planner
(``replan=event``, the Table 1 baseline) on the same seeded worlds, in dynamics mode, without a
failure. For every world both finish it takes the difference policy − planner, in s. It
writes a JSON summary (counts faster / equal / slower, quantiles, the mean with a paired
bootstrap 95 % interval and with the k slowest worlds left out, the slowest worlds) and a figure: the differences sorted, one line
per run.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/per_world_vs_planner.py \\
        --runs results/indoor1q_improved12x128 results/indoor1q --labels "12 x 128" default \\
        --out figures/per_world_vs_planner.png --json benchmarks/results/per_world_vs_planner.json

The worlds are the run's ``eval.seed`` (256 by default, as its eval.json), or ``--seed`` /
``--worlds``. A run may be an ensemble's directory (``python -m runway_rl.ensemble``). Solve
times are whole steps (dt = 0.2 s), so many worlds tie.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

TRIMS = (0, 1, 3, 5, 10)  # slowest worlds left out of the trimmed means


def per_world_solve(cfg, guidance, n_worlds: int, seed: int) -> tuple[torch.Tensor, torch.Tensor]:
    """(success [B] bool, solve time [B] s) of ``guidance`` on the seeded worlds, no failure."""
    from runway_rl.evaluation.harness import fly_seeded_worlds

    out = fly_seeded_worlds(cfg, guidance, n_worlds, seed)[1]
    return out["success"].cpu(), out["solve_time"].cpu().double()


def bootstrap_ci(d: torch.Tensor, resamples: int = 10_000, seed: int = 0) -> list[float]:
    """95 % interval of the mean of d [N] (s): the worlds resampled with replacement (paired:
    each world keeps both its flights), a fixed generator."""
    g = torch.Generator().manual_seed(seed)
    idx = torch.randint(d.numel(), (resamples, d.numel()), generator=g)
    means = d[idx].mean(1)
    return [round(float(x), 4) for x in torch.quantile(means, torch.tensor([0.025, 0.975], dtype=d.dtype))]


def compare(policy_ok, policy_s, planner_ok, planner_s) -> dict:
    """Summary of policy − planner over the worlds both finish (s)."""
    both = policy_ok & planner_ok
    d = (policy_s - planner_s)[both]
    worst = torch.argsort(torch.where(both, policy_s - planner_s, -torch.inf), descending=True)
    asc = torch.sort(d).values
    q = torch.tensor([0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0], dtype=d.dtype)
    eps = 1e-6  # s: the times are whole steps of 0.2 s
    return {
        "worlds": int(both.numel()), "both_finish": int(both.sum()),
        "policy_success": float(policy_ok.double().mean()),
        "planner_success": float(planner_ok.double().mean()),
        "policy_solve_s": float(policy_s[both].mean()), "planner_solve_s": float(planner_s[both].mean()),
        "faster": int((d < -eps).sum()), "equal": int((d.abs() <= eps).sum()),
        "slower": int((d > eps).sum()),
        "quantiles_s": {f"{float(p):.2f}": round(float(v), 3) for p, v in zip(q, torch.quantile(d, q))},
        "mean_diff_s": float(d.mean()),
        "mean_diff_ci95_s": bootstrap_ci(d),
        "mean_diff_without_slowest_s": {str(k): float(asc[:asc.numel() - k].mean())
                                        for k in TRIMS if k < asc.numel()},
        "slowest_worlds": [[int(w), round(float(policy_s[w] - planner_s[w]), 2)]
                           for w in worst[:10].tolist() if bool(both[w])],
        "diffs_sorted_s": [round(float(x), 3) for x in asc],
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--runs", type=Path, nargs="+", required=True, help="run dirs (policy.pt)")
    p.add_argument("--labels", nargs="+", required=True)
    p.add_argument("--worlds", type=int, default=None, help="default: the run's eval.final_n_worlds")
    p.add_argument("--seed", type=int, default=None,
                   help="the worlds' seed (default: the run's eval.seed); another seed flies "
                        "worlds no run was evaluated or selected on")
    p.add_argument("--out", type=Path, default=Path("figures/per_world_vs_planner.png"))
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args()
    if len(args.labels) != len(args.runs):
        p.error(f"--labels needs one label per run ({len(args.runs)}), got {len(args.labels)}")
    torch.set_num_threads(1)
    from runway_rl.evaluation.harness import evaluation_config
    from runway_rl.guidance import make_guidance
    from runway_rl.training.artifacts import load_policy, run_config

    summaries, planners = {}, {}
    for run, label in zip(args.runs, args.labels, strict=True):
        actor, env_cfg = load_policy(run)  # a run directory or an ensemble's
        ev = run_config(run).eval
        cfg = evaluation_config(env_cfg, "dynamics", None)
        n = args.worlds or int(ev.final_n_worlds)
        seed = int(ev.seed) if args.seed is None else args.seed
        key = (repr(cfg), n, seed)
        if key not in planners:  # runs of one task share the planner's flights
            planners[key] = per_world_solve(cfg, make_guidance("planner", cfg), n, seed)
        s = compare(*per_world_solve(cfg, actor, n, seed), *planners[key])
        s.update(run=str(run), seed=seed)
        summaries[label] = s
        print(f"{label}: {s['faster']} worlds faster, {s['equal']} equal, {s['slower']} slower than "
              f"the planner; mean {s['mean_diff_s']:+.3f} s (95 % {s['mean_diff_ci95_s']}), without the 5 slowest "
              f"{s['mean_diff_without_slowest_s'].get('5', float('nan')):+.3f} s")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(summaries, indent=1) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from runway_rl.reporting.save import write_figure

    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for label, s in summaries.items():
        d = s["diffs_sorted_s"]
        ax.step(range(len(d)), d, where="mid",
                label=f"{label}: mean {s['mean_diff_s']:+.2f} s, median "
                      f"{s['quantiles_s']['0.50']:+.2f} s")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_xlabel("worlds both finish, sorted")
    ax.set_ylabel("policy − planner solve time (s)")
    worlds = sorted({(v["worlds"], v["seed"]) for v in summaries.values()})
    where = ", ".join(f"{w} worlds of seed {sd}" for w, sd in worlds)
    ax.set_title(f"Per world against the planner ({where}; dynamics, no failure)", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    print(f"wrote {write_figure(fig, args.out, dpi=120)}")


if __name__ == "__main__":
    main()
