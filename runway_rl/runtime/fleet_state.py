"""What the ground station knows of each quad: latest state, health, and the packet checks.

Every received message goes through ``FleetState.ingest``. A state is accepted only if it
is from a known system id, finite, within ``Limits`` (runway frame), newer than the last
accepted one of that quad (by the vehicle's ``time_boot_ms``) and not stale; anything else
is counted under one of ``BAD_REASONS``, logged (the first few of each reason, then at
every power of ten) and ignored:

* malformed / unsupported: undecodable, or a message the ground station does not take;
* unknown_vehicle: a system id that is not one of the fleet's;
* non_finite: NaN or inf in a state; out_of_bounds: a position or speed beyond ``Limits``;
* duplicate / out_of_order: the same / an older ``time_boot_ms`` than the last accepted;
* stale: delayed in transit by more than ``stale_after`` s, judged against the vehicle's
  clock offset (the smallest receive-time − vehicle-time seen so far for that quad).

Health: a quad is "waiting" until first heard, then "ok"; once the mission has started it
is "failed" when silent (no accepted state) for ``failure_timeout`` s ("timeout"), when its
heartbeat reports a failsafe (MAV_STATE critical, emergency, poweroff, flight termination)
or a landed state (standby or disarmed), or when it was never heard at the start
("never_heard"). A failed quad that is heard again (a fresh state, and a healthy heartbeat
if it sends any) is logged as back; it rejoins only with ``rejoin=True``, else it stays
failed (parked in the observation, held). A vehicle whose clock restarts (a reboot) sends
out-of-order states until its clock passes the last accepted time.
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from dataclasses import dataclass, field

from runway_rl.runtime.frames import RunwayFrame
from runway_rl.runtime.transport import (
    Address,
    BadPacket,
    Heartbeat,
    Message,
    Setpoint,
    VehicleState,
)

log = logging.getLogger("runway_rl.runtime")

BAD_REASONS = ("malformed", "unsupported", "unknown_vehicle", "non_finite", "out_of_bounds",
               "duplicate", "out_of_order", "stale")
WAITING, OK, FAILED = "waiting", "ok", "failed"


@dataclass(frozen=True)
class Limits:
    """Plausible states in the runway frame: |x| <= position[0] m, |y| <= position[1] m,
    each velocity component within ±speed m/s."""

    position: tuple[float, float]
    speed: float

    def __post_init__(self):
        ok = (len(self.position) == 2 and all(math.isfinite(v) and v > 0 for v in self.position)
              and math.isfinite(self.speed) and self.speed > 0)
        if not ok:
            raise ValueError(f"limits must be position [x_max, y_max] m > 0 and speed m/s > 0 "
                             f"(got position={list(self.position)}, speed={self.speed})")

    @classmethod
    def for_task(cls, p_scale, vel_max: float, position=None, speed=None) -> Limits:
        """Defaults: 3x the env's position scale p_scale [2] m (the larger of the start box
        and the park point), 3x vel_max m/s."""
        pos = tuple(float(v) for v in (position if position is not None
                                       else [3 * float(s) for s in p_scale]))
        return cls(pos, float(speed if speed is not None else 3 * vel_max))


@dataclass
class Quad:
    """One quad's track. Positions/velocities in the runway frame (m, m/s)."""

    index: int
    sysid: int
    status: str = WAITING
    pos: tuple[float, float] = (0.0, 0.0)
    vel: tuple[float, float] = (0.0, 0.0)
    time_ms: int = -1  # vehicle time of the last accepted state
    recv: float | None = None  # clock time (s) of the last accepted state
    offset: float | None = None  # s: smallest (receive time − vehicle time) seen
    addr: Address | None = None  # where its packets come from (commands go there)
    heartbeat: Heartbeat | None = None
    fail_reason: str | None = None
    fail_time: float | None = None
    back: bool = False  # heard again after failing, not rejoined
    rejoined: bool = False  # set for the tick at which it rejoined
    accepted: int = 0
    bad: Counter = field(default_factory=Counter)

    @property
    def healthy_heartbeat(self) -> bool:
        hb = self.heartbeat
        return hb is None or not (hb.failsafe or hb.landed)


