"""Runtime + SITL over 127.0.0.1 (lockstep, manual clock): the outdoor 2Q inspection with
the planner and the trained policy, with and without quad 0 failing at 20 s, compared with
the in-process evaluation of the same world; link faults, failsafe / landed heartbeats,
rejoin."""

from __future__ import annotations

import json

import pytest
import torch
from runtime_support import (
    FAIL_AT,
    TIMEOUT,
    TickingClock,
    fly,
    inspect_times_equal,
    learned_world,
    outdoor2q,
    reference,
    start_of,
    trained,
)

from runway_rl.guidance import make_guidance
from runway_rl.runtime.frames import RunwayFrame
from runway_rl.runtime.sim_vehicles import LinkFaults

# planner: a world whose flight lasts past 20 s, so that the failure matters (world 18:
# 27.0 s, 30.8 s with it), and one of 26.4 s; the trained policy: ``learned_world()``
PLANNER_WORLD, SHORT_WORLD = 18, 15


@pytest.fixture(scope="module")
def policy():
    return trained()


def test_planner_flight_is_the_in_process_flight(tmp_path):
    cfg = outdoor2q()
    start = start_of(cfg, SHORT_WORLD)
    ref = reference(make_guidance("planner", cfg), cfg, start)
    summary, flight, vehicles, _ = fly(make_guidance("planner", cfg), cfg, start, tmp_path)
    assert summary["reason"] == "inspected" and summary["tiles_left"] == 0
    assert summary["solve_time"] == pytest.approx(float(ref.done_time[0]))
    assert torch.equal(flight.positions, ref.positions)  # bit for bit, every tick
    assert inspect_times_equal(flight, ref)
    assert vehicles.truth()["solve_time"] == pytest.approx(summary["solve_time"])
    assert summary["bad_total"] == 0 and summary["failures"] == []
    assert all(vehicles.holding)  # held at the end


def test_trained_policy_flight_over_mavlink_is_the_in_process_flight(tmp_path, policy):
    pytest.importorskip("pymavlink")
    actor, cfg = policy
    start = start_of(cfg, learned_world())
    ref = reference(actor, cfg, start)
    assert not bool(ref.done_time.isnan().any())  # this world succeeds in-process
    summary, flight, _, _ = fly(actor, cfg, start, tmp_path, transport="mavlink")
    assert summary["reason"] == "inspected"
    assert summary["solve_time"] == pytest.approx(float(ref.done_time[0]))
    assert torch.equal(flight.positions, ref.positions)
    assert inspect_times_equal(flight, ref)


@pytest.mark.parametrize("which", ["planner", "learned"])
def test_quad0_failing_at_20s_is_detected_by_the_timeout(tmp_path, policy, which):
    """Quad 0 goes silent at 20 s (nobody tells the runtime): declared failed 1 s later,
    the other finishes. The flight is the in-process evaluation's with the failure seen
    failure_timeout late (tiles and solve time exact); the plain evaluation, which sees it
    at once, differs only by what that 1 s of delay costs."""
    if which == "planner":
        cfg = outdoor2q()
        start = start_of(cfg, PLANNER_WORLD)
        g_ref, g_run = make_guidance("planner", cfg), make_guidance("planner", cfg)
        g_plain = make_guidance("planner", cfg)
    else:
        actor, cfg = policy
        start = start_of(cfg, learned_world())
        g_ref = g_run = g_plain = actor
    delay = round(TIMEOUT / cfg.dt)
    ref = reference(g_ref, cfg, start, fail_at=FAIL_AT, seen_late=delay)
    plain = reference(g_plain, cfg, start, fail_at=FAIL_AT)
    # keep: the silent quad stays at its last state until the timeout, as the reference
    summary, flight, _, _ = fly(g_run, cfg, start, tmp_path, failures=[[0, FAIL_AT]],
                                failure_timeout=TIMEOUT, no_new_state="keep")
    assert summary["reason"] == "inspected" and summary["tiles_left"] == 0
    # last state at 20.0 s (step 100), silent for 1 s -> failed at 21.0 s
    assert summary["failures"] == [{"quad": 0, "sysid": 1, "reason": "timeout", "t": 21.0}]
    assert summary["solve_time"] == pytest.approx(float(ref.done_time[0]))
    assert inspect_times_equal(flight, ref)
    assert torch.equal(flight.positions[:, :, 1], ref.positions[:, :, 1])  # the survivor
    assert not bool(plain.done_time.isnan().any())  # the plain evaluation finishes too
    late = summary["solve_time"] - float(plain.done_time[0])
    assert abs(late) <= 5.0  # what the 1 s detection delay costs (planner here: 1.8 s)


