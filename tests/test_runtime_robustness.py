"""Bad input never crashes the ground station: fuzzed packets are counted and ignored (the
flight is the clean one), commands are clipped, and every quad is held on the way out."""

from __future__ import annotations

import json
import random
import socket

import pytest
import torch
from runtime_support import fly, outdoor2q, start_of
from tensordict.nn import TensorDictModuleBase

from runway_rl.guidance import make_guidance
from runway_rl.runtime.clock import ManualClock
from runway_rl.runtime.flight_log import FlightLog, read_log
from runway_rl.runtime.loop import make_loop
from runway_rl.runtime.sim_vehicles import LinkFaults, SimVehicles
from runway_rl.runtime.transport import make_ground_link

WORLD = 15
OUTAGE = [[1, 10.0, 10.6]]  # quad 1 silent 0.8 s (< failure_timeout): room for a stale state


class Fuzzer:
    """Sends, after the vehicles published tick k's states, one bad packet of each kind."""

    def __init__(self, transport, ground, vehicles):
        self.transport, self.ground, self.vehicles = transport, ground, vehicles
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.rng = random.Random(7)
        self.sent = {r: 0 for r in ("malformed", "unsupported", "unknown_vehicle",
                                    "non_finite", "out_of_bounds", "duplicate",
                                    "out_of_order", "stale")}
        self.other = 0  # valid traffic the ground station does not use (MAVLink)
        if transport == "mavlink":
            from pymavlink.dialects.v20 import common

            self.mav = {s: common.MAVLink(None, srcSystem=s, srcComponent=1) for s in (1, 2, 77)}

    def _state(self, sysid, t_ms, n, e, vn=0.0):
        if self.transport == "json":
            return json.dumps({"msg": "LOCAL_POSITION_NED", "sysid": sysid, "time_boot_ms": t_ms,
                               "x": n, "y": e, "z": -10.0, "vx": vn, "vy": 0.0,
                               "vz": 0.0}).encode()
        m = self.mav[sysid]
        return m.local_position_ned_encode(t_ms, n, e, -10.0, vn, 0.0, 0.0).pack(m)

    def _send(self, data, reason=None):
        self.sock.sendto(data, self.ground)
        if reason is not None:
            self.sent[reason] += 1

    def __call__(self, k: int) -> None:
        v = self.vehicles
        pos = v.td.get(("agents", "position"))[0].tolist()
        t_ms = round(k * v.dt * 1000)
        self._send(bytes(self.rng.getrandbits(8) for _ in range(self.rng.randint(1, 300))),
                   "malformed")
        if self.transport == "json":
            self._send(b'{"msg": "LOCAL_POSITION_NED", "sysid": 1, "x": 1}', "malformed")
            self._send(b'{"msg": "COMMAND_LONG", "sysid": 1}', "unsupported")
        else:
            good = bytearray(self._state(1, t_ms, *pos[0]))
            good[-2] ^= 0x55
            self._send(bytes(good), "malformed")  # bad CRC
            self._send(self._state(1, t_ms, *pos[0])[:15], "malformed")  # truncated
            m = self.mav[1]
            self._send(m.set_position_target_local_ned_encode(  # ground stations take none
                t_ms, 1, 1, 1, 3135, 0, 0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0).pack(m), "unsupported")
            self._send(m.attitude_encode(t_ms, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0).pack(m))
            self.other += 1
        self._send(self._state(77, t_ms, *pos[0]), "unknown_vehicle")
        self._send(self._state(1, t_ms + 1, float("nan"), pos[0][1]), "non_finite")
        self._send(self._state(2, t_ms + 1, 1e5, pos[1][1]), "out_of_bounds")
        self._send(self._state(2, t_ms + 1, *pos[1], vn=1e3), "out_of_bounds")
        if k in v.failures or not v.td.get(("agents", "alive"))[0, 0, 0]:
            return
        self._send(self._state(1, t_ms, *pos[0]), "duplicate")  # after the real one
        if k:
            self._send(self._state(1, t_ms - 200, *pos[0]), "out_of_order")
        if k == 52:  # 10.4 s: quad 1 last heard at 9.8 s; a state stamped 9.85 s arrives
            self._send(self._state(2, 9850, *pos[1]), "stale")


