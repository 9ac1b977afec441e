"""A tick without a new state (lockstep, JSON link): a vehicle that stalls for a step (as a
real-time SITL whose steps move later) or a state lost on the way. With
``no_new_state="predict"`` (the default) the ground station decides on the state the vehicle
flew to, exactly; with ``no_new_state="keep"`` the quad is sent its last command again and the ground station's
command history stays the vehicle's own delay line; deciding again on the old state
(``"decide"``) shifts in a command the stalled vehicle never flies."""

from __future__ import annotations

import pytest
import torch
from runtime_support import fly, outdoor2q, start_of

from runway_rl.guidance import make_guidance
from runway_rl.runtime.flight_log import read_log
from runway_rl.runtime.guidances import load_guidance
from runway_rl.runtime.sim_vehicles import phase_shift

# indoor 1Q world 3: with "decide", one stall at tick 2 made the trained policy's flight
# 25.2 s where lockstep flies 13.2 s (RESULTS, "Session 20")
INDOOR_WORLD, STALL = 3, 2
# indoor 1Q world 0: keeping the lost state of tick 10 costs session 30's policy 0.2 s
# (the policy before session 30 lost 0.8 s so on world 3, where today's loses none)
LOST_WORLD = 0
SHORT_WORLD = 15  # outdoor 2Q, the planner: 26.4 s


@pytest.fixture(scope="module")
def indoor():
    guidance, cfg, _ = load_guidance("learned", run="results/indoor1q")
    return guidance, cfg.replace(dynamics="dynamics")


def test_a_stalled_step_delays_the_trained_flight_by_one_tick(tmp_path, indoor):
    """keep: the vehicle flies the unstalled flight's positions, step for step, and the
    ground station ends one tick later; decide: the vehicle flies another path."""
    guidance, cfg = indoor
    start = start_of(cfg, INDOOR_WORLD)
    ref, _, ref_veh, _ = fly(guidance, cfg, start, tmp_path, name="ref")
    kept, _, veh, _ = fly(guidance, cfg, start, tmp_path, name="keep", stalls={STALL},
                          no_new_state="keep")
    assert ref["reason"] == kept["reason"] == "inspected"
    assert kept["solve_time"] == pytest.approx(ref["solve_time"] + cfg.dt)
    assert torch.equal(torch.stack(veh.positions), torch.stack(ref_veh.positions))
    assert veh.truth()["solve_time"] == pytest.approx(ref_veh.truth()["solve_time"])
    assert kept["kept_for_no_new_state"] == 1 and ref["kept_for_no_new_state"] == 0
    _, _, dec_veh, _ = fly(guidance, cfg, start, tmp_path, name="decide", stalls={STALL},
                           no_new_state="decide")
    n = min(len(dec_veh.positions), len(ref_veh.positions))
    assert not torch.equal(torch.stack(dec_veh.positions[:n]),
                           torch.stack(ref_veh.positions[:n]))


def _mismatches(tmp_path, **kw):
    """Outdoor 2Q, the planner: the states after step 5 lost on the way, and the vehicles
    stalled after tick 10. Returns the summary and the (tick, quad) at which the ground
    station's last D commands differ from the vehicle's delay line, or the planner's own
    delay line from the ground station's."""
    cfg = outdoor2q()
    planner = make_guidance("planner", cfg)
    bad, own = [], []

    def check(k, loop, vehicles):  # after the vehicles flew tick k-1's commands
        if k != 11:  # (stalled after tick 10: they have not flown its commands yet)
            bad.extend((k, i) for i in range(cfg.n_agents)
                       if not torch.equal(vehicles.env.history[0, i], loop.history[i]))
        if k > 0 and not torch.equal(planner.history[0], loop.history):
            own.append(k)
        if k == 5:
            loop.link.receive()  # lost

    summary, _, _, _ = fly(planner, cfg, start_of(cfg, SHORT_WORLD), tmp_path, on_tick=check,
                           stalls={10}, **kw)
    return summary, bad, own


