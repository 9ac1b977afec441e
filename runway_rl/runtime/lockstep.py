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
from runway_rl.runtime.loop import GuidanceLoop, make_loop
from runway_rl.runtime.sim_vehicles import SimVehicles
from runway_rl.runtime.transport import make_ground_link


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


def fly_world(guidance, env_cfg, start, *, transport: str = "json", faults=None, failures=(),
              frame=None, max_ticks: int | None = None, on_tick=None, stalls: Collection[int] = (),
              **loop_kw) -> tuple[dict, GuidanceLoop, SimVehicles]:
    """One lockstep flight of ``guidance`` on ``env_cfg`` from ``start`` [Q, 2] m: a ground
    station (``make_loop(**loop_kw)``) and SITL vehicles (``faults``, ``failures``, ``frame``)
    over ``transport`` on 127.0.0.1, both sockets closed afterwards. on_tick(k, loop,
    vehicles) runs after the states of tick k went out. Returns (summary, loop, vehicles)."""
    clock, link = ManualClock(), make_ground_link(transport)
    try:
        loop = make_loop(guidance, env_cfg, link, clock, frame=frame, **loop_kw)
        vehicles = SimVehicles(env_cfg, link.address, start, clock, transport=transport,
                               failures=failures, faults=faults, frame=frame)
    except BaseException:
        link.close()
        raise
    hook = None if on_tick is None else (lambda k: on_tick(k, loop, vehicles))
    try:
        summary = fly_lockstep(loop, vehicles, clock, max_ticks=max_ticks, on_tick=hook,
                               stalls=stalls)
    finally:
        link.close()
        vehicles.close()
    return summary, loop, vehicles


__all__ = ["fly_lockstep", "fly_world"]