@pytest.mark.parametrize("transport", ["json", "mavlink"])
def test_fuzzed_stream_is_counted_ignored_and_changes_nothing(tmp_path, transport):
    if transport == "mavlink":
        pytest.importorskip("pymavlink")
    cfg = outdoor2q()
    start = start_of(cfg, WORLD)
    clean, clean_flight, _, _ = fly(make_guidance("planner", cfg), cfg, start, tmp_path,
                                    transport=transport, faults=LinkFaults(outages=OUTAGE),
                                    name="clean")
    fuzzers = []

    def on_tick(k, loop, vehicles):
        if not fuzzers:
            fuzzers.append(Fuzzer(transport, loop.link.address, vehicles))
        fuzzers[0](k)

    fuzzed, flight, _, _loop = fly(make_guidance("planner", cfg), cfg, start, tmp_path,
                                  transport=transport, faults=LinkFaults(outages=OUTAGE),
                                  name="fuzzed", on_tick=on_tick)
    fuzz = fuzzers[0]
    assert fuzzed["reason"] == "inspected" and fuzzed["failures"] == []
    assert fuzzed["bad"] == fuzz.sent  # every bad packet counted, under its reason
    assert fuzzed["bad_total"] == sum(fuzz.sent.values()) > 5 * fuzzed["steps"]
    assert all(n > 0 for n in fuzz.sent.values())
    # valid traffic the ground station does not use is dropped, not counted as bad (random
    # bytes may also hold a frame with an id unknown to the dialect: dropped the same way)
    assert fuzzed["ignored"] >= fuzz.other
    assert fuzzed["solve_time"] == clean["solve_time"]
    assert torch.equal(flight.positions, clean_flight.positions)  # the very same flight
    assert fuzzed["accepted"] == clean["accepted"]


class Scripted(TensorDictModuleBase):
    """A guidance returning ``values`` [Q, 2] m/s² (raising at tick ``fail_at``)."""

    def __init__(self, values, fail_at=None):
        super().__init__()
        self.in_keys, self.out_keys = [("agents", "position")], [("agents", "action")]
        self.values, self.fail_at, self.calls = values, fail_at, 0

    def forward(self, td):
        self.calls += 1
        step = int(td.get("step_count").reshape(()))
        if self.fail_at is not None and step == self.fail_at:
            raise RuntimeError("guidance crashed")
        td.set(("agents", "action"), self.values.clone().unsqueeze(0))
        return td


class SteppingClock(ManualClock):
    """Lockstep inside ``loop.run()``: waiting up to time t first steps the vehicles up to
    t; reaching step ``interrupt_at`` raises KeyboardInterrupt (a Ctrl-C mid-flight)."""

    def __init__(self, interrupt_at=None):
        super().__init__()
        self.vehicles, self.interrupt_at = None, interrupt_at

    def sleep_until(self, t):
        v = self.vehicles
        while (v.steps + 0.5) * v.dt <= t:
            if v.steps + 1 == self.interrupt_at:
                raise KeyboardInterrupt
            super().sleep_until((v.steps + 1) * v.dt)
            v.step()
            v.publish()
        super().sleep_until(t)
        v.pump()

    spin_until = sleep_until


def _station(tmp_path, guidance, interrupt_at=None, prewarm_ms=2.0, name="flight"):
    cfg = outdoor2q()
    clock = SteppingClock(interrupt_at)
    link = make_ground_link("json")
    log = FlightLog(tmp_path / f"{name}.jsonl", {"env": cfg.to_dict(), "guidance": "scripted"})
    loop = make_loop(guidance, cfg, link, clock, flight_log=log, hold_repeats=3,
                     prewarm_ms=prewarm_ms)
    vehicles = SimVehicles(cfg, link.address, start_of(cfg, WORLD), clock)
    clock.vehicles = vehicles
    vehicles.publish()
    return cfg, loop, vehicles, link


@pytest.mark.parametrize("how", ["ctrl_c", "exception"])
def test_every_quad_is_held_on_exit(tmp_path, how):
    values = torch.tensor([[1.0, 0.5], [-1.0, 0.0]])
    guidance = Scripted(values, fail_at=6 if how == "exception" else None)
    cfg, loop, vehicles, link = _station(tmp_path, guidance,
                                         interrupt_at=10 if how == "ctrl_c" else None)
    err = KeyboardInterrupt if how == "ctrl_c" else RuntimeError
    with pytest.raises(err):
        loop.run()
    vehicles.take_setpoints()
    assert all(vehicles.holding)
    assert vehicles.counts["hold_applied"] == 3 * cfg.n_agents
    _, ticks, end = read_log(tmp_path / "flight.jsonl")
    assert end["reason"] == ("interrupted" if how == "ctrl_c" else "error")
    assert len(ticks) == (10 if how == "ctrl_c" else 6)  # ticks 0..9: Ctrl-C before step 10
    link.close()
    vehicles.close()