def test_a_kept_command_keeps_the_history_the_vehicles_delay_line(tmp_path):
    """keep: the history equals each vehicle's delay line after every tick but the lost
    states' (the vehicles flew their last command once more than the ground station knew);
    the next states' clocks say so and the history (the planner's too) catches up. decide:
    after the stall it differs."""
    summary, bad, own = _mismatches(tmp_path, no_new_state="keep")
    assert summary["reason"] == "inspected" and summary["failures"] == []
    assert {k for k, _ in bad} <= {6} and own == []  # (equal where u4 = u3 = u2)
    assert summary["kept_for_no_new_state"] == 4  # ticks 5 and 11, both quads
    summary, bad, _ = _mismatches(tmp_path, no_new_state="decide")
    assert summary["kept_for_no_new_state"] == 0
    assert (12, 0) in bad and (12, 1) in bad


def test_a_lost_state_predicted_is_the_state_the_vehicle_flew_to(tmp_path, indoor):
    """predict: the ground station flies the last state one step further with the command
    the vehicle's delay line applied; that is the vehicle's state to the bit, so the trained
    policy flies the undisturbed flight. keep (the same lost state) costs this world a tick."""
    guidance, cfg = indoor
    start = start_of(cfg, LOST_WORLD)
    ref, _, ref_veh, _ = fly(guidance, cfg, start, tmp_path, name="ref")
    seen = {}

    def lose(k, loop, vehicles):
        if k == 10:
            loop.link.receive()  # the states of tick 10 never arrive
        if k == 11 and loop.predict_on_no_state:  # tick 10 decided on its prediction;
            # the vehicle has flown step 10
            seen["predicted"] = loop._flown[0][0]
            seen["flown"] = vehicles.positions[10][0].tolist()

    got, _, veh, _ = fly(guidance, cfg, start, tmp_path, name="predict", on_tick=lose,
                         no_new_state="predict")
    assert seen["predicted"] == seen["flown"]
    assert got["solve_time"] == ref["solve_time"] and got["reason"] == "inspected"
    assert torch.equal(torch.stack(veh.positions), torch.stack(ref_veh.positions))
    assert got["predicted_for_no_new_state"] == 1 and got["predicted_ahead"] == 0
    _, ticks, _ = read_log(tmp_path / "predict.jsonl")
    assert [(t["k"], t["predicted"]) for t in ticks if t.get("predicted")] == [(10, [0])]
    kept, _, _, _ = fly(guidance, cfg, start, tmp_path, name="keep", on_tick=lose,
                        no_new_state="keep")
    assert kept["solve_time"] == pytest.approx(ref["solve_time"] + cfg.dt)


def test_predicted_states_keep_the_planners_history_the_vehicles_delay_line(tmp_path):
    """Outdoor 2Q, the planner, the states of tick 5 lost: with predict the ground station's
    last D commands, the planner's own and each vehicle's delay line agree after every tick
    (with keep they differ after the lost state); a stall, which predict cannot tell from a
    lost state, is counted when the vehicle's next state shows the step it did not fly."""
    cfg = outdoor2q()
    planner = make_guidance("planner", cfg)
    bad, own = [], []

    def check(k, loop, vehicles):
        bad.extend((k, i) for i in range(cfg.n_agents)
                   if not torch.equal(vehicles.env.history[0, i], loop.history[i]))
        if k > 0 and not torch.equal(planner.history[0], loop.history):
            own.append(k)
        if k == 5:
            loop.link.receive()

    start = start_of(cfg, SHORT_WORLD)
    summary, _, _, _ = fly(planner, cfg, start, tmp_path, on_tick=check, no_new_state="predict")
    assert summary["reason"] == "inspected" and summary["failures"] == []
    assert bad == [] and own == [] and summary["predicted_for_no_new_state"] == 2
    stalled, _, _, _ = fly(make_guidance("planner", cfg), cfg, start, tmp_path, name="stall",
                           stalls={10}, no_new_state="predict")
    assert stalled["reason"] == "inspected" and stalled["predicted_ahead"] == 2


@pytest.mark.parametrize("arrived", [-0.02, 0.02])
def test_sitl_moves_its_steps_off_the_setpoints_without_a_tick_going_stateless(arrived):
    """Real-time SITL steps every dt = 0.2 s (at 0, 0.2, ...); a setpoint arrived 0.02 s
    before / after the step at 0. The moved step is the first after the setpoint, mid-way
    between arrivals, and its state is out before the next setpoint (and tick) at
    arrived + dt: the vehicle flies every setpoint once."""
    dt = 0.2
    t_next = 0.0 if arrived < 0 else dt  # the next step, as run() holds it
    moved = t_next + phase_shift(t_next - arrived, dt)
    assert arrived + dt / 4 <= moved <= arrived + 3 * dt / 4
