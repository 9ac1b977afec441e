"""Actor and distributional critic: shapes on env and replay batches, bounds, action join."""

import itertools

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


def _linear_shapes(module) -> list[tuple[int, int]]:
    return [(m.in_features, m.out_features) for m in module.modules()
            if isinstance(m, torch.nn.Linear)]


@pytest.mark.parametrize("obs, act, atoms, hidden", [(42, 2, 51, (400, 300)),
                                                     (10, 3, 21, (32, 16, 8))])
def test_critic_takes_the_state_first_and_the_action_at_the_last_hidden_layer(
        obs, act, atoms, hidden):
    """Paper Appendix A: state -> hidden[0] -> ... -> hidden[-2]; the action joins the
    last hidden layer (hidden[-1]); a linear head gives the atoms' logits."""
    shapes = sorted(_linear_shapes(make_critic(obs, act, n_atoms=atoms, hidden=hidden)))
    chain = [obs, *hidden]
    expected = sorted([*itertools.pairwise(chain), (act, hidden[-1]), (hidden[-1], atoms)])
    assert shapes == expected


def test_critic_value_depends_on_the_action_on_any_batch():
    torch.manual_seed(1)
    critic = make_critic(10, 3, n_atoms=21, hidden=(32, 16, 8))
    obs = torch.randn(4, 6, 10)
    out = [critic(TensorDict({"agents": {"observation": obs, "action": a}}, [4]))
           ["agents", "q_logits"] for a in (torch.zeros(4, 6, 3), torch.ones(4, 6, 3))]
    assert out[0].shape == (4, 6, 21)
    assert not torch.allclose(out[0], out[1])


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


def test_relu_equals_torch_relu_and_saves_no_bool_mask_when_compiled():
    """The networks' ReLU is nn.ReLU in eager mode, and (x + |x|) / 2 when compiled: the
    same values, and a backward that keeps floats, not the bool mask whose Inductor CPU
    kernel is slow. With nn.ReLU the compiled frozen pass saves a bool tensor."""
    from torch import nn

    from runway_rl.d4pg.networks import ReLU

    torch.manual_seed(0)
    x = torch.randn(64, 24) * 3
    x[0, :4] = torch.tensor([0.0, -0.0, 1e30, -1e30])
    assert torch.equal(ReLU()(x), torch.relu(x))
    w1, w2 = torch.randn(32, 24) * 0.2, torch.randn(1, 32) * 0.2  # frozen weights

    def saved_dtypes(act):
        def f(inp):
            return (act(inp @ w1.t()) @ w2.t()).sum()
        torch._dynamo.reset()
        fn = torch.compile(f)
        dtypes = []

        def pack(t):
            dtypes.append(t.dtype)
            return t

        inp = x.clone().requires_grad_()
        with torch.autograd.graph.saved_tensors_hooks(pack, lambda t: t):
            y = fn(inp)
        y.backward()
        return y, inp.grad, dtypes

    y, grad, dtypes = saved_dtypes(ReLU())
    y_ref, grad_ref, dtypes_ref = saved_dtypes(nn.ReLU())
    assert torch.bool in dtypes_ref  # the case the module is for (a test that can fail)
    assert torch.bool not in dtypes and dtypes
    inp = x.clone().requires_grad_()
    eager = (torch.relu(inp @ w1.t()) @ w2.t()).sum()
    eager.backward()
    for out, g in ((y, grad), (y_ref, grad_ref)):
        assert torch.allclose(out, eager, rtol=1e-5, atol=1e-4)
        assert torch.allclose(g, inp.grad, rtol=1e-5, atol=1e-5)
