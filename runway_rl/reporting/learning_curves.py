"""Learning curves: evaluation return and solve time vs training episodes.

One line per seed (smoothed as in the paper when it has at least ``min_points``
evaluations; a short curve is drawn as measured, with markers: the exponential smoothing of
a few points is dominated by the first, pre-training one — a 99 % policy evaluated 4 times
drew as 27 %), a band from the min to the max over seeds.
Input: ``learning_curve.csv`` files written by the training run (one per seed).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from runway_rl.reporting.save import save_figure
from runway_rl.reporting.smoothing import ema
from runway_rl.training.artifacts import read_curve, without_dagger_rounds

PANELS = (("mean_return", "evaluation return (per quad)"),
          ("solve_time_mean", "solve time (s)"),
          ("success_rate", "success rate"))


def curve_values(rows: list[dict], key: str, weight: float = 0.9,
                 min_points: int = 10) -> np.ndarray:
    """The plotted values of ``key`` over a curve's rows [T]: the paper's exponential
    smoothing when T >= min_points, else the values as measured (NaN where missing)."""
    y = [np.nan if row.get(key) is None else row[key] for row in rows]
    return ema(y, weight) if len(rows) >= min_points else np.asarray(y, dtype=float)


def plot_learning_curves(curves: dict[str, list[Path]], out: Path, weight: float = 0.9,
                         x_key: str = "episodes", min_points: int = 10) -> list[Path]:
    """curves: label → list of learning_curve.csv (one per seed). Writes PNG and PDF."""
    fig, axes = plt.subplots(1, len(PANELS), figsize=(4.2 * len(PANELS) + 2.2, 3.4))
    for label, files in curves.items():
        rows = [without_dagger_rounds(read_curve(f)) for f in files]  # x: episodes
        rows = [r for r in rows if r]
        if not rows:
            continue
        for ax, (key, title) in zip(axes, PANELS):
            xs, ys = [], []
            for r in rows:
                x = np.array([row.get(x_key) or 0.0 for row in r])
                y = curve_values(r, key, weight, min_points)
                xs.append(x)
                ys.append(y)
                ax.plot(x, y, lw=1.0, alpha=0.8, marker="." if len(r) < min_points else None,
                        label=label if len(xs) == 1 and ax is axes[0] else None)
            if len(rows) > 1:
                grid = np.linspace(0, min(x[-1] for x in xs), 100)
                stack = np.stack([np.interp(grid, x, y) for x, y in zip(xs, ys)])
                ax.fill_between(grid, stack.min(0), stack.max(0), alpha=0.2)
            ax.set_title(title)
            ax.set_xlabel(f"training {x_key}")
    fig.legend(loc="center right", fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0, 1 - 2.2 / fig.get_figwidth(), 1))
    return save_figure(fig, out)
