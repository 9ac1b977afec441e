"""The guidance interface: factory, keys, bounds, failed quads, per-world reset."""

import pytest
import torch

from runway_rl.envs import RunwayInspectionEnv, preset
from runway_rl.evaluation.harness import run_episodes
from runway_rl.evaluation.initial_conditions import initial_positions
from runway_rl.guidance import GUIDANCES, make_guidance

ACTION, ALIVE = ("agents", "action"), ("agents", "alive")


def test_factory_names_and_errors():
    assert set(GUIDANCES) == {"zigzag", "planner", "greedy", "rollout"}
    with pytest.raises(ValueError, match=r"unknown guidance .spiral.*greedy.*planner.*rollout.*zigzag"):
        make_guidance("spiral", preset("indoor"))
    with pytest.raises(TypeError, match="RunwayConfig"):
        make_guidance("greedy", {"length": 4.0})
    with pytest.raises(ValueError, match="reach"):
        make_guidance("zigzag", preset("indoor"), reach=2.5)  # larger than half a column
    with pytest.raises(ValueError, match="margin"):
        make_guidance("planner", preset("indoor"), margin=0.7)


def _task(name, env, **kw):
    """The env preset, or for the rollout planner (17 copies of every world flown to the
    end at each step: minutes on these tasks) a 3x2-tile indoor area."""
    if name == "rollout":
        return preset("indoor", tiles_long=3, tiles_wide=2, max_steps=40, **kw)
    return preset(env, **kw)


@pytest.mark.parametrize("name", sorted(GUIDANCES))
def test_actions_within_bounds_and_zero_for_failed_quads(name):
    cfg = _task(name, "outdoor", n_agents=2, dynamics="dynamics")
    g = make_guidance(name, cfg)
    assert ACTION in g.out_keys and ("agents", "position") in g.in_keys
    env = RunwayInspectionEnv(cfg, batch_size=8, seed=1)
    td = env.reset()
    fs = torch.full((8, 2), -1)
    fs[:, 1] = 3
    td.set("failure_step", fs)
    td = env.reset(td.select("failure_step"))
    for _ in range(12):
        td = g(td)
        a = td.get(ACTION)
        assert a.shape == (8, 2, 2) and a.dtype == torch.float32
        assert (a.abs() <= cfg.accel_max + 1e-6).all()
        dead = ~td.get(ALIVE).squeeze(-1)
        assert (a[dead] == 0).all()
        td = env.step(td).get("next")
    assert (~td.get(ALIVE)[:, 1]).all()


@pytest.mark.parametrize("name", sorted(GUIDANCES))
def test_state_resets_with_the_episode(name):
    """The same module run twice on the same worlds (state reset at step_count == 0 and
    by ``reset()``) gives the same episodes, and a bigger batch re-allocates its state."""
    cfg = _task(name, "indoor", n_agents=2)
    g = make_guidance(name, cfg)
    init = initial_positions(cfg, 6, 3)
    fails = torch.full((6, 2), -1)
    out = []
    for b in (6, 6):
        env = RunwayInspectionEnv(cfg, batch_size=b, seed=0)
        out.append(run_episodes(env, g, init, fails))
    assert torch.equal(out[0]["solve_time"], out[1]["solve_time"])
    assert torch.equal(out[0]["distance"], out[1]["distance"])
    big = initial_positions(cfg, 9, 3)
    env = RunwayInspectionEnv(cfg, batch_size=9, seed=0)
    w = run_episodes(env, g, big, torch.full((9, 2), -1))
    assert torch.equal(w["solve_time"][:6], out[0]["solve_time"])  # same worlds, same result


def test_wrong_team_size_is_refused():
    g = make_guidance("greedy", preset("indoor", n_agents=2))
    env = RunwayInspectionEnv(preset("indoor"), batch_size=2, seed=0)
    with pytest.raises(ValueError, match="2 agents"):
        g(env.reset())
