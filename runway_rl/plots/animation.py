"""Alias of ``runway_rl.reporting.animation`` (see ``runway_rl/plots/__init__.py``)."""

from runway_rl.reporting.animation import animate_flight

__all__ = ["animate_flight"]
