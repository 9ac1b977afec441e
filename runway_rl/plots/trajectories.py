"""Alias of ``runway_rl.reporting.trajectories`` (see ``runway_rl/plots/__init__.py``)."""

from runway_rl.reporting.trajectories import draw_flight, plot_trajectory

__all__ = ["draw_flight", "plot_trajectory"]
