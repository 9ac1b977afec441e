"""Trajectory plot: tiles shaded by inspection time, each quad's path dashed, failures marked."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Rectangle

from runway_rl.reporting.record import Flight
from runway_rl.reporting.save import save_figure


def draw_flight(ax, flight: Flight, world: int = 0, upto: int | None = None) -> None:
    """Draw world ``world`` of ``flight`` on ``ax`` (first ``upto`` steps if given)."""
    env = flight.env
    ex, ey = env.edges_x.numpy(), env.edges_y.numpy()
    t_ins = flight.inspect_time[world].numpy()
    t_end = upto * env.cfg.dt if upto is not None else np.inf
    finite = t_ins[np.isfinite(t_ins)]
    vmax = max(float(finite.max()) if finite.size else 1.0, 1e-6)
    cmap = plt.get_cmap("viridis")
    for j in range(len(ex) - 1):
        for k in range(len(ey) - 1):
            if not bool(env.mask[j, k]):
                continue
            t = t_ins[j, k]
            face = cmap(t / vmax) if np.isfinite(t) and t <= t_end else (0.92, 0.92, 0.92)
            ax.add_patch(Rectangle((ex[j], ey[k]), ex[j + 1] - ex[j], ey[k + 1] - ey[k],
                                   facecolor=face, edgecolor="white", lw=0.5))
    pos = flight.positions[:, world].numpy()
    alive = flight.alive[:, world].numpy()
    n = pos.shape[0] if upto is None else min(upto + 1, pos.shape[0])
    failure_labelled = False
    for q in range(pos.shape[1]):
        live = alive[:n, q]
        last = int(np.nonzero(live)[0].max()) if live.any() else 0
        ax.plot(pos[: last + 1, q, 0], pos[: last + 1, q, 1], "--", lw=1.2,
                color=f"C{q + 1}", label=f"quad {q}")
        ax.plot(pos[0, q, 0], pos[0, q, 1], "o", color=f"C{q + 1}", ms=5)
        if last + 1 < n:
            ax.plot(pos[last, q, 0], pos[last, q, 1], "x", color="red", ms=10, mew=2.5,
                    label=None if failure_labelled else "failure")
            failure_labelled = True
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    pad_x, pad_y = 0.25 * (ex[-1] - ex[0]), 0.6 * (ey[-1] - ey[0])
    xs, ys = pos[:n, :, 0], pos[:n, :, 1]
    ax.set_xlim(min(ex[0], xs.min()) - 0.05 * pad_x, max(ex[-1], xs.max()) + 0.05 * pad_x)
    ax.set_ylim(min(ey[0], ys.min()) - 0.1 * pad_y, max(ey[-1], ys.max()) + 0.1 * pad_y)


def plot_trajectory(flight: Flight, out: Path, title: str, world: int = 0) -> list[Path]:
    fig, ax = plt.subplots(figsize=(9, 4))
    draw_flight(ax, flight, world)
    # size the figure to the drawn extent (equal aspect), so no band of white is left around it
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    fig.set_size_inches(9, min(12.0, max(2.8, 7.5 * (y1 - y0) / (x1 - x0) + 1.2)))
    done = flight.done_time[world]
    ax.set_title(f"{title} — " + (f"solved in {float(done):.1f} s" if not done.isnan()
                                  else "not solved"))
    ax.legend(fontsize=7, loc="upper right")
    sm = plt.cm.ScalarMappable(cmap="viridis")
    finite = flight.inspect_time[world][~flight.inspect_time[world].isnan()]
    sm.set_clim(0, float(finite.max()) if finite.numel() else 1.0)
    fig.colorbar(sm, ax=ax, label="inspected at (s)", fraction=0.03)
    fig.tight_layout()
    return save_figure(fig, out)
