"""Actor and distributional critic: shapes on env and replay batches, bounds, action join."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded

from runway_rl.d4pg import make_actor, make_critic
from runway_rl.envs import RunwayInspectionEnv, preset


def test_actor_runs_on_env_and_replay_batches_within_bounds():
    torch.manual_seed(0)
    env = RunwayInspectionEnv(preset("outdoor", n_agents=2), batch_size=3, seed=0)
    actor = make_actor(env.obs_dim, env.agent_action_spec)
    td = actor(env.reset())
    assert td["agents", "action"].shape == (3, 2, 2)
    flat = TensorDict({"agents": {"observation": 1e3 * torch.randn(50, env.obs_dim)}}, [50])
    a = actor(flat)["agents", "action"]
    assert a.shape == (50, 2)
    assert a.abs().max() <= 2.5 and a.abs().max() > 2.4  # saturates at the ±2.5 m/s² bound
    env.step(td)  # the env accepts it


def test_actor_scales_tanh_to_asymmetric_bounds():
    spec = Bounded(torch.tensor([-1.0, 0.0]), torch.tensor([3.0, 2.0]), (2,))
    actor = make_actor(4, spec, hidden=(8,))
    mlp = actor[0].module
    with torch.no_grad():
        for p in mlp.parameters():
            p.zero_()
    td = TensorDict({"agents": {"observation": torch.randn(5, 4)}}, [5])
    torch.testing.assert_close(actor(td)["agents", "action"], torch.tensor([[1.0, 1.0]] * 5))
    with torch.no_grad():
        mlp[-1].bias.copy_(torch.tensor([50.0, -50.0]))
    torch.testing.assert_close(actor(td)["agents", "action"], torch.tensor([[3.0, 0.0]] * 5))


def test_critic_layout_follows_config_and_action_joins_at_second_layer():
    critic = make_critic(42, 2)
    body = critic.module
    assert body.state_net[0].weight.shape == (400, 42)  # state only in the first layer
    assert body.join_state.weight.shape == (300, 400)
    assert body.join_action.weight.shape == (300, 2)
    assert body.head.weight.shape == (51, 300)
    custom = make_critic(10, 3, n_atoms=21, hidden=(32, 16, 8), activation="tanh").module
    assert [m.weight.shape[0] for m in custom.state_net if hasattr(m, "weight")] == [32, 16]
    assert custom.join_state.weight.shape == (8, 16) and custom.head.weight.shape == (21, 8)
    assert isinstance(custom.join_act, torch.nn.Tanh)
    td = TensorDict({"agents": {"observation": torch.randn(4, 6, 10),
                                "action": torch.randn(4, 6, 3)}}, [4])
    assert make_critic(10, 3, n_atoms=21, hidden=(32, 16, 8))(td)["agents", "q_logits"].shape \
        == (4, 6, 21)


def test_action_only_enters_after_the_state_layers():
    torch.manual_seed(1)
    body = make_critic(6, 2, hidden=(16, 8)).module
    obs = torch.randn(3, 6)
    a1, a2 = torch.randn(3, 2), torch.randn(3, 2)
    feats = body.state_net(obs)
    h1 = body.join_state(feats) + body.join_action(a1)
    torch.testing.assert_close(body(obs, a1), body.head(torch.relu(h1)))
    assert not torch.allclose(body(obs, a1), body(obs, a2))


@pytest.mark.parametrize("call, match", [
    (lambda: make_actor(4, Bounded(-1.0, 1.0, (3, 2))), "unbatched"),
    (lambda: make_actor(4, Bounded(-1.0, 1.0, (2,)), activation="swish"), "unknown activation"),
    (lambda: make_actor(0, Bounded(-1.0, 1.0, (2,))), "obs_dim"),
    (lambda: make_critic(4, 2, hidden=(64,)), "hidden"),
    (lambda: make_critic(4, 2, n_atoms=1), "n_atoms"),
    (lambda: make_critic(4, 0), "action_dim"),
])
def test_bad_arguments(call, match):
    with pytest.raises(ValueError, match=match):
        call()