def test_commands_are_clipped_and_non_finite_ones_zeroed(tmp_path):
    values = torch.tensor([[100.0, float("nan")], [-7.0, 2.0]])
    cfg, loop, vehicles, link = _station(tmp_path, Scripted(values))
    loop.run(max_ticks=4)
    a = cfg.accel_max
    assert torch.equal(vehicles.actions[2], torch.tensor([[a, 0.0], [-a, 2.0]]))
    assert loop.bad_commands == 4  # once per decision tick
    _, ticks, _ = read_log(tmp_path / "flight.jsonl")
    assert ticks[0]["cmd"] == [[a, 0.0], [-a, 2.0]] and ticks[0]["sent"] == ["accel", "accel"]
    link.close()
    vehicles.close()


def test_prewarm_leaves_the_flight_unchanged(tmp_path):
    """The cache warming before each tick re-runs the trained policy on its last input and
    the tile test on a scratch map: ``run()`` flies the same flight with and without it."""
    from runtime_support import trained

    actor, _ = trained()
    logs = []
    for warm in (2.0, 0.0):
        _, loop, vehicles, link = _station(tmp_path, actor, prewarm_ms=warm, name=f"w{warm}")
        loop.run(max_ticks=60)
        link.close()
        vehicles.close()
        logs.append([(t["pos"], t["cmd"], t["new_tiles"]) for t in
                     read_log(tmp_path / f"w{warm}.jsonl")[1]])
    assert len(logs[0]) == 60 and logs[0] == logs[1]


def test_prewarm_receives_what_arrives_before_the_tick(tmp_path):
    """With a prewarm, the states the vehicles publish before a tick are received and
    checked in the prewarm window (the tick's own receive gets nothing), and a bad packet
    that arrives between two ticks is counted in the next tick's record: the records' rx
    and bad counts, and the flight, are those of ``run()`` without a prewarm."""
    from runtime_support import trained

    actor, _ = trained()
    runs = []
    for warm in (2.0, 0.0):
        _, loop, vehicles, link = _station(tmp_path, actor, prewarm_ms=warm, name=f"p{warm}")
        clock, sock = loop.clock, socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sleep, sent = clock.sleep_until, []

        def sleep_and_inject(t, sleep=sleep, link=link, sock=sock, sent=sent):
            sleep(t)
            if t >= 2.0 and not sent:  # one malformed datagram between two ticks
                sent.append(sock.sendto(b"{not json", link.address))

        clock.sleep_until = clock.spin_until = sleep_and_inject
        in_tick, receive, tick = [False], link.receive, loop.tick
        got = {True: 0, False: 0}

        def counted_receive(receive=receive, got=got, in_tick=in_tick):
            out = receive()
            got[in_tick[0]] += len(out)
            return out

        def flagged_tick(*a, tick=tick, in_tick=in_tick, **k):
            in_tick[0] = True
            try:
                return tick(*a, **k)
            finally:
                in_tick[0] = False

        link.receive, loop.tick = counted_receive, flagged_tick
        loop.run(max_ticks=40)
        sock.close()
        link.close()
        vehicles.close()
        ticks = read_log(tmp_path / f"p{warm}.jsonl")[1]
        runs.append(([(t["pos"], t["cmd"], t["rx"], t["bad"]) for t in ticks], got,
                     loop.fleet.bad["malformed"]))
    (warm_ticks, warm_got, warm_bad), (cold_ticks, cold_got, cold_bad) = runs
    assert len(warm_ticks) == 40 and warm_ticks == cold_ticks
    assert warm_bad == cold_bad == 1
    assert sum(t[3].get("malformed", 0) for t in warm_ticks) == 1
    assert warm_got[False] > 0 and warm_got[True] == 0  # all taken in the prewarm window
    assert cold_got[False] == 0 and cold_got[True] == warm_got[False]


def _collections(tmp_path, between: bool) -> list[tuple[bool, int]]:
    """(inside a tick?, generation) of every garbage collection during a 120-tick
    ``run()`` whose ticks each make cyclic garbage (enough for automatic collections)."""
    import gc

    _, loop, vehicles, link = _station(tmp_path, Scripted(torch.tensor([[1.0, 0.5],
                                                                        [-1.0, 0.0]])),
                                       name=f"gc{between}")
    loop.gc_between_ticks = between
    inside, seen, tick = [False], [], loop.tick

    def garbage_tick(*args, **kwargs):
        inside[0] = True
        try:
            for _ in range(3000):
                a = []
                a.append(a)
            return tick(*args, **kwargs)
        finally:
            inside[0] = False

    def watch(phase, info):
        if phase == "start":
            seen.append((inside[0], info["generation"]))

    loop.tick = garbage_tick
    gc.callbacks.append(watch)
    try:
        loop.run(max_ticks=120)
    finally:
        gc.callbacks.remove(watch)
        link.close()
        vehicles.close()
    return seen


