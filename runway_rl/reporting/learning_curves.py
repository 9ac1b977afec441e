"""Learning curves: evaluation return and solve time vs training episodes.

One line per seed (smoothed as in the paper), a band from the min to the max over seeds.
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
from runway_rl.training.artifacts import read_curve

PANELS = (("mean_return", "evaluation return (per quad)"),
          ("solve_time_mean", "solve time (s)"),
          ("success_rate", "success rate"))


def plot_learning_curves(curves: dict[str, list[Path]], out: Path, weight: float = 0.9,
                         x_key: str = "episodes") -> list[Path]:
    """curves: label → list of learning_curve.csv (one per seed). Writes PNG and PDF."""
    fig, axes = plt.subplots(1, len(PANELS), figsize=(4.2 * len(PANELS), 3.4))
    for label, files in curves.items():
        rows = [read_curve(f) for f in files]
        rows = [r for r in rows if r]
        if not rows:
            continue
        for ax, (key, title) in zip(axes, PANELS):
            xs, ys = [], []
            for r in rows:
                x = np.array([row.get(x_key) or 0.0 for row in r])
                y = ema([np.nan if row.get(key) is None else row[key] for row in r], weight)
                xs.append(x)
                ys.append(y)
                ax.plot(x, y, lw=1.0, alpha=0.8, label=label if len(xs) == 1 else None)
            if len(rows) > 1:
                grid = np.linspace(0, min(x[-1] for x in xs), 100)
                stack = np.stack([np.interp(grid, x, y) for x, y in zip(xs, ys)])
                ax.fill_between(grid, stack.min(0), stack.max(0), alpha=0.2)
            ax.set_title(title)
            ax.set_xlabel(f"training {x_key}")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, out)
