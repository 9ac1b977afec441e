"""D4PGLoss: critic learns a known return distribution, DPG gradient, priorities, weights."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded
from torchrl.objectives import LossModule, SoftUpdate

from runway_rl.d4pg import D4PGLoss, ForeachSoftUpdate, make_actor, make_critic

OBS = 3
pytestmark = pytest.mark.filterwarnings("ignore:No target network updater")


def make_loss(seed=0, v_min=0.0, v_max=5.0, n_atoms=11, hidden=(32, 32)):
    torch.manual_seed(seed)
    spec = Bounded(-1.0, 1.0, (1,))
    actor = make_actor(OBS, spec, hidden=hidden)
    critic = make_critic(OBS, 1, n_atoms=n_atoms, hidden=hidden)
    return actor, critic, D4PGLoss(actor, critic, v_min=v_min, v_max=v_max, n_atoms=n_atoms)


def bandit_batch(n, g, reward, terminated=True):
    return TensorDict({
        "agents": {"observation": torch.randn(n, OBS, generator=g),
                   "action": torch.rand(n, 1, generator=g) * 2 - 1},
        "next": {"agents": {"observation": torch.randn(n, OBS, generator=g), "reward": reward},
                 "terminated": torch.full((n, 1), terminated)},
        "gamma": torch.full((n, 1), 0.9),
    }, [n])


def test_is_a_torchrl_loss_with_target_copies():
    _actor, _critic, loss = make_loss()
    assert isinstance(loss, LossModule)
    online = loss.critic_network_params.flatten_keys()
    target = loss.target_critic_network_params.flatten_keys()
    for k in online.keys():  # noqa: SIM118 (TensorDict has no __iter__ over keys)
        assert torch.equal(online[k], target[k])
        assert online[k].data_ptr() != target[k].data_ptr()
    assert loss.support.tolist() == pytest.approx([0.5 * i for i in range(11)])


def test_critic_learns_a_fixed_return_distribution():
    """One-step bandit, terminal: reward 1 w.p. 0.3, 4 w.p. 0.7 whatever the action.
    The critic's distribution must put 0.3 / 0.7 on the atoms at 1 and 4 (mean 3.1)."""
    _actor, critic, loss = make_loss()
    opt = torch.optim.Adam(loss.critic_network_params.values(True, True), lr=3e-3)
    g = torch.Generator().manual_seed(0)
    losses = []
    for _ in range(400):
        r = torch.where(torch.rand(256, 1, generator=g) < 0.3, 1.0, 4.0)
        out = loss(bandit_batch(256, g, r))
        opt.zero_grad()
        out["loss_critic"].backward()
        opt.step()
        losses.append(float(out["loss_critic"].detach()))
    probe = bandit_batch(512, g, torch.zeros(512, 1))
    with torch.no_grad():
        probs = torch.softmax(critic(probe)["agents", "q_logits"], -1).mean(0)
    assert losses[-1] < 0.75 * losses[0]
    # entropy of the target (0.3, 0.7) is the floor of the cross-entropy: 0.611 nats
    assert sum(losses[-20:]) / 20 == pytest.approx(0.611, abs=0.03)
    assert float(probs[2]) == pytest.approx(0.3, abs=0.04)
    assert float(probs[8]) == pytest.approx(0.7, abs=0.04)
    assert float(probs @ loss.support) == pytest.approx(3.1, abs=0.1)


def test_bootstrapped_target_uses_target_networks_and_discount():
    """Non-terminal: the target's mean is r + γ^k·E[Z_target(s', μ_target(s'))]."""
    actor, critic, loss = make_loss(v_min=-10.0, v_max=10.0, n_atoms=41)
    g = torch.Generator().manual_seed(1)
    td = bandit_batch(64, g, torch.full((64, 1), 0.5), terminated=False)
    with torch.no_grad():
        for p in loss.target_critic_network_params.values(True, True):
            p.add_(0.05 * torch.randn(p.shape, generator=g))
        nxt = td["next"].select(("agents", "observation")).clone()
        with loss.target_actor_network_params.to_module(actor):
            actor(nxt)
        with loss.target_critic_network_params.to_module(critic):
            z = loss.mean_value(critic(nxt)["agents", "q_logits"])
    target = loss.target_distribution(td)
    torch.testing.assert_close(target @ loss.support, 0.5 + 0.9 * z, atol=1e-4, rtol=0)
    td["next", "terminated"][:] = True
    torch.testing.assert_close(loss.target_distribution(td) @ loss.support,
                               torch.full((64,), 0.5), atol=1e-5, rtol=0)


