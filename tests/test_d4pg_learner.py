"""D4PGLearner: one update, shared weights with the acting policy, bit-exact resume."""

import copy

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded

from runway_rl.d4pg import D4PGLearner, make_actor, make_critic

OBS, N = 6, 32


def make(seed):
    torch.manual_seed(seed)
    actor = make_actor(OBS, Bounded(-2.0, 2.0, (2,)), hidden=(24, 16))
    critic = make_critic(OBS, 2, n_atoms=11, hidden=(24, 16))
    return actor, critic, D4PGLearner(actor, critic, v_min=-1.0, v_max=4.0, n_atoms=11,
                                      lr_actor=1e-3, lr_critic=1e-3)


def sample(i):
    g = torch.Generator().manual_seed(i)
    return TensorDict({
        "agents": {"observation": torch.randn(N, OBS, generator=g),
                   "action": torch.rand(N, 2, generator=g) * 4 - 2},
        "next": {"agents": {"observation": torch.randn(N, OBS, generator=g),
                            "reward": torch.rand(N, 1, generator=g) * 3},
                 "terminated": torch.rand(N, 1, generator=g) < 0.2},
        "gamma": torch.full((N, 1), 0.99 ** 3),
        "priority_weight": torch.rand(N, generator=g),
    }, [N])


def flat(learner):
    return {k: v.clone() for k, v in learner.loss.state_dict().items()}


def test_update_steps_both_networks_and_the_targets():
    _actor, _critic, learner = make(0)
    before = flat(learner)
    s = sample(0)
    out = learner.update(s)
    assert set(out) >= {"loss_actor", "loss_critic"}
    assert all(isinstance(v, torch.Tensor) and not v.requires_grad for v in out.values())
    assert s["td_error"].shape == (N,) and (s["td_error"] > 0).all()
    after = flat(learner)
    changed = {k for k in before if not torch.equal(before[k], after[k])}
    for net in ("actor_network_params", "critic_network_params"):
        assert any(k.startswith(net) for k in changed), net
        assert any(k.startswith("target_" + net) for k in changed), "target_" + net
    # targets moved by 0.1 % of the way to the new online weights
    key = "critic_network_params.module.head.weight"
    torch.testing.assert_close(after["target_" + key],
                               0.999 * before["target_" + key] + 0.001 * after[key])
    assert learner.n_updates == 1


def test_the_acting_actor_shares_the_learner_weights():
    actor, _critic, learner = make(1)
    td = TensorDict({"agents": {"observation": torch.randn(5, OBS)}}, [5])
    a0 = actor(td.clone())["agents", "action"].detach()
    for i in range(5):
        learner.update(sample(i))
    a1 = actor(td.clone())["agents", "action"].detach()
    assert not torch.allclose(a0, a1)


def test_state_dict_round_trip_continues_bit_exactly():
    _, _, a = make(2)
    for i in range(4):
        a.update(sample(i))
    state = copy.deepcopy(a.state_dict())
    actor_b, _, b = make(99)  # different initial weights, overwritten by the load
    b.load_state_dict(state)
    assert b.n_updates == 4
    for i in range(4, 9):
        out_a, out_b = a.update(sample(i)), b.update(sample(i))
        assert torch.equal(out_a["loss_critic"], out_b["loss_critic"])
    fa, fb = flat(a), flat(b)
    assert fa.keys() == fb.keys() and all(torch.equal(fa[k], fb[k]) for k in fa)
    # the loaded weights reached the module used for acting
    td = TensorDict({"agents": {"observation": torch.randn(3, OBS)}}, [3])
    assert torch.equal(actor_b(td.clone())["agents", "action"],
                       a.loss.actor_network(td.clone())["agents", "action"])
    with pytest.raises(ValueError, match="lacks"):
        b.load_state_dict({"loss": state["loss"]})


@pytest.mark.parametrize("kwargs, match", [
    ({"lr_actor": 0.0}, "lr_actor"), ({"lr_critic": -1.0}, "lr_critic"),
    ({"target_eps": 0.0}, "target_eps"), ({"target_eps": 1.5}, "target_eps"),
])
def test_bad_arguments(kwargs, match):
    actor = make_actor(OBS, Bounded(-2.0, 2.0, (2,)), hidden=(8,))
    critic = make_critic(OBS, 2, n_atoms=11, hidden=(8, 8))
    with pytest.raises(ValueError, match=match):
        D4PGLearner(actor, critic, v_min=0.0, v_max=1.0, n_atoms=11, **kwargs)


def test_the_compiled_loss_is_one_graph():
    """``compile=True`` traces ``losses`` in one piece: no graph break (the target networks
    are bound before, not inside, the first traced call)."""
    torch._dynamo.reset()
    torch.manual_seed(0)
    actor = make_actor(OBS, Bounded(-2.0, 2.0, (2,)), hidden=(24, 16))
    critic = make_critic(OBS, 2, n_atoms=11, hidden=(24, 16))
    learner = D4PGLearner(actor, critic, v_min=-1.0, v_max=4.0, n_atoms=11, compile=True)
    explained = torch._dynamo.explain(learner.loss.losses)(**learner.loss.tensors(sample(0)))
    assert explained.graph_break_count == 0, explained.break_reasons
    assert explained.graph_count == 1


def test_an_annealed_bc_weight_does_not_recompile_the_loss(monkeypatch):
    """The BC weight changes at every update (a Python float argument of the compiled loss):
    it must become a graph input, not a constant that recompiles each update. Graphs and
    recompiles are dynamo's (the backend only runs them): ``aot_eager`` saves Inductor's
    C++ build, ~50 s of a CI run."""
    import functools

    import torch._dynamo.utils as dynamo_utils

    monkeypatch.setattr(torch, "compile", functools.partial(torch.compile, backend="aot_eager"))
    torch._dynamo.reset()
    dynamo_utils.counters.clear()
    torch.manual_seed(0)
    actor = make_actor(OBS, Bounded(-2.0, 2.0, (2,)), hidden=(24, 16))
    critic = make_critic(OBS, 2, n_atoms=11, hidden=(24, 16))
    learner = D4PGLearner(actor, critic, v_min=-1.0, v_max=4.0, n_atoms=11, compile=True,
                          bc_weight=1.0, bc_weight_final=0.1, bc_anneal_updates=10)
    weights = []
    for i in range(4):
        s = sample(i)
        s.set("demo", torch.arange(N) % 2 == 0)
        weights.append(learner.bc_weight)
        learner.update(s)
    assert len(set(weights)) == 4
    # >= 1: the counter is torch-internal; a renamed key must fail here, not read 0
    assert 1 <= dynamo_utils.counters["stats"]["unique_graphs"] <= 2
