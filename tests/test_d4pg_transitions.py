"""n-step per-agent transitions: rewards, discounts, bootstrap flags, failures, batch edges."""

import pytest
import torch
from tensordict import TensorDict

from runway_rl.d4pg import TransitionBuilder, make_actor
from runway_rl.envs import RunwayInspectionEnv, preset


def hand_rollout(reward_scale=(1.0, 10.0)):
    """One world, T = 8 steps, Q = 2 quads. Agent q's reward at step t is (t+1)·scale_q,
    its observation at t is t (next observation t+1). The episode terminates at t = 2
    and is truncated at t = 5; quad 1 fails during step 7."""
    t, q = 8, 2
    steps = torch.arange(t, dtype=torch.float32)
    reward = (steps + 1).view(1, t, 1, 1) * torch.tensor(reward_scale).view(1, 1, q, 1)
    obs = steps.view(1, t, 1, 1).expand(1, t, q, 3).clone()
    terminated = torch.zeros(1, t, 1, dtype=torch.bool)
    truncated = torch.zeros(1, t, 1, dtype=torch.bool)
    terminated[0, 2], truncated[0, 5] = True, True
    alive = torch.ones(1, t, q, 1, dtype=torch.bool)
    alive[0, 7, 1] = False
    return TensorDict({
        "agents": TensorDict({"observation": obs, "action": torch.zeros(1, t, q, 2)}, [1, t, q]),
        "next": TensorDict({
            "agents": TensorDict({"observation": obs + 1, "reward": reward, "alive": alive},
                                 [1, t, q]),
            "done": terminated | truncated, "terminated": terminated, "truncated": truncated},
            [1, t]),
    }, [1, t])


# gamma = 0.5, n = 3, by hand. Agent 0, rewards 1..8:
#   t=0: 1 + .5·2 + .25·3 = 2.75 (k=3, ends at the termination t=2: no bootstrap)
#   t=1: 2 + .5·3 = 3.5 (k=2), t=2: 3 (k=1)                 -> terminated, next obs 3
#   t=3: 4 + .5·5 + .25·6 = 8 (k=3, ends at the truncation t=5: bootstrap), t=4: 5 + 3 = 8,
#   t=5: 6                                                    -> next obs 6, done, not terminated
#   t=6: 7 + .5·8 = 11 (k=2, cut by the batch end), t=7: 8 (k=1) -> next obs 8, bootstrap
# Agent 1 (rewards x10) is the same up to t=5; it fails during step 7, so its t=6 window
# stops before the failure (70, k=1, next obs 7, bootstrap) and t=7 is not kept.
EXPECTED = {
    "reward": [2.75, 3.5, 3, 8, 8, 6, 11, 8] + [27.5, 35, 30, 80, 80, 60, 70],
    "k": [3, 2, 1, 3, 2, 1, 2, 1] + [3, 2, 1, 3, 2, 1, 1],
    "terminated": [1, 1, 1, 0, 0, 0, 0, 0] + [1, 1, 1, 0, 0, 0, 0],
    "done": [1, 1, 1, 1, 1, 1, 0, 0] + [1, 1, 1, 1, 1, 1, 0],
    "obs": [0, 1, 2, 3, 4, 5, 6, 7] + [0, 1, 2, 3, 4, 5, 6],
    "next_obs": [3, 3, 3, 6, 6, 6, 8, 8] + [3, 3, 3, 6, 6, 6, 7],
}


def test_hand_computed_n_step_transitions():
    out = TransitionBuilder(gamma=0.5, n_steps=3)(hand_rollout())
    assert out.batch_size == torch.Size([15])
    assert out["next", "agents", "reward"].squeeze(-1).tolist() == EXPECTED["reward"]
    k = out["steps_to_next_obs"].squeeze(-1)
    assert k.tolist() == EXPECTED["k"]
    torch.testing.assert_close(out["gamma"].squeeze(-1), 0.5 ** k.float())
    assert out["next", "terminated"].squeeze(-1).long().tolist() == EXPECTED["terminated"]
    assert out["next", "done"].squeeze(-1).long().tolist() == EXPECTED["done"]
    assert out["agents", "observation"][:, 0].tolist() == EXPECTED["obs"]
    assert out["next", "agents", "observation"][:, 0].tolist() == EXPECTED["next_obs"]
    assert out["agents"].batch_size == torch.Size([15])  # nesting kept for the modules


def test_one_step_is_plain_td0():
    out = TransitionBuilder(gamma=0.9, n_steps=1)(hand_rollout())
    assert out["next", "agents", "reward"][:8].squeeze(-1).tolist() == [1, 2, 3, 4, 5, 6, 7, 8]
    assert (out["steps_to_next_obs"] == 1).all()
    torch.testing.assert_close(out["gamma"], torch.full((15, 1), 0.9))
    assert out["next", "terminated"][:8].squeeze(-1).long().tolist() == [0, 0, 1, 0, 0, 0, 0, 0]


def test_worker_and_world_dims_are_independent_trajectories():
    """[K=2, B=3, T] input: each (worker, world) row equals the single-row result."""
    rows = [hand_rollout((1.0 + i, 10.0 - i)) for i in range(6)]
    batch = torch.stack([torch.cat(rows[:3], 0), torch.cat(rows[3:], 0)], 0)
    assert batch.batch_size == torch.Size([2, 3, 8])
    builder = TransitionBuilder(gamma=0.5, n_steps=3)
    out = builder(batch)
    singles = torch.cat([builder(r) for r in rows], 0)
    assert out.batch_size == singles.batch_size == torch.Size([6 * 15])
    for key in [("next", "agents", "reward"), "gamma", ("next", "terminated"),
                ("next", "agents", "observation")]:
        torch.testing.assert_close(out[key], singles[key])


def test_failed_quads_are_excluded_on_the_real_env():
    torch.manual_seed(0)
    cfg = preset("outdoor", n_agents=2, failure_prob=1.0, failure_window=2.0, max_steps=20)
    env = RunwayInspectionEnv(cfg, batch_size=8, seed=1)
    actor = make_actor(env.obs_dim, env.agent_action_spec, hidden=(16, 16))
    with torch.no_grad():
        ro = env.rollout(30, actor, break_when_any_done=False)
    alive = ro["next", "agents", "alive"]
    assert (~alive).sum() > 20  # failures happened
    out = TransitionBuilder(gamma=0.99, n_steps=5)(ro)
    assert out.numel() == int(alive.sum())
    parked = (env.park / env.p_scale).float()  # normalised parked position (obs[:2])
    raw_parked = torch.isclose(ro["next", "agents", "observation"][..., :2], parked, atol=1e-6)
    assert raw_parked.all(-1).sum() == (~alive).sum()  # the rollout does hold parked quads
    for key in [("agents", "observation"), ("next", "agents", "observation")]:
        at_park = torch.isclose(out[key][:, :2], parked, atol=1e-6).all(-1)
        assert not at_park.any(), key
    assert out["gamma"].max() <= 1.0 and out["gamma"].min() >= 0.99 ** 5 - 1e-6


@pytest.mark.parametrize("kwargs, match", [
    ({"gamma": 0.0, "n_steps": 3}, "gamma"), ({"gamma": 1.5, "n_steps": 3}, "gamma"),
    ({"gamma": 0.9, "n_steps": 0}, "n_steps"), ({"gamma": 0.9, "n_steps": 2.0}, "n_steps"),
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        TransitionBuilder(**kwargs)


def test_missing_key_is_named():
    ro = hand_rollout()
    del ro["next", "agents", "alive"]
    with pytest.raises(ValueError, match="alive"):
        TransitionBuilder(0.9, 2)(ro)
