"""Alias of ``runway_rl.reporting.record`` (see ``runway_rl/plots/__init__.py``)."""

from runway_rl.reporting.record import Flight, record_flight

__all__ = ["Flight", "record_flight"]
