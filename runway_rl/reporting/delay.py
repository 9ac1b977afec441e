"""The delay study: ``delay_curves.{png,pdf}`` and ``delay_final.{png,pdf}``.

Results ``results/delay_d{D}_hist`` and ``delay_d{D}_nohist`` (``studies.delay_result``),
each trained and evaluated (dynamics env) with the same command delay D (steps of 0.2 s).

* ``delay_curves``: learning curves (success rate, solve time vs training episodes,
  smoothed with 0.9), one colour per D, solid with the action history in the
  observation, dashed without;
* ``delay_final``: the final evaluation's success and solve time (dynamics, no failure)
  vs D, one line with and one without the history, the planner flying the same delay on
  the same worlds as a dotted reference.

Each is built when at least one delay result exists (a one-line note otherwise).
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from runway_rl.reporting.baselines import Baselines, stat
from runway_rl.reporting.grid_size import learned_stat
from runway_rl.reporting.save import save_figure
from runway_rl.reporting.smoothing import ema
from runway_rl.reporting.studies import DELAY_STEPS, delay_result, delay_results, note, result_runs
from runway_rl.training.artifacts import read_curve, without_dagger_rounds

PANELS = (("success_rate", "success rate (%)", 100.0), ("solve_time_mean", "solve time (s)", 1.0))
HISTORY = ((True, "with action history", "-"), (False, "without action history", "--"))
MODE = "dynamics"


def _runs(results: Path) -> dict[str, list[Path]]:
    return {n: result_runs(results, n) for n in delay_results()}


def delay_curves_figure(results: Path, out: Path, weight: float = 0.9,
                        x_key: str = "episodes") -> list[Path]:
    """Write ``out/delay_curves.{png,pdf}``; [] and a note without any delay result."""
    runs = _runs(results)
    if not any(runs.values()):
        note("delay_curves", f"no result in {results}/delay_d{{D}}_{{hist,nohist}}")
        return []
    fig, axes = plt.subplots(1, len(PANELS), figsize=(10, 3.8))
    for i, d in enumerate(DELAY_STEPS):
        for hist, label, ls in HISTORY:
            for j, run in enumerate(runs[delay_result(d, hist)]):
                f = run / "learning_curve.csv"
                rows = without_dagger_rounds(read_curve(f)) if f.is_file() else []
                if not rows:
                    continue
                x = np.array([r.get(x_key) or 0.0 for r in rows])
                for ax, (key, _, scale) in zip(axes, PANELS):
                    y = ema([math.nan if r.get(key) is None else r[key] for r in rows], weight)
                    ax.plot(x, scale * y, color=f"C{i}", ls=ls, lw=1.2,
                            label=f"D = {d}, {label}" if j == 0 else None)
    for ax, (_, title, _) in zip(axes, PANELS):
        ax.set_title(title)
        ax.set_xlabel(f"training {x_key}")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, out / "delay_curves")


def delay_final_figure(results: Path, out: Path, baselines: Baselines) -> list[Path]:
    """Write ``out/delay_final.{png,pdf}``; [] and a note without any delay result."""
    runs = _runs(results)
    if not any(runs.values()):
        note("delay_final", f"no result in {results}/delay_d{{D}}_{{hist,nohist}}")
        return []
    fig, (ax_s, ax_t) = plt.subplots(1, 2, figsize=(10, 3.6))
    for hist, label, ls in HISTORY:
        names = [delay_result(d, hist) for d in DELAY_STEPS]
        ax_s.plot(DELAY_STEPS, [100 * learned_stat(runs[n], MODE, "success_rate")
                                for n in names], "o", color="C0", ls=ls, label=label)
        ax_t.plot(DELAY_STEPS, [learned_stat(runs[n], MODE, "solve_time_mean") for n in names],
                  "o", color="C0", ls=ls, label=label)
    planner = []
    for d in DELAY_STEPS:  # the planner flies the delay of whichever result of D exists
        present = [runs[delay_result(d, h)][0] for h in (True, False) if runs[delay_result(d, h)]]
        b = baselines.of_run(present[0], ("planner",), [MODE]) if present else {}
        planner.append((stat(b, "planner", MODE, "success_rate"),
                        stat(b, "planner", MODE, "solve_time_mean")))
    ax_s.plot(DELAY_STEPS, [math.nan if s is None else 100 * s for s, _ in planner], "s",
              color="C1", ls=":", label="planner")
    ax_t.plot(DELAY_STEPS, [math.nan if t is None else t for _, t in planner], "s", color="C1",
              ls=":", label="planner")
    for ax, title in ((ax_s, "success rate (%)"), (ax_t, "solve time (s)")):
        ax.set_xticks(DELAY_STEPS)
        ax.set_xlabel("command delay D (steps of 0.2 s)")
        ax.set_title(f"{title}, {MODE} evaluation")
    ax_s.set_ylim(-5, 105)
    ax_t.set_ylim(bottom=0)
    ax_s.legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, out / "delay_final")


__all__ = ["HISTORY", "delay_curves_figure", "delay_final_figure"]
