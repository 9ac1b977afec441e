"""The planner's replanning: its regions between events, its quad orders, the axis hold and
its failure-intolerant variant."""

import pytest
import torch
from tensordict import TensorDict

from runway_rl.envs import RunwayInspectionEnv, preset
from runway_rl.envs.geometry import tile_edges
from runway_rl.evaluation import evaluate
from runway_rl.guidance import make_guidance
from runway_rl.guidance.partition import plan_sweeps


def _plan(cfg, pos, orders="all", vel=None):
    ex, ey = tile_edges(cfg.length, cfg.width, cfg.tiles_long, cfg.tiles_wide,
                        dtype=torch.float32)
    pos = torch.tensor(pos, dtype=torch.float32)
    b, q = pos.shape[:2]
    pending = torch.tensor(cfg.tile_mask()).expand(b, -1, -1)
    vel = torch.zeros_like(pos) if vel is None else torch.tensor(vel, dtype=torch.float32)
    return plan_sweeps(pending, pos, vel, torch.ones(b, q, dtype=torch.bool),
                       ex, ey, a_max=cfg.accel_max, v_max=cfg.vel_max, margin=0.1,
                       orders=orders)


def _fly(replan, steps, fail_step=None, worlds=8):
    cfg = preset("outdoor", n_agents=2, dynamics="dynamics")
    env = RunwayInspectionEnv(cfg, batch_size=worlds, seed=3)
    g = make_guidance("planner", cfg, replan=replan, margin=0.2)
    fail = torch.full((worlds, 2), 10**6, dtype=torch.long)
    if fail_step is not None:
        fail[:, 0] = fail_step
    td = env.reset(TensorDict({"failure_step": fail}, batch_size=(worlds,)))
    regions = []
    for _ in range(steps):
        td = g(td)
        regions.append((g.plan.axis.clone(), g.plan.start.clone(), g.plan.end.clone()))
        td = env.step(td).get("next")
    return regions


def test_event_mode_keeps_the_regions_until_a_quad_fails():
    regions = _fly("event", 60, fail_step=40)
    axis0, start0, end0 = regions[0]
    for axis, start, end in regions[:40]:  # no failure yet: the first plan's regions
        assert torch.equal(axis, axis0) and torch.equal(start, start0)
        assert torch.equal(end, end0)
    for axis, start, end in regions[41:]:  # quad 0 failed at step 40: quad 1 takes all
        assert torch.equal(start[:, 0], end[:, 0])  # quad 0's region is empty
    assert not torch.equal(regions[41][1], start0)


def test_unknown_replan_mode_is_named():
    with pytest.raises(ValueError, match="replan must be one of"):
        make_guidance("planner", preset("indoor"), replan="sometimes")


def test_failure_intolerant_planner_leaves_the_failed_quads_region():
    cfg = preset("outdoor", n_agents=2)
    g = lambda: make_guidance("planner", cfg, replan="event", fault_tolerant=False)
    assert evaluate(cfg, g(), n_worlds=16)["success_rate"] == 1.0
    s = evaluate(cfg, g(), n_worlds=16, failure=(0, 5.0))
    assert s["success_rate"] == 0.0 and s["tiles_left_timeout_mean"] > 0
    tolerant = evaluate(cfg, make_guidance("planner", cfg, replan="event"), n_worlds=16,
                        failure=(0, 5.0))
    assert tolerant["success_rate"] == 1.0


def _axes(axis_hold, worlds=32, steps=60):
    cfg = preset("indoor", n_agents=2, dynamics="dynamics")
    env = RunwayInspectionEnv(cfg, batch_size=worlds, seed=999)
    g = make_guidance("planner", cfg, replan="step", orders="position", margin=0.3,
                      axis_hold=axis_hold)
    td = env.reset()
    axes = []
    for _ in range(steps):
        td = g(td)
        axes.append(g.plan.axis.clone())
        td = env.step(td).get("next")
    return g, torch.stack(axes)  # [T, B]


def test_axis_hold_keeps_the_areas_advance_axis():
    free_g, free = _axes(0.0)
    held_g, held = _axes(1.0)
    assert free_g._area_axis() == held_g._area_axis() == 1  # indoor: along the length
    assert bool((free != 1).any())  # without a hold the axis switches in some steps
    assert bool((held == 1).all())
    with pytest.raises(ValueError, match="axis_hold must be >= 0"):
        make_guidance("planner", preset("indoor"), axis_hold=-1.0)