def test_garbage_is_collected_between_ticks_only(tmp_path):
    """With ``gc_between_ticks`` no collection starts inside a tick, collections do run
    between ticks (young generations each tick, all every 100), and after ``run()``
    Python's collector is as it was (on, nothing frozen); left alone, the same ticks
    collect inside."""
    import gc

    on = _collections(tmp_path, True)
    assert gc.isenabled() and gc.get_freeze_count() == 0
    assert on and not any(ins for ins, _ in on) and {1, 2} <= {g for _, g in on}
    assert any(ins for ins, _ in _collections(tmp_path, False))


class CostClock(ManualClock):
    """A clock that moves only by the costs charged to it (integer µs: exact sums)."""

    def __init__(self):
        super().__init__()
        self.us = 0

    def now(self):
        return self.us / 1e6

    def charge(self, us):
        self.us += us


def test_prewarm_fills_its_last_gap_with_the_policy_alone():
    """Warms of 400 µs (tile test 300, policy 100) while one more ends before the tick,
    then the policy alone (100 µs, the cost it measured last) while one more call ends
    before it: the tick starts within one policy call of the last warm work. A classical
    guidance is not re-run."""
    from runtime_support import trained

    actor, _ = trained()
    link = make_ground_link("json")
    clock = CostClock()
    loop = make_loop(actor, outdoor2q(), link, clock)
    pos = torch.tensor([[10.0, 3.0], [40.0, 9.0]])
    loop._last_state = (pos, torch.ones(2, 2), torch.ones(2, dtype=torch.bool))
    loop._last_input = loop.obs.observation(*loop._last_state, loop.history,
                                            loop.tiles.tiles)[0]
    act, warm_tiles = loop._act, loop.tiles.warm
    loop._act = lambda x: (clock.charge(100), act(x))[1]
    loop.tiles.warm = lambda p: (clock.charge(300), warm_tiles(p))[1]
    # the first window: warms end at 2000 µs; the policy's cost is not known yet (0 µs
    # measured at start-up on this clock), so one call runs and ends 50 µs past 2050
    assert loop._warm_until(2050e-6) == (5, 1) and clock.us == 2100
    # the next: warms to 4100 µs, then three 100 µs calls end at 4400, 50 µs before 4450
    assert loop._warm_until(4450e-6) == (5, 3) and clock.us == 4400
    link.close()
    baseline = make_loop(make_guidance("planner", outdoor2q()), outdoor2q(),
                         make_ground_link("json"), CostClock())
    baseline.tiles.warm = lambda p: baseline.clock.charge(300)
    assert baseline._warm_until(2050e-6) == (6, 0) and baseline.clock.us == 1800
    baseline.link.close()


def test_prewarm_repeats_until_the_tick_and_changes_nothing():
    """Before a tick the loop keeps warming (tile test, observation, policy on their last
    inputs) until one more warm-up would pass the tick; on a clock that does not move
    meanwhile it warms once."""
    from runtime_support import trained

    from runway_rl.runtime.clock import RealClock

    actor, _ = trained()
    cfg = outdoor2q()
    for clock in (RealClock(), ManualClock()):
        link = make_ground_link("json")
        loop = make_loop(actor, cfg, link, clock)
        pos = torch.tensor([[10.0, 3.0], [40.0, 9.0]])
        loop._last_state = (pos, torch.ones(2, 2), torch.ones(2, dtype=torch.bool))
        loop._last_input = loop.obs.observation(*loop._last_state, loop.history,
                                                loop.tiles.tiles)[0]
        tiles, history = loop.tiles.tiles.clone(), loop.history.clone()
        t_end = clock.now() + 0.05
        n, m = loop._warm_until(t_end)
        if isinstance(clock, RealClock):
            assert n >= 3  # a warm-up takes ~1 ms: a 50 ms window holds many
            assert clock.now() < t_end + 0.02  # stops before the tick, give or take one
        else:
            assert (n, m) == (1, 0)  # no tail either: the clock did not move
        assert torch.equal(loop.tiles.tiles, tiles) and torch.equal(loop.history, history)
        link.close()
