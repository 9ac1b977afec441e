"""Clocks of the decision loop and the simulated vehicles, in mission seconds.

``RealClock`` reads ``time.monotonic`` scaled by ``time_scale`` (1 = real time; 10 = ten
mission seconds per wall second, for fast runs of the CLIs). ``ManualClock`` only moves
when told to (lockstep runs and tests). Both have ``now()`` (s), ``sleep_until(t)`` and
``spin_until(t)`` (a busy wait on the real clock).
"""

from __future__ import annotations

import math
import time


class RealClock:
    """Monotonic mission time: now() = time_scale · (monotonic() − start), s."""

    def __init__(self, time_scale: float = 1.0):
        if not (isinstance(time_scale, (int, float)) and math.isfinite(time_scale)
                and time_scale > 0):
            raise ValueError(f"time_scale must be a finite number > 0 (got {time_scale!r})")
        self.time_scale = float(time_scale)
        self._start = time.monotonic()

    def now(self) -> float:
        return (time.monotonic() - self._start) * self.time_scale

    def sleep_until(self, t: float) -> None:
        """Sleep until mission time t (s); returns at once if it has passed."""
        wait = (t - self.now()) / self.time_scale
        if wait > 0:
            time.sleep(wait)

    def spin_until(self, t: float) -> None:
        """Busy-wait until mission time t (s): no context switch, the core and its caches
        stay with this thread (for the last ~ms before a deadline)."""
        while self.now() < t:
            pass


class ManualClock:
    """Mission time that advances only through ``advance`` / ``sleep_until`` (s).

    Kept in integer microseconds, so that 50 steps of 0.2 s make exactly 10.0 s."""

    time_scale = 1.0

    def __init__(self, t: float = 0.0):
        self._us = round(float(t) * 1e6)

    def now(self) -> float:
        return self._us / 1e6

    def sleep_until(self, t: float) -> None:
        self._us = max(self._us, round(float(t) * 1e6))

    def spin_until(self, t: float) -> None:
        self.sleep_until(t)

    def advance(self, dt: float) -> None:
        self._us += round(float(dt) * 1e6)


__all__ = ["ManualClock", "RealClock"]
