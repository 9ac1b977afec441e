"""Reward (paper eq. 9): shared new tiles, proximity penalty to working quads, off-area penalty."""

import math

import pytest
import torch
from tensordict import TensorDict

from runway_rl.envs import RunwayInspectionEnv, preset
from runway_rl.envs.reward import nearest_working_distance


def start(env, positions, failure_step=None):
    """Reset world(s) at scripted positions [B, Q, 2] m (and failure steps [B, Q])."""
    b, q = env.n_worlds, env.n_agents
    pos = torch.tensor(positions, dtype=torch.float32).expand(b, q, 2).clone()
    data = {"agents": TensorDict({"position": pos}, [b, q])}
    if failure_step is not None:
        data["failure_step"] = torch.tensor(failure_step).expand(b, q).clone()
    return env.reset(TensorDict(data, [b]))


def step_zero(env, td):
    td["agents", "action"] = torch.zeros(env.n_worlds, env.n_agents, 2)
    return env.step(td)["next"]


def test_proximity_penalty_indoor_is_about_001_at_2m():
    env = RunwayInspectionEnv(preset("indoor", n_agents=2), batch_size=1, seed=0)
    td = step_zero(env, start(env, [[-3.0, 3.0], [-1.0, 3.0]]))  # both off the area, 2 m apart
    r = td["agents", "reward"][0, :, 0]
    assert torch.allclose(r, torch.full((2,), -math.exp(-2.0 / 0.43)))
    assert r[0].item() == pytest.approx(-0.01, abs=5e-4)


def test_penalty_uses_the_nearest_other_quad():
    env = RunwayInspectionEnv(preset("outdoor", n_agents=3), batch_size=1, seed=0)
    # off the area (y = 20 m): d01 = 10, d02 = 15, d12 = sqrt(325)
    td = step_zero(env, start(env, [[0.0, 20.0], [10.0, 20.0], [0.0, 35.0]]))
    r = td["agents", "reward"][0, :, 0]
    c2 = 4.3
    expected = -torch.tensor([math.exp(-10 / c2), math.exp(-10 / c2), math.exp(-15 / c2)])
    assert torch.allclose(r, expected, atol=1e-7)


def test_failed_quads_get_zero_and_do_not_count_for_others():
    env = RunwayInspectionEnv(preset("outdoor", n_agents=3), batch_size=1, seed=0)
    td = step_zero(env, start(env, [[0.0, 20.0], [10.0, 20.0], [0.0, 35.0]], [[-1, 0, -1]]))
    r = td["agents", "reward"][0, :, 0]
    assert td["agents", "alive"][0, :, 0].tolist() == [True, False, True]
    assert r[1].item() == 0.0
    assert torch.allclose(r[[0, 2]], torch.full((2,), -math.exp(-15 / 4.3)))
    # with two quads and one failed, the survivor has no proximity penalty at all
    env2 = RunwayInspectionEnv(preset("outdoor", n_agents=2), batch_size=1, seed=0)
    td = step_zero(env2, start(env2, [[0.0, 20.0], [1.0, 20.0]], [[-1, 0]]))
    assert td["agents", "reward"][0, :, 0].tolist() == [0.0, 0.0]


def test_single_quad_has_no_proximity_penalty():
    env = RunwayInspectionEnv(preset("indoor"), batch_size=1, seed=0)
    td = step_zero(env, start(env, [[-3.0, 3.0]]))
    assert td["agents", "reward"].item() == 0.0


def test_new_tiles_are_shared_and_counted_once():
    env = RunwayInspectionEnv(preset("indoor", n_agents=2, proximity_c1=0.0), batch_size=2,
                              seed=0)
    # world 0: two different tiles; world 1: both quads in the same tile
    pos = torch.tensor([[[0.3, 0.4], [-1.75, -1.5]], [[0.3, 0.4], [0.35, 0.45]]])
    td = env.reset(TensorDict({"agents": TensorDict({"position": pos}, [2, 2])}, [2]))
    td = step_zero(env, td)
    assert td["agents", "reward"][..., 0].tolist() == [[2.0, 2.0], [1.0, 1.0]]
    td = step_zero(env, td)  # nothing new
    assert td["agents", "reward"][..., 0].tolist() == [[0.0, 0.0], [0.0, 0.0]]


def test_offrunway_penalty_and_masked_tiles():
    cfg = preset("indoor", n_agents=2, shape="L", proximity_c1=0.0, offrunway_penalty=0.05)
    env = RunwayInspectionEnv(cfg, batch_size=1, seed=0)
    # quad 0 over the cut quadrant of the L (off the area, no tile there), quad 1 over tile (0, 0)
    td = step_zero(env, start(env, [[1.3, 1.4], [-1.75, -1.5]]))
    r = td["agents", "reward"][0, :, 0]
    assert torch.allclose(r, torch.tensor([1.0 - 0.05, 1.0]))
    assert (td["inspected"][0] & env.mask).sum() == 1


def test_nearest_working_distance_directly():
    pos = torch.tensor([[[0.0, 0.0], [3.0, 4.0], [0.0, 1.0]]])
    alive = torch.tensor([[True, True, True]])
    assert nearest_working_distance(pos, alive).tolist() == [[1.0, pytest.approx(18**0.5), 1.0]]
    alive = torch.tensor([[True, True, False]])
    assert nearest_working_distance(pos, alive).tolist() == [[5.0, 5.0, 1.0]]
    alive = torch.tensor([[True, False, False]])
    assert nearest_working_distance(pos, alive)[0, 0].item() == math.inf
