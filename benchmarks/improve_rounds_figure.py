"""Figure: the curve worlds' solve time over DAgger's rounds and the expert-iteration rounds
after them (``demos.improve_rounds``), one line per run, the planner on the same worlds.

Each run's ``learning_curve.csv`` holds a row per round (``dagger_round``) on the
``eval.curve_seed`` worlds, and the first row after pre-training is the actor kept. The task
and the curve worlds are the first run's (its ``config.yaml`` beside the curve).

    .venv/bin/python benchmarks/improve_rounds_figure.py \\
        --curves results/indoor1q_improved/learning_curve.csv \\
                 benchmarks/results/improve_rounds_s23_indoor1q_seed1_curve.csv \\
        --labels "seed 0" "seed 1" --dagger-rounds 12 --out figures/improve_rounds.png
"""

from __future__ import annotations

import argparse
from pathlib import Path


def rounds(path: Path) -> tuple[list[tuple[int, float]], float]:
    """([(round, solve s)] of the rounds, the kept actor's solve s: the first evaluation
    after pre-training)."""
    from runway_rl.training.artifacts import read_curve, without_dagger_rounds

    rows = read_curve(path)
    out = [(int(r["dagger_round"]), r["solve_time_mean"]) for r in rows
           if r.get("dagger_round") is not None]
    kept = next(r["solve_time_mean"] for r in without_dagger_rounds(rows)
                if r["solve_time_mean"] is not None)
    return out, kept


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--curves", type=Path, nargs="+", required=True)
    p.add_argument("--labels", nargs="+", required=True)
    p.add_argument("--dagger-rounds", type=int, default=12)
    p.add_argument("--out", type=Path, default=Path("figures/improve_rounds.png"))
    args = p.parse_args()
    if len(args.labels) != len(args.curves):
        p.error(f"--labels needs one label per curve ({len(args.curves)}), got {len(args.labels)}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from omegaconf import OmegaConf

    from runway_rl.evaluation.harness import evaluate
    from runway_rl.guidance import make_guidance
    from runway_rl.reporting.save import write_figure
    from runway_rl.training.validate import env_config

    # the task and the curve worlds of the first run (its config.yaml beside the curve)
    run_cfg = OmegaConf.load(args.curves[0].parent / "config.yaml")
    cfg, ev = env_config(run_cfg), run_cfg.eval
    planner = evaluate(cfg, make_guidance("planner", cfg), n_worlds=ev.n_worlds,
                       seed=ev.curve_seed, dynamics=ev.dynamics)["solve_time_mean"]
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for path, label in zip(args.curves, args.labels, strict=True):
        rs, kept = rounds(path)
        xs = [r for r, _ in rs if r >= 6]
        ys = [s for r, s in rs if r >= 6]
        line, = ax.plot(xs, ys, "o-", ms=4, label=f"{label} (kept: {kept:.2f} s)")
        ax.axhline(kept, color=line.get_color(), ls=":", lw=1)
    ax.axhline(planner, color="k", ls="--", lw=1, label=f"planner ({planner:.2f} s)")
    ax.axvline(args.dagger_rounds - 0.5, color="grey", lw=0.8)
    ax.text(args.dagger_rounds - 0.4, ax.get_ylim()[1], " expert iteration", va="top", fontsize=8)
    ax.text(args.dagger_rounds - 0.6, ax.get_ylim()[1], "DAgger (planner teaches) ", va="top",
            ha="right", fontsize=8)
    ax.set_xlabel("round")
    ax.set_ylabel(f"solve time on the {ev.n_worlds} curve worlds, s")
    ax.set_title(f"{run_cfg.name}: DAgger, then the lookahead over the actor teaches it",
                 fontsize=10)
    ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    print(f"wrote {write_figure(fig, args.out, dpi=120)}")


if __name__ == "__main__":
    main()
