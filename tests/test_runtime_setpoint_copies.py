"""Setpoint copies (lockstep): a vehicle that loses a tick's setpoint flies its last command
again; with ``setpoint_copies=2`` (the default) the other copy arrives and the flight is the
undisturbed one, position for position."""

from __future__ import annotations

import pytest
import torch
from runtime_support import fly, start_of

from runway_rl.runtime.flight_log import read_log
from runway_rl.runtime.guidances import load_guidance
from runway_rl.runtime.loop import GuidanceLoop
from runway_rl.runtime.transport import Setpoint

WORLD, LOST_AT = 3, 10  # indoor 1Q world 3; tick 10's commands are not saturated


@pytest.fixture(scope="module")
def indoor():
    guidance, cfg, _ = load_guidance("learned", run="results/indoor1q")
    return guidance, cfg.replace(dynamics="dynamics")


def _lose_first_setpoint(at: int):
    """on_tick hook: the vehicle of quad 0 loses the first setpoint sent at tick ``at``."""
    def hook(k, loop, vehicles):
        if k != at:
            return
        link = vehicles.links[0]
        receive = link.receive

        def lossy():
            msgs = receive()
            first = next((j for j, m in enumerate(msgs) if isinstance(m, Setpoint)), None)
            if first is not None:
                link.receive = receive  # only this one
                del msgs[first]
            return msgs

        link.receive = lossy
    return hook


@pytest.mark.parametrize("transport", ["json", "mavlink"])
def test_copies_fly_the_same_flight_and_each_setpoint_arrives_that_often(tmp_path, indoor,
                                                                          transport):
    if transport == "mavlink":
        pytest.importorskip("pymavlink")
    guidance, cfg = indoor
    start = start_of(cfg, WORLD)
    one, _, veh1, _ = fly(guidance, cfg, start, tmp_path, name="one", transport=transport,
                          setpoint_copies=1)
    two, _, veh2, _ = fly(guidance, cfg, start, tmp_path, name="two", transport=transport,
                          setpoint_copies=2)
    assert one["reason"] == two["reason"] == "inspected"
    assert two["solve_time"] == one["solve_time"]
    assert torch.equal(torch.stack(veh2.positions), torch.stack(veh1.positions))
    # each tick's accel setpoint twice, then the holds (hold_repeats each) at the end
    n1 = veh1.counts["setpoint_applied"]
    assert n1 > 20 and veh2.counts["setpoint_applied"] == 2 * n1
    assert veh2.counts["hold_applied"] == veh1.counts["hold_applied"]


def test_a_lost_setpoint_changes_the_flight_unless_a_copy_arrives(tmp_path, indoor):
    guidance, cfg = indoor
    start = start_of(cfg, WORLD)
    _, _, ref, _ = fly(guidance, cfg, start, tmp_path, name="ref", setpoint_copies=1)
    # the lost command differs from the one before: losing it changes what the vehicle flies
    assert not torch.equal(ref.actions[LOST_AT], ref.actions[LOST_AT - 1])
    _, _, lost, _ = fly(guidance, cfg, start, tmp_path, name="lost",
                        on_tick=_lose_first_setpoint(LOST_AT), setpoint_copies=1)
    assert torch.equal(lost.actions[LOST_AT], lost.actions[LOST_AT - 1])  # flew it again
    n = min(len(lost.positions), len(ref.positions))
    assert not torch.equal(torch.stack(lost.positions[:n]), torch.stack(ref.positions[:n]))
    summary, _, copied, _ = fly(guidance, cfg, start, tmp_path, name="copied",
                                on_tick=_lose_first_setpoint(LOST_AT), setpoint_copies=2)
    assert summary["reason"] == "inspected"
    assert copied.counts["setpoint_applied"] == 2 * ref.counts["setpoint_applied"] - 1
    assert torch.equal(torch.stack(copied.positions), torch.stack(ref.positions))


@pytest.mark.parametrize("bad", [0, -1, 1.5, True])
def test_setpoint_copies_must_be_a_positive_integer(bad, indoor):
    guidance, cfg = indoor
    with pytest.raises(ValueError, match="setpoint_copies must be an integer >= 1"):
        GuidanceLoop(guidance, cfg, link=None, fleet=type("F", (), {"quads": [None]})(),
                     clock=None, setpoint_copies=bad)


@pytest.fixture(scope="module")
def indoor2q():
    guidance, cfg, _ = load_guidance("learned", run="results/indoor2q")
    return guidance, cfg.replace(dynamics="dynamics")


@pytest.mark.parametrize("transport", ["json", "mavlink"])
def test_every_quad_gets_one_copy_before_any_quad_gets_its_second(tmp_path, indoor2q,
                                                                   transport):
    """Send order per tick: quad 1, quad 2, then the copies in the same order; the record's
    decision time (every quad sent its command once) is before the tick's end."""
    if transport == "mavlink":
        pytest.importorskip("pymavlink")
    guidance, cfg = indoor2q
    order: list = []

    def record_sends(k, loop, vehicles):
        if k == 0:
            send = loop.link.send

            def recording(sp, addr, copies=1):
                order.append((loop.step, sp.target, copies))
                return send(sp, addr, copies)
            loop.link.send = recording

    summary, _, veh, _ = fly(guidance, cfg, start_of(cfg, WORLD), tmp_path, name="order",
                             transport=transport, on_tick=record_sends, max_ticks=8,
                             setpoint_copies=3)
    ticks = sorted({k for k, _, _ in order})
    assert len(ticks) >= 5
    for k in ticks[:-1]:  # the last tick may be followed by the holds
        assert [(t, c) for s, t, c in order if s == k] == [(1, 1), (2, 1)] * 3
    recs = [r for r in read_log(tmp_path / "order.jsonl")[1] if r.get("cmd") is not None]
    assert recs and all(0 < r["decision_ms"] < r["latency_ms"] for r in recs)
    assert summary["decision_ms"]["p50"] < summary["latency_ms"]["p50"]
    assert veh.counts["setpoint_applied"] >= 3 * 2 * (len(ticks) - 1)


def test_the_json_link_encodes_a_setpoint_once_for_its_copies(monkeypatch):
    """The same setpoint object to the same address again: the same datagram, not encoded
    anew; a new setpoint (other values) is encoded: never a stale datagram."""
    from runway_rl.runtime import json_udp

    link = json_udp.JsonGroundLink()
    sent, encoded = [], []
    monkeypatch.setattr(json_udp, "send_to", lambda sock, data, addr: sent.append(data))
    enc = json_udp.encode_setpoint
    monkeypatch.setattr(json_udp, "encode_setpoint",
                        lambda sp: encoded.append(sp) or enc(sp))
    a = Setpoint(1, 100, 3135, (0.5, -0.25, 0.0), 1)
    b = Setpoint(1, 100, 3135, (0.5, -0.75, 0.0), 1)
    try:
        link.send(a, ("127.0.0.1", 9))
        link.send(a, ("127.0.0.1", 9))
        link.send(b, ("127.0.0.1", 9))
    finally:
        link.close()
    assert encoded == [a, b]
    assert sent[0] == sent[1] == enc(a) and sent[2] == enc(b) != enc(a)
