"""Gaussian exploration: sigma schedule, clipping to the bounds, removal at evaluation."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded
from torchrl.envs.utils import ExplorationType, set_exploration_type

from runway_rl.d4pg import GaussianExploration, make_actor


def zero_actor(spec, obs_dim=4):
    """An actor whose action is the middle of the bounds."""
    actor = make_actor(obs_dim, spec, hidden=(8,))
    with torch.no_grad():
        for p in actor.parameters():
            p.zero_()
    return actor


def batch(n=20000, obs_dim=4):
    return TensorDict({"agents": {"observation": torch.randn(n, obs_dim)}}, [n])


def test_sigma_follows_the_paper_schedule():
    spec = Bounded(-2.0, 2.0, (2,))
    policy = GaussianExploration(zero_actor(spec), spec)
    assert policy.sigma == pytest.approx(4.0 / 3.0)
    policy.set_episode(10000)
    assert policy.sigma == pytest.approx(4.0 / 3.0 * 0.99998 ** 10000, rel=1e-6)
    policy.set_episode(2.5)  # fractional: episodes per world
    assert policy.sigma == pytest.approx(4.0 / 3.0 * 0.99998 ** 2.5, rel=1e-6)
    with pytest.raises(ValueError, match="n_episodes"):
        policy.set_episode(-1)


def test_noise_std_per_axis_and_clipping():
    torch.manual_seed(0)
    spec = Bounded(torch.tensor([-1.0, 0.0]), torch.tensor([3.0, 1.0]), (2,))
    policy = GaussianExploration(zero_actor(spec), spec, sigma_scale=0.05)
    a = policy(batch())["agents", "action"]
    mid = torch.tensor([1.0, 0.5])
    torch.testing.assert_close(a.std(0), torch.tensor([0.2, 0.05]), rtol=0.03, atol=0)
    torch.testing.assert_close(a.mean(0), mid, atol=0.005, rtol=0)
    wide = GaussianExploration(zero_actor(spec), spec, sigma_scale=3.0)
    a = wide(batch())["agents", "action"]
    assert (a >= spec.space.low).all() and (a <= spec.space.high).all()
    assert (a == spec.space.high).float().mean() > 0.3  # clipped, not rescaled


def test_deterministic_mode_removes_the_noise():
    torch.manual_seed(1)
    spec = Bounded(-2.0, 2.0, (2,))
    actor = make_actor(4, spec, hidden=(8,))
    policy = GaussianExploration(actor, spec)
    td = batch(64)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        det = policy(td.clone())["agents", "action"]
    mean = actor(td.clone())["agents", "action"]
    torch.testing.assert_close(det, mean)
    noisy = policy(td.clone())["agents", "action"]
    assert (noisy - mean).abs().mean() > 0.3


@pytest.mark.parametrize("kwargs, match", [
    ({"decay": 0.0}, "decay"), ({"decay": 1.5}, "decay"), ({"sigma_scale": -1.0}, "sigma_scale"),
])
def test_bad_arguments(kwargs, match):
    spec = Bounded(-2.0, 2.0, (2,))
    with pytest.raises(ValueError, match=match):
        GaussianExploration(zero_actor(spec), spec, **kwargs)
    with pytest.raises(ValueError, match="unbatched"):
        GaussianExploration(zero_actor(spec), Bounded(-2.0, 2.0, (4, 2)))