class FleetState:
    """Tracks of the quads with system ids ``sysids`` (quad i has sysids[i]).

    frame: the vehicles' NED -> runway map; limits: plausible states; failure_timeout,
    stale_after: s; rejoin: whether a failed quad that comes back flies again.
    """

    def __init__(self, sysids, frame: RunwayFrame, limits: Limits, failure_timeout: float = 1.0,
                 stale_after: float = 0.5, rejoin: bool = False, log_first: int = 5):
        sysids = [int(s) for s in sysids]
        if len(set(sysids)) != len(sysids) or not all(1 <= s <= 254 for s in sysids):
            raise ValueError(f"vehicles must be distinct system ids in [1, 254] (got {sysids})")
        for name, v in (("failure_timeout", failure_timeout), ("stale_after", stale_after)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number of seconds > 0 (got {v!r})")
        self.frame, self.limits = frame, limits
        self.failure_timeout, self.stale_after = float(failure_timeout), float(stale_after)
        self.rejoin = bool(rejoin)
        self.quads = [Quad(i, s) for i, s in enumerate(sysids)]
        self._by_sysid = {q.sysid: q for q in self.quads}
        self.bad: Counter = Counter()
        self.accepted = 0
        self.started = False
        self.events: list[dict] = []
        self._log_first = log_first

    # ------------------------------------------------------------------ input
    def ingest(self, msg: Message, addr: Address | None, now: float) -> bool:
        """Check and take one message received at clock time ``now`` (s). True if taken."""
        if isinstance(msg, VehicleState):
            return self._state(msg, addr, now)
        if isinstance(msg, Heartbeat):
            return self._heartbeat(msg, addr, now)
        if isinstance(msg, BadPacket):
            return self._reject(msg.reason, msg.detail, None)
        if isinstance(msg, Setpoint):
            return self._reject("unsupported", "a setpoint sent to the ground station", None)
        return self._reject("unsupported", f"{type(msg).__name__}", None)

    def _reject(self, reason: str, detail: str, quad: Quad | None) -> bool:
        self.bad[reason] += 1
        if quad is not None:
            quad.bad[reason] += 1
        n = self.bad[reason]
        if n <= self._log_first or math.log10(n).is_integer():
            who = f"quad {quad.index} (sysid {quad.sysid}): " if quad is not None else ""
            log.warning("ignored packet #%d %s: %s%s", n, reason, who, detail)
        return False

    def _state(self, s: VehicleState, addr, now: float) -> bool:
        q = self._by_sysid.get(s.sysid)
        if q is None:
            return self._reject("unknown_vehicle", f"state from sysid {s.sysid}", None)
        values = (*s.pos, *s.vel)
        if not all(math.isfinite(v) for v in values):
            return self._reject("non_finite", f"state {values}", q)
        fr = self.frame
        pos = fr.ned_to_runway(s.pos[0], s.pos[1])
        vel = fr.vector_to_runway(s.vel[0], s.vel[1])
        lim = self.limits
        if (abs(pos[0]) > lim.position[0] or abs(pos[1]) > lim.position[1]
                or max(abs(vel[0]), abs(vel[1])) > lim.speed):
            return self._reject("out_of_bounds", f"position {pos} m, velocity {vel} m/s "
                                f"(limits ±{list(lim.position)} m, ±{lim.speed} m/s)", q)
        if q.time_ms >= 0 and s.time_ms <= q.time_ms:
            reason = "duplicate" if s.time_ms == q.time_ms else "out_of_order"
            return self._reject(reason, f"time_boot_ms {s.time_ms} after {q.time_ms}", q)
        lag = now - s.time_ms / 1000.0
        if q.offset is not None and lag - q.offset > self.stale_after:
            return self._reject("stale", f"{lag - q.offset:.3f} s late "
                                f"(stale_after {self.stale_after} s)", q)
        q.offset = lag if q.offset is None else min(q.offset, lag)
        q.pos, q.vel, q.time_ms, q.recv = pos, vel, s.time_ms, now
        if addr is not None:
            q.addr = tuple(addr)
        q.accepted += 1
        self.accepted += 1
        if q.status == WAITING:
            q.status = OK
            self._event(q, "heard", now)
        elif q.status == FAILED:
            self._maybe_back(q, now)
        return True

    def _heartbeat(self, hb: Heartbeat, addr, now: float) -> bool:
        q = self._by_sysid.get(hb.sysid)
        if q is None:
            return self._reject("unknown_vehicle", f"heartbeat from sysid {hb.sysid}", None)
        if not (0 <= hb.system_status <= 8 and 0 <= hb.base_mode <= 255):
            return self._reject("malformed", f"heartbeat system_status {hb.system_status}, "
                                f"base_mode {hb.base_mode}", q)
        q.heartbeat = hb
        if addr is not None and q.addr is None:
            q.addr = tuple(addr)
        if q.status == OK and self.started and not q.healthy_heartbeat:
            self._fail(q, "failsafe" if hb.failsafe else "landed", now)
        elif q.status == FAILED:
            self._maybe_back(q, now)
        return True

    # ----------------------------------------------------------------- health
    def start(self, now: float) -> None:
        """The mission starts: quads never heard, or reporting a failsafe or landed state,
        are failed from the first tick."""
        self.started = True
        for q in self.quads:
            if q.status == WAITING:
                self._fail(q, "never_heard", now)
            elif not q.healthy_heartbeat:
                self._fail(q, "failsafe" if q.heartbeat.failsafe else "landed", now)

    def update(self, now: float) -> None:
        """Declare failed the working quads silent for failure_timeout s (after start)."""
        for q in self.quads:
            q.rejoined = False
            if q.status == FAILED and q.back and now - q.recv >= self.failure_timeout - 1e-6:
                q.back = False  # back, then silent again
                self._event(q, "silent_again", now)
        if not self.started:
            return
        for q in self.quads:
            if q.status == OK and now - q.recv >= self.failure_timeout - 1e-6:
                self._fail(q, "timeout", now, f"silent for {now - q.recv:.2f} s")

    def _fail(self, q: Quad, reason: str, now: float, detail: str = "") -> None:
        q.status, q.fail_reason, q.fail_time, q.back = FAILED, reason, now, False
        log.warning("quad %d (sysid %d) failed at %.2f s: %s%s", q.index, q.sysid, now, reason,
                    f" ({detail})" if detail else "")
        self._event(q, "failed", now, reason=reason)

    def _maybe_back(self, q: Quad, now: float) -> None:
        """A failed quad with a state newer than its failure (and a healthy heartbeat)."""
        if q.back or q.fail_time is None or q.recv is None:
            return
        fresh = q.recv > q.fail_time and now - q.recv < self.failure_timeout
        if not fresh or not q.healthy_heartbeat:
            return
        away = now - (q.fail_time or now)
        if self.rejoin:
            q.status, q.back, q.rejoined, q.fail_reason = OK, False, True, None
            log.warning("quad %d (sysid %d) is back after %.2f s: rejoins", q.index, q.sysid,
                        away)
            self._event(q, "rejoined", now)
        else:
            q.back = True
            log.warning("quad %d (sysid %d) is back after %.2f s: stays out (rejoin=false), "
                        "held", q.index, q.sysid, away)
            self._event(q, "back", now)

    def _event(self, q: Quad, what: str, now: float, **extra) -> None:
        self.events.append({"quad": q.index, "sysid": q.sysid, "event": what,
                            "t": round(now, 6), **extra})

    # ----------------------------------------------------------------- output
    @property
    def alive(self) -> list[bool]:
        return [q.status == OK for q in self.quads]

    def all_heard(self) -> bool:
        return all(q.status != WAITING for q in self.quads)

    def pop_events(self) -> list[dict]:
        ev, self.events = self.events, []
        return ev

    def counters(self) -> dict:
        """Totals: accepted states, bad packets per reason (every reason listed)."""
        return {"accepted": self.accepted, "bad": {r: self.bad[r] for r in BAD_REASONS},
                "bad_total": sum(self.bad.values())}


__all__ = ["BAD_REASONS", "FAILED", "OK", "WAITING", "FleetState", "Limits", "Quad"]