def test_step_replanning_intolerant_planner_keeps_the_plan_of_the_failure():
    """Replanning every step while both quads work (the plan follows the state), then,
    from quad 0's failure at step 40 on, the plan of step 40 unchanged: quad 1 never
    takes quad 0's region, so the flights cannot finish; the tolerant one finishes all."""
    cfg = preset("outdoor", n_agents=2, dynamics="dynamics")
    worlds = 8
    env = RunwayInspectionEnv(cfg, batch_size=worlds, seed=3)
    g = make_guidance("planner", cfg, replan="step", orders="position", margin=0.3,
                      fault_tolerant=False)
    fail = torch.full((worlds, 2), 10**6, dtype=torch.long)
    fail[:, 0] = 40
    td = env.reset(TensorDict({"failure_step": fail}, batch_size=(worlds,)))
    regions = []
    for _ in range(60):
        td = g(td)
        regions.append((g.plan.start.clone(), g.plan.end.clone()))
        td = env.step(td).get("next")
    assert any(not torch.equal(regions[t][0], regions[t + 1][0]) for t in range(39))
    for start, end in regions[41:]:  # after the failure: the plan of step 40, both regions
        assert torch.equal(start, regions[40][0]) and torch.equal(end, regions[40][1])
    assert bool((regions[40][0][:, 0] != regions[40][1][:, 0]).any())  # quad 0 kept its own
    cfg = preset("outdoor", n_agents=2)
    kw = {"replan": "step", "orders": "position", "margin": 0.3}
    intolerant = evaluate(cfg, make_guidance("planner", cfg, fault_tolerant=False, **kw),
                          n_worlds=16, failure=(0, 5.0))
    assert intolerant["success_rate"] == 0.0 and intolerant["tiles_left_timeout_mean"] > 1
    tolerant = evaluate(cfg, make_guidance("planner", cfg, **kw), n_worlds=16,
                        failure=(0, 5.0))
    assert tolerant["success_rate"] == 1.0


def test_a_plan_made_inside_a_lane_credits_the_turn_already_past():
    """Outdoor 1Q mid-flight: the quad is in lane 4 (x in [0, 15.5] m) heading to −x and
    −y, past the bound of the lane's highest pending tile (y >= 0), with lanes 0–3 and
    the three low tiles of lane 4 pending. Credited with the lane it is in, the plan's
    first turn is the high one, done already, and the next sweeps lane 4 down to the low
    extreme and crosses into lane 3 at that turn. Without the credit, entering lane 4 (a
    turn back to x = 15.5 m) costs the same for both extremes and the tie picks the low
    one first, then a sweep of lane 3 back up."""
    cfg = preset("outdoor")
    ex, ey = tile_edges(cfg.length, cfg.width, cfg.tiles_long, cfg.tiles_wide,
                        dtype=torch.float32)
    pending = torch.zeros(1, cfg.tiles_long, cfg.tiles_wide, dtype=torch.bool)
    pending[0, :4] = True
    pending[0, 4, :3] = True
    pos, vel = torch.tensor([[[9.2, 1.5]]]), torch.tensor([[[-4.5, -3.4]]])
    plans = {credit: plan_sweeps(pending, pos, vel, torch.ones(1, 1, dtype=torch.bool),
                                 ex, ey, a_max=cfg.accel_max, v_max=cfg.vel_max,
                                 margin=0.2, in_lane=credit) for credit in (False, True)}
    for p in plans.values():  # the same lanes and boundaries either way
        assert p.axis.tolist() == [0] and p.sigma.tolist() == [[-1.0]]
        assert p.lanes[0, 0, :2].tolist() == [[-1, 4], [4, 3]]
        assert p.g[0, 0, :2].tolist() == [15.5, 0.0]
    assert plans[True].side[0, 0, :3].tolist() == [1.0, -1.0, 1.0]
    assert plans[False].side[0, 0, :3].tolist() == [-1.0, 1.0, -1.0]


def test_receding_planner_is_as_fast_as_the_event_planner_with_one_quad():
    """Replanning every step, the plans credit the quad with the lane it is in: 32 indoor
    worlds in 11.64 s either way (12.04 s without the credit)."""
    cfg = preset("indoor", dynamics="dynamics")
    times = {replan: evaluate(cfg, make_guidance("planner", cfg, replan=replan, margin=0.3),
                              n_worlds=32, seed=5) for replan in ("event", "step")}
    assert times["event"]["success_rate"] == times["step"]["success_rate"] == 1.0
    assert times["step"]["solve_time_mean"] < times["event"]["solve_time_mean"] + 0.1
