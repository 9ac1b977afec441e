"""Runtime and simulated vehicles interleaved on one ``ManualClock``: deterministic flights.

The two sides still talk only through their UDP sockets on 127.0.0.1; the clock moves by
dt per tick, so a flight is reproducible to the bit and takes CPU time only:

    vehicles.publish()                         # states at t = 0
    repeat: vehicles.pump(); loop.tick(); vehicles.step(); clock.advance(dt);
            vehicles.publish()

(``stalls``: after these ticks the vehicles neither step nor publish, as a real-time SITL
whose steps move later leaves the ground station one tick without a new state.)

Per tick the ground station decides on the states published at the tick's time and the
vehicles apply the command before their next step, as the in-process evaluation does
(``evaluation.harness``), so without faults the two fly the same flight.
"""

from __future__ import annotations

from collections.abc import Callable, Collection

from runway_rl.runtime.clock import ManualClock
from runway_rl.runtime.loop import GuidanceLoop
from runway_rl.runtime.sim_vehicles import SimVehicles


def fly_lockstep(loop: GuidanceLoop, vehicles: SimVehicles, clock: ManualClock,
                 max_ticks: int | None = None,
                 on_tick: Callable[[int], None] | None = None,
                 stalls: Collection[int] = ()) -> dict:
    """Fly until the loop ends (or ``max_ticks``); returns the loop's summary.

    on_tick(k) runs after the vehicles published the states for tick k (e.g. to inject
    extra packets, or to read them off the link: lost states). After each tick in
    ``stalls`` the vehicles neither step nor publish. The loop holds every quad at the end,
    even on an exception; the vehicles read those holds before this returns.
    """
    if not isinstance(clock, ManualClock):
        raise TypeError("fly_lockstep needs a ManualClock")
    limit = max_ticks if max_ticks is not None else loop.max_steps + 10
    vehicles.publish()
    try:
        for k in range(limit):
            if on_tick is not None:
                on_tick(k)
            vehicles.pump()
            loop.tick()
            if loop.finished:
                break
            stall = k in stalls
            if not stall:
                vehicles.step()
            clock.advance(loop.dt)
            if not stall:
                vehicles.publish()
    finally:
        loop.finish()
        vehicles.take_setpoints()  # the vehicles take the holds
    return loop.summary()


__all__ = ["fly_lockstep"]