def test_a_silent_quad_is_predicted_a_little_and_inspects_nothing_unseen(tmp_path):
    """predict (the default): quad 0 falls silent at 5 s; its next two states are predicted
    (``predict_max``), then it stays there until the timeout fails it at 6.0 s. The tiles under
    a predicted path count only once a state confirms it: the ground station's map never
    holds a tile that the vehicles' env has not inspected (marking the predicted path at once
    puts one there from tick 27 to 51)."""
    cfg = outdoor2q()
    ahead = []

    def check(k, loop, vehicles):
        truth = vehicles.td.get("inspected")[0]
        ahead.extend(k for _ in range(int((loop.tiles.inspected[0] & ~truth).sum())))

    summary, _, _, _ = fly(make_guidance("planner", cfg), cfg, start_of(cfg, PLANNER_WORLD),
                           tmp_path, failures=[[0, 5.0]], failure_timeout=TIMEOUT,
                           on_tick=check)
    assert summary["reason"] == "inspected" and summary["tiles_left"] == 0
    assert summary["failures"] == [{"quad": 0, "sysid": 1, "reason": "timeout", "t": 6.0}]
    assert summary["predicted_for_no_new_state"] == 2  # (then decided on its last state:
    # a baseline decides for every quad or for none)
    assert ahead == []


@pytest.mark.parametrize("mode", ["failsafe", "landed"])
def test_failsafe_and_landed_heartbeats_fail_the_quad_at_once(tmp_path, mode):
    cfg = outdoor2q()
    summary, flight, _, _ = fly(make_guidance("planner", cfg), cfg, start_of(cfg, PLANNER_WORLD),
                                tmp_path, failures=[[0, 20.0, mode]], max_ticks=106)
    # the heartbeat goes out with the first state the quad no longer sends (20.2 s)
    assert summary["failures"] == [{"quad": 0, "sysid": 1, "reason": mode, "t": 20.2}]
    assert not bool(flight.alive[-1, 0, 0]) and bool(flight.alive[-1, 0, 1])


def test_rotated_frame_flies_the_same_inspection(tmp_path, policy):
    """Vehicles in a local NED frame with the runway 35° east of north, centred at
    (120, −40) m, flying at 15 m: the same flight, bit for bit (JSON carries float64; the
    frame map's rounding, ~1e-14 m, is far below the env's float32 resolution)."""
    actor, cfg = policy
    start = start_of(cfg, learned_world())
    frame = RunwayFrame(origin=(120.0, -40.0), heading_deg=35.0, altitude=15.0)
    summary, flight, _, _ = fly(actor, cfg, start, tmp_path, frame=frame)
    ref = reference(actor, cfg, start)
    assert summary["reason"] == "inspected"
    assert summary["solve_time"] == pytest.approx(float(ref.done_time[0]))
    assert torch.equal(flight.positions, ref.positions)


def test_link_loss_latency_and_drops_still_finish(tmp_path):
    """5 % of packets lost each way and 0.1 s latency: states arrive a tick late, some
    never; no quad is failed, the inspection finishes."""
    cfg = outdoor2q()
    faults = LinkFaults(drop_rate=0.05, latency=0.1, seed=3)
    summary, _, vehicles, _ = fly(make_guidance("planner", cfg), cfg, start_of(cfg, SHORT_WORLD),
                                  tmp_path, faults=faults)
    counts = vehicles.truth()["counts"]
    assert counts["state_lost"] > 0 and counts["setpoint_lost"] > 0
    assert summary["reason"] == "inspected" and summary["failures"] == []
    assert summary["bad"]["stale"] == 0


@pytest.mark.parametrize("way, lost, kept", [("setpoints", "setpoint_lost", "state_lost"),
                                             ("states", "state_lost", "setpoint_lost")])
def test_drops_on_one_way_lose_only_that_way(tmp_path, way, lost, kept):
    cfg = outdoor2q()
    faults = LinkFaults(drop_rate=0.1, drop_on=way, seed=3)
    _, _, vehicles, _ = fly(make_guidance("planner", cfg), cfg, start_of(cfg, SHORT_WORLD),
                            tmp_path, faults=faults, max_ticks=60)
    counts = vehicles.truth()["counts"]
    # ~0.1 of 2 quads x 60 ticks: far from 0 whatever the seed's draws
    assert counts.get(lost, 0) >= 3 and counts.get(kept, 0) == 0


