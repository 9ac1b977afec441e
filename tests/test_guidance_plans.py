"""What the baselines plan: the planner's stripes and turning points, the zig-zag's
waypoints, the greedy tile assignment."""

import pytest
import torch

from runway_rl.envs import preset
from runway_rl.envs.geometry import tile_edges
from runway_rl.guidance.partition import plan_sweeps
from runway_rl.guidance.targets import greedy_targets, tile_boxes
from runway_rl.guidance.zigzag import ZigzagGuidance, zigzag_waypoints


def _plan(cfg, pos, pending=None, alive=None, margin=0.1):
    ex, ey = tile_edges(cfg.length, cfg.width, cfg.tiles_long, cfg.tiles_wide,
                        dtype=torch.float32)
    pos = torch.tensor(pos, dtype=torch.float32)
    b, q = pos.shape[:2]
    if pending is None:
        pending = torch.tensor(cfg.tile_mask()).expand(b, -1, -1)
    alive = torch.ones(b, q, dtype=torch.bool) if alive is None else alive
    return plan_sweeps(pending, pos, torch.zeros_like(pos), alive, ex, ey,
                       a_max=cfg.accel_max, v_max=cfg.vel_max, margin=margin)


def test_outdoor_single_quad_sweeps_across_the_width():
    cfg = preset("outdoor")
    p = _plan(cfg, [[[-62.0, -6.25]], [[62.0, 6.25]]])
    assert p.axis.tolist() == [0, 0]  # advance along the length, oscillate across
    assert p.sigma.tolist() == [[1.0], [-1.0]]  # from the nearer end
    assert p.n_tp.tolist() == [[9], [9]]  # one turning point per column boundary
    assert p.g[0, 0].tolist() == pytest.approx([-62 + 15.5 * i for i in range(9)])
    assert p.side[0, 0].tolist() == [-1, 1, -1, 1, -1, 1, -1, 1, -1]  # starts low (corner)
    assert p.side[1, 0, 0] == 1  # the other corner starts high
    # turning past the inner edge of the end rows (±3.125 m) by 10 % of a tile
    assert p.target[0, 0, :3].tolist() == pytest.approx([-3.4375, 3.4375, -3.4375])
    assert p.bounds[0, 0, 1].tolist() == pytest.approx([3.125, 3.125])
    assert p.lanes[0, 0, :3].tolist() == [[-1, 0], [0, 1], [1, 2]]  # lanes met, in order


def test_indoor_geometry_flips_the_sweep():
    # indoor tiles are 0.5 m along x and 1 m across: passes along the length win
    p = _plan(preset("indoor"), [[[-2.0, -2.0]]])
    assert p.axis.tolist() == [1] and p.n_tp.tolist() == [[5]]


def test_two_quads_take_balanced_stripes():
    cfg = preset("outdoor", n_agents=2)
    p = _plan(cfg, [[[-50.0, 0.0], [50.0, 0.0]], [[50.0, 0.0], [-50.0, 0.0]]])
    # 4 columns each; the quad on the left gets the left half, starting at its end
    assert p.n_tp.tolist() == [[5, 5], [5, 5]]
    assert p.g[0, 0, :5].tolist() == [-62.0, -46.5, -31.0, -15.5, 0.0]
    assert p.g[0, 1, :5].tolist() == [62.0, 46.5, 31.0, 15.5, 0.0]
    assert torch.equal(p.g[1].flip(0), p.g[0])  # whichever its index


def test_failed_quad_gets_nothing_and_the_other_takes_all():
    cfg = preset("outdoor", n_agents=2)
    alive = torch.tensor([[False, True]])
    p = _plan(cfg, [[[-31.0, 0.0], [31.0, 0.0]]], alive=alive)
    assert p.n_tp.tolist() == [[0, 9]]


def test_only_pending_lanes_are_swept():
    cfg = preset("outdoor")
    pending = torch.zeros(1, 8, 4, dtype=torch.bool)
    pending[0, 5:, :] = True  # columns 5..7 left
    pending[0, 6, 0] = False
    p = _plan(cfg, [[[60.0, 0.0]]], pending=pending)
    assert p.n_tp.tolist() == [[4]]
    assert sorted(p.g[0, 0, :4].tolist()) == pytest.approx([15.5, 31.0, 46.5, 62.0])
    # column 6 now spans rows 1..3: its low turning point is shallower
    lanes, bounds = p.lanes[0, 0, :4], p.bounds[0, 0, :4]
    low6 = [bounds[k, j].item() for k in range(4) for j in range(2)
            if lanes[k, j] == 6 and p.side[0, 0, k] < 0]
    assert low6 == pytest.approx([0.0])  # inner edge of row 1 instead of -3.125


def test_c_shape_arms_need_less_oscillation():
    cfg = preset("outdoor", n_agents=1, shape="C")
    p = _plan(cfg, [[[-62.0, -6.25]]])
    # the middle columns have rows 0..1 only: the high turn stops at row 1's lower edge
    hi = p.target[0, 0][(p.side[0, 0] > 0) & (p.g[0, 0] > -20) & (p.g[0, 0] < 20)]
    assert hi.numel() > 0 and (hi < 3.125).all()


def test_zigzag_waypoints_guarantee_the_end_rows():
    cfg = preset("outdoor")
    wp = zigzag_waypoints(cfg, 2.5)
    assert wp.shape == (8, 2, 2)
    assert wp[:, :, 0].tolist() == [[-54.25 + 15.5 * j] * 2 for j in range(8)]
    assert wp[0].tolist() == [[-54.25, -5.625], [-54.25, 5.625]]  # low first, then high
    assert wp[1, 0, 1] == 5.625  # alternating
    assert ZigzagGuidance(cfg).reach == 2.5  # the paper's 2.5 m outdoors
    assert ZigzagGuidance(preset("indoor")).reach == pytest.approx(0.2)
    assert ZigzagGuidance(preset("outdoor", n_agents=2)).slices == [(0, 8), (8, 16)]


def test_greedy_assignment_spreads_the_quads():
    cfg = preset("outdoor", n_agents=2)
    ex, ey = tile_edges(cfg.length, cfg.width, 8, 4, dtype=torch.float32)
    boxes = tile_boxes(ex, ey)
    pos = torch.tensor([[[-60.0, -5.0], [-58.0, -5.0]]])
    vel = torch.zeros_like(pos)
    pending = torch.zeros(1, 32, dtype=torch.bool)
    pending[0, [0, 1, 28]] = True  # two tiles under both quads (a tie), one far away
    aim, tile, has = greedy_targets(pos, vel, torch.ones(1, 2, dtype=torch.bool), pending,
                                    boxes, 0.3, cfg.accel_max, cfg.vel_max)
    assert has.all()
    # ties go to quad 0; quad 1 reaches the far tile first, claims it and flies there
    assert tile[0, 0].item() in (0, 1) and tile[0, 1].item() == 28
    dead = greedy_targets(pos, vel, torch.tensor([[True, False]]), pending, boxes, 0.3,
                          cfg.accel_max, cfg.vel_max)[2]
    assert dead.tolist() == [[True, False]]
    none = greedy_targets(pos, vel, torch.ones(1, 2, dtype=torch.bool), pending & False,
                          boxes, 0.3, cfg.accel_max, cfg.vel_max)[2]
    assert not none.any()
    # the aim point lies inside the tile, 0.3 m in from the nearest edge
    assert aim[0, 0].tolist() == pytest.approx([-60.0, -5.0])
