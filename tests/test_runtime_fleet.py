"""FleetState: every bad state counted and ignored, failure detection, returns."""

from __future__ import annotations

import pytest

from runway_rl.runtime.fleet_state import BAD_REASONS, FleetState, Limits
from runway_rl.runtime.frames import RunwayFrame
from runway_rl.runtime.transport import BadPacket, Heartbeat, Setpoint, VehicleState

ADDR = ("127.0.0.1", 5000)


def fleet(**kw):
    return FleetState([1, 2], RunwayFrame(), Limits((100.0, 20.0), 10.0), **kw)


def state(sysid=1, t_ms=0, n=1.0, e=2.0, vn=0.5, ve=0.0):
    return VehicleState(sysid, t_ms, (n, e, -10.0), (vn, ve, 0.0))


def test_bad_states_are_counted_by_reason_and_ignored():
    f = fleet()
    assert f.ingest(state(1, 200), ADDR, 0.2)
    cases = [
        (BadPacket("malformed", "x"), "malformed"),
        (BadPacket("unsupported", "x"), "unsupported"),
        (Setpoint(1, 0, 0), "unsupported"),
        (state(9, 400), "unknown_vehicle"),
        (state(1, 400, n=float("nan")), "non_finite"),
        (state(1, 400, ve=float("inf")), "non_finite"),
        (state(1, 400, n=150.0), "out_of_bounds"),
        (state(1, 400, e=-25.0), "out_of_bounds"),
        (state(1, 400, vn=11.0), "out_of_bounds"),
        (state(1, 200, n=5.0), "duplicate"),
        (state(1, 100, n=5.0), "out_of_order"),
        (Heartbeat(9, 4, 128), "unknown_vehicle"),
        (Heartbeat(1, 42, 128), "malformed"),
    ]
    for msg, _ in cases:
        assert not f.ingest(msg, ADDR, 0.3)
    expected = {r: sum(1 for _, c in cases if c == r) for r in BAD_REASONS}
    assert f.counters()["bad"] == expected and f.counters()["bad_total"] == len(cases)
    q = f.quads[0]
    assert (q.pos, q.time_ms, q.accepted) == ((1.0, 2.0), 200, 1)  # nothing bad got in
    assert f.quads[0].bad["out_of_bounds"] == 3


def test_stale_is_judged_against_the_vehicles_clock_offset():
    f = fleet(stale_after=0.5)
    f.ingest(state(1, 1000), ADDR, 5.0)  # offset: the vehicle's clock is 4 s behind
    f.ingest(state(1, 1200), ADDR, 5.25)  # 0.05 s in transit: fine
    assert not f.ingest(state(1, 1400), ADDR, 6.0)  # 0.6 s late
    assert f.bad["stale"] == 1
    assert f.ingest(state(1, 2000), ADDR, 6.05)  # on time again


def test_runway_frame_is_applied_to_accepted_states():
    f = FleetState([1], RunwayFrame(origin=(100.0, 0.0), heading_deg=90.0),
                   Limits((100.0, 20.0), 10.0))
    f.ingest(VehicleState(1, 0, (100.0, 30.0, -10.0), (0.0, 2.0, 0.0)), ADDR, 0.0)
    assert f.quads[0].pos == pytest.approx((30.0, 0.0))
    assert f.quads[0].vel == pytest.approx((2.0, 0.0))


def test_silence_fails_after_the_timeout_only_once_started():
    f = fleet(failure_timeout=1.0)
    f.ingest(state(1, 0), ADDR, 0.0)
    f.update(5.0)
    assert f.quads[0].status == "ok"  # not started: waiting is not failing
    f.start(5.0)
    assert f.quads[1].status == "failed" and f.quads[1].fail_reason == "never_heard"
    f.ingest(state(1, 5000), ADDR, 5.0)
    f.update(5.9)
    assert f.alive == [True, False]
    f.update(6.0)
    assert f.alive == [False, False] and f.quads[0].fail_reason == "timeout"
    events = [(e["quad"], e["event"], e.get("reason")) for e in f.pop_events()]
    assert events == [(0, "heard", None), (1, "failed", "never_heard"),
                      (0, "failed", "timeout")]


@pytest.mark.parametrize("status, base_mode, reason", [(6, 136, "failsafe"), (5, 136, "failsafe"),
                                                       (3, 136, "landed"), (4, 0, "landed")])
def test_failsafe_and_landed_heartbeats_fail_a_quad(status, base_mode, reason):
    f = fleet()
    f.ingest(state(1, 0), ADDR, 0.0)
    f.ingest(state(2, 0), ADDR, 0.0)
    f.start(0.0)
    f.ingest(Heartbeat(1, status, base_mode), ADDR, 0.1)
    assert f.alive == [False, True] and f.quads[0].fail_reason == reason


def test_a_quad_landed_before_the_start_starts_failed():
    f = fleet()
    f.ingest(state(1, 0), ADDR, 0.0)
    f.ingest(state(2, 0), ADDR, 0.0)
    f.ingest(Heartbeat(2, 3, 0), ADDR, 0.0)
    f.start(0.0)
    assert f.alive == [True, False]


@pytest.mark.parametrize("rejoin", [False, True])
def test_a_failed_quad_that_comes_back_rejoins_only_if_configured(rejoin):
    f = fleet(rejoin=rejoin)
    for s in (1, 2):
        f.ingest(state(s, 0), ADDR, 0.0)
    f.start(0.0)
    f.update(1.0)  # both silent 1 s
    f.ingest(state(2, 3000), ADDR, 3.0)
    q = f.quads[1]
    assert q.status == ("ok" if rejoin else "failed") and q.back is not rejoin
    assert f.pop_events()[-1]["event"] == ("rejoined" if rejoin else "back")


def test_a_failsafe_quad_is_back_only_with_a_healthy_heartbeat():
    f = fleet(rejoin=True)
    f.ingest(state(1, 0), ADDR, 0.0)
    f.start(0.0)
    f.ingest(Heartbeat(1, 6, 136), ADDR, 0.1)
    f.ingest(state(1, 200), ADDR, 0.2)  # still reports, still in failsafe
    assert f.quads[0].status == "failed"
    f.ingest(Heartbeat(1, 4, 136), ADDR, 0.3)
    assert f.quads[0].status == "ok"


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="failure_timeout"):
        fleet(failure_timeout=0)
    with pytest.raises(ValueError, match="distinct system ids"):
        FleetState([1, 1], RunwayFrame(), Limits((1.0, 1.0), 1.0))
    with pytest.raises(ValueError, match="limits must be"):
        Limits((1.0, float("nan")), 1.0)