def test_actor_gradient_reaches_only_the_actor_and_climbs_the_critic():
    """The actor loss's gradient reaches every actor weight and no critic weight, and it
    is the true gradient: a step along it changes the loss by step·|g|² to first order.
    Checked in float64 so that the change (~1e-6) is far above the resolution."""
    _actor, _critic, loss = make_loss()
    loss = loss.double()
    g = torch.Generator().manual_seed(2)
    td = bandit_batch(128, g, torch.zeros(128, 1)).double()
    loss.loss_actor(td).backward()
    assert all(p.grad is None for p in loss.critic_network_params.values(True, True))
    params = [p for p in loss.actor_network_params.values(True, True) if p.requires_grad]
    assert params and all(p.grad is not None and p.grad.abs().sum() > 0 for p in params)
    before = float(loss.loss_actor(td).detach())
    sq_norm = sum(float(p.grad.pow(2).sum()) for p in params)
    step = 1e-3 / max(sq_norm, 1e-12) ** 0.5  # a parameter move of norm 1e-3
    with torch.no_grad():
        for p in params:
            p.sub_(step * p.grad)
    after = float(loss.loss_actor(td).detach())
    # the critic's value of the actor's actions rises by about step·|g|²
    assert before - after == pytest.approx(step * sq_norm, rel=0.1)
    assert before - after > 1e3 * torch.finfo(torch.float64).eps * abs(before)


def test_td_error_and_importance_weights():
    actor, critic, loss = make_loss()
    g = torch.Generator().manual_seed(3)
    td = bandit_batch(64, g, torch.rand(64, 1, generator=g) * 5)
    per_sample = D4PGLoss(actor, critic, 0.0, 5.0, 11, reduction="none")
    ce = per_sample(td.clone())["loss_critic"]
    out = loss(td)
    assert td["td_error"].shape == (64,) and not td["td_error"].requires_grad
    torch.testing.assert_close(td["td_error"], ce.detach())
    torch.testing.assert_close(out["loss_critic"], ce.mean())
    weighted = td.clone()
    weighted["priority_weight"] = torch.cat([torch.ones(32), torch.zeros(32)])
    torch.testing.assert_close(loss(weighted)["loss_critic"], ce[:32].mean())


def test_soft_update_moves_targets_by_eps():
    _actor, _critic, loss = make_loss()
    stock_loss = make_loss()[2]
    fast, stock = ForeachSoftUpdate(loss, eps=0.999), SoftUpdate(stock_loss, eps=0.999)
    assert isinstance(fast, SoftUpdate)
    with torch.no_grad():
        for l in (loss, stock_loss):
            for p in l.critic_network_params.values(True, True):
                p.add_(1.0)
    before = loss.target_critic_network_params.flatten_keys().clone()
    fast.step()
    stock.step()
    after = loss.target_critic_network_params.flatten_keys()
    online = loss.critic_network_params.flatten_keys()
    for k in after.keys():  # noqa: SIM118
        torch.testing.assert_close(after[k], 0.999 * before[k] + 0.001 * online[k])
        torch.testing.assert_close(after[k], stock_loss.target_critic_network_params.flatten_keys()[k])


@pytest.mark.parametrize("kwargs, match", [
    ({"v_min": 1.0, "v_max": 1.0}, "v_min must be < v_max"),
    ({"v_min": float("nan"), "v_max": 1.0}, "v_min must be a finite"),
    ({"v_min": 0.0, "v_max": 1.0, "n_atoms": 1}, "n_atoms"),
])
def test_bad_arguments(kwargs, match):
    actor, critic, _ = make_loss()
    with pytest.raises(ValueError, match=match):
        D4PGLoss(actor, critic, **kwargs)


def test_atom_count_mismatch_is_reported():
    actor, critic, _ = make_loss(n_atoms=11)
    loss = D4PGLoss(actor, critic, 0.0, 5.0, n_atoms=21)
    with pytest.raises(ValueError, match="n_atoms=21"):
        loss(bandit_batch(4, torch.Generator().manual_seed(0), torch.zeros(4, 1)))


def test_missing_entry_is_named():
    _, _, loss = make_loss()
    td = bandit_batch(4, torch.Generator().manual_seed(0), torch.zeros(4, 1))
    del td["gamma"]
    with pytest.raises(ValueError, match="gamma"):
        loss(td)
