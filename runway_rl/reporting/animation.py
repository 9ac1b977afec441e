"""Animation (GIF) of a recorded flight: tiles fill in as they are inspected."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.animation import FuncAnimation, PillowWriter

from runway_rl.reporting.record import Flight
from runway_rl.reporting.trajectories import draw_flight


def animate_flight(flight: Flight, out: Path, title: str, world: int = 0, fps: int = 10,
                   stride: int = 2) -> Path:
    """Write a GIF of world ``world``; one frame every ``stride`` steps (0.2 s each)."""
    env = flight.env
    n_steps = flight.positions.shape[0] - 1
    frames = list(range(0, n_steps + 1, stride)) + [n_steps]
    aspect = (env.cfg.width + 1) / (env.cfg.length + 1)
    fig, ax = plt.subplots(figsize=(8, max(2.8, 8 * aspect * 1.6)))

    def frame(i: int):
        ax.clear()
        draw_flight(ax, flight, world, upto=i)
        ax.set_title(f"{title} — t = {i * env.cfg.dt:.1f} s")
        return []

    anim = FuncAnimation(fig, frame, frames=frames, blit=False)
    out.parent.mkdir(parents=True, exist_ok=True)
    anim.save(out, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return out
