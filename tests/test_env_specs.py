"""TorchRL spec conformance of RunwayInspectionEnv over agents, dynamics, shapes and delays."""

import itertools

import pytest
import torch
from torchrl.envs.utils import check_env_specs

from runway_rl.envs import RunwayInspectionEnv, preset

CASES = list(itertools.product((1, 2, 5), ("kinematics", "dynamics"), ("rect", "C", "L"), (0, 3)))


@pytest.mark.parametrize("q, dynamics, shape, delay", CASES)
def test_check_env_specs(q, dynamics, shape, delay):
    cfg = preset("indoor", n_agents=q, dynamics=dynamics, shape=shape, delay_steps=delay,
                 failure_prob=0.5)
    env = RunwayInspectionEnv(cfg, batch_size=3, seed=q + delay)
    check_env_specs(env, seed=None)
    td = env.reset()
    obs = td["agents", "observation"]
    assert obs.shape == (3, q, env.obs_dim) == (3, q, 4 * q + 2 * delay + 32)
    assert td["inspected"].shape == (3, 8, 4) and td["failure_step"].shape == (3, q)
    assert env.n_tiles == int(env.mask.sum()) == (32 if shape == "rect" else 24)


def test_agent_action_spec_is_unbatched():
    env = RunwayInspectionEnv(preset("outdoor", n_agents=2), batch_size=4)
    spec = env.agent_action_spec
    assert spec.shape == (2,)
    assert spec.space.low.tolist() == [-2.5, -2.5] and spec.space.high.tolist() == [2.5, 2.5]
    assert env.full_action_spec["agents", "action"].shape == (4, 2, 2)


def test_rollout_keys_dtypes_and_shapes():
    env = RunwayInspectionEnv(preset("indoor", n_agents=2), batch_size=3, seed=0)
    r = env.rollout(4)
    assert r.batch_size == (3, 4)
    nxt = r["next"]
    assert nxt["agents", "reward"].shape == (3, 4, 2, 1)
    assert nxt["agents", "reward"].dtype == torch.float32
    assert nxt["agents", "observation"].dtype == torch.float32
    assert nxt["agents", "alive"].dtype == torch.bool
    assert nxt["step_count"][:, :, 0].tolist() == [[1, 2, 3, 4]] * 3
    for key in ("done", "terminated", "truncated"):
        assert nxt[key].shape == (3, 4, 1) and nxt[key].dtype == torch.bool
