"""The solve-time lower bound: hand-computed cases, its properties, and that no guidance
ever beats it."""

import pytest
import torch

from runway_rl.envs import RunwayInspectionEnv, preset
from runway_rl.evaluation.harness import run_episodes
from runway_rl.evaluation.initial_conditions import initial_positions
from runway_rl.evaluation.lower_bound import solve_time_lower_bound
from runway_rl.guidance import make_guidance


def _at(*pts):
    return torch.tensor([pts], dtype=torch.float64)


def test_one_quad_from_the_corner_by_hand():
    cfg = preset("outdoor")
    # x must reach the last column (x >= 46.5) from -62: 108.5 m from rest at 2.5 m/s²
    # capped at 5 m/s = 2 s (5 m) + 103.5 m / 5 m/s = 22.7 s; y needs far less; + D·dt
    # = 0.6 s of delay; 23.3 s rounded up to a step: 23.4 s
    assert float(solve_time_lower_bound(cfg, _at([-62.0, -6.25]))) == pytest.approx(23.4)
    no_delay = cfg.replace(delay_steps=0)
    assert float(solve_time_lower_bound(no_delay, _at([-62.0, -6.25]))) == pytest.approx(22.8)


def test_centre_start_must_visit_both_ends():
    cfg = preset("outdoor", delay_steps=0)
    # from x = 0 at rest: to one end column (46.5 m) and back across to the other
    # (93 m): rest-to-rest 46.5 m = 46.5 / 5 + 2 = 11.3 s, then 93 m rest-to-free = 19.6 s
    assert float(solve_time_lower_bound(cfg, _at([0.0, 0.0]))) == pytest.approx(31.0)


def test_two_quads_split_the_ends():
    cfg = preset("outdoor", n_agents=2, delay_steps=0)
    one = float(solve_time_lower_bound(cfg.replace(n_agents=1), _at([0.0, 0.0])))
    two = float(solve_time_lower_bound(cfg, _at([0.0, 0.0], [0.0, 0.0])))
    # each quad takes one end column: 46.5 m rest-to-free = 2 + 41.5 / 5 = 10.3 s
    assert two == pytest.approx(10.4)  # rounded up to a step
    assert two < one


def test_dynamics_mode_allows_the_overshoot():
    cfg = preset("outdoor")
    p = _at([-62.0, -6.25])
    assert solve_time_lower_bound(cfg, p, dynamics="dynamics") < solve_time_lower_bound(cfg, p)


def test_bad_shape():
    with pytest.raises(ValueError, match="init_pos"):
        solve_time_lower_bound(preset("indoor"), torch.zeros(3, 2))


@pytest.mark.parametrize("name, q", [("outdoor", 2), ("indoor", 1)])
def test_no_guidance_beats_the_bound(name, q):
    cfg = preset(name, n_agents=q)
    n = 48
    init = initial_positions(cfg, n, 11)
    bound = solve_time_lower_bound(cfg, init)
    for g in ("planner", "greedy"):
        env = RunwayInspectionEnv(cfg, batch_size=n, seed=0)
        w = run_episodes(env, make_guidance(g, cfg), init, torch.full((n, q), -1))
        ok = w["success"]
        assert ok.all()
        assert (w["solve_time"][ok].double() >= bound[ok] - 1e-6).all(), g