@pytest.mark.parametrize("rejoin", [False, True])
def test_quad_back_after_an_outage_rejoins_only_if_configured(tmp_path, rejoin):
    """Quad 1's link is out from 10 s to 12.5 s: failed by the timeout at 10.8 s (its last
    state was at 9.8 s); it keeps its last acceleration meanwhile; back at 12.6 s."""
    cfg = outdoor2q()
    faults = LinkFaults(outages=[[1, 10.0, 12.5]])
    summary, _flight, vehicles, _loop = fly(make_guidance("planner", cfg), cfg,
                                          start_of(cfg, SHORT_WORLD), tmp_path, faults=faults,
                                          rejoin=rejoin)
    from runway_rl.runtime.flight_log import read_log

    _, ticks, _ = read_log(tmp_path / "flight.jsonl")
    events = [(e["quad"], e["event"], e["t"]) for t in ticks for e in t["events"]
              if e["event"] != "heard"]
    after = "rejoined" if rejoin else "back"
    assert events[:2] == [(1, "failed", pytest.approx(10.8)), (1, after, pytest.approx(12.6))]
    # link loss: the vehicle applied one acceleration through the outage (10.0 .. 12.6 s)
    acts = torch.stack(vehicles.actions[51:63])
    assert torch.equal(acts[:, 1], acts[:1, 1].expand(len(acts), 2))
    by_t = {round(t["t"], 6): t for t in ticks}
    assert by_t[13.0]["sent"][1] == ("accel" if rejoin else "hold")
    assert by_t[13.0]["alive"][1] is rejoin
    assert summary["reason"] == "inspected"
    if not rejoin:
        assert summary["failures"] == [{"quad": 1, "sysid": 2, "reason": "timeout", "t": 10.8}]
        assert vehicles.holding[1]


def test_lookahead_over_a_policy_flies_the_in_process_flight(tmp_path):
    """guidance=rollout run=results/indoor1q at the ground station (lockstep, JSON link):
    the flight of the in-process evaluation of the same world, tile for tile."""
    from runway_rl.runtime.guidances import load_guidance

    guidance, cfg, label = load_guidance("rollout", run="results/indoor1q")
    cfg = cfg.replace(dynamics="dynamics")
    start = start_of(cfg, 0)
    ref = reference(load_guidance("rollout", run="results/indoor1q")[0], cfg, start)
    assert not bool(ref.done_time.isnan().any()) and label == "rollout:torch:results/indoor1q"
    summary, flight, _, _ = fly(guidance, cfg, start, tmp_path)
    assert summary["reason"] == "inspected" and summary["tiles_left"] == 0
    assert summary["solve_time"] == pytest.approx(float(ref.done_time[0]))
    assert inspect_times_equal(flight, ref)
    with pytest.raises(ValueError, match="torch policy"):
        load_guidance("rollout", run="results/indoor1q", policy="onnx")
    with pytest.raises(ValueError, match="needs the task"):
        load_guidance("rollout")


def test_the_flight_log_marks_the_lookaheads_decisions_cut_by_its_budget(tmp_path, monkeypatch):
    """guidance=rollout with a budget, lockstep: the ticks whose decision ran out of it before
    any copy finished are marked in the flight log and counted in the summary (a clock
    that advances 1 s per call cuts at the copies' fourth step on any machine)."""
    from runway_rl.guidance import rollout
    from runway_rl.runtime.guidances import load_guidance

    monkeypatch.setattr(rollout, "perf_counter", TickingClock())
    guidance, cfg, _ = load_guidance("rollout", run="results/indoor1q", rollout_budget=3.5 / 0.2)
    assert guidance.budget_s == pytest.approx(3.5)
    cfg = cfg.replace(dynamics="dynamics")
    summary, _, _, _ = fly(guidance, cfg, start_of(cfg, 0), tmp_path)
    assert summary["reason"] == "inspected"
    lines = [json.loads(x) for x in (tmp_path / "flight.jsonl").read_text().splitlines()[1:]]
    cut = [r.get("lookahead_cut", False) for r in lines if r.get("cmd") is not None]
    assert cut[0] and not cut[-1]  # nothing finishes within 4 steps at the start; at the end
    assert summary["lookahead_cut"] == sum(cut) == guidance.fallbacks > 0
