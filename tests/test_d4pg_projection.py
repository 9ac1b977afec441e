"""Categorical projection of the n-step target onto the fixed support, and support bounds."""

import pytest
import torch

from runway_rl.d4pg import project_categorical, support_bounds
from runway_rl.envs import RunwayInspectionEnv, preset


def reference_projection(probs, support, reward, discount, bootstrap):
    """Brute force, one atom at a time: m_i = sum_j p_j·max(0, 1 − |clamp(Tz_j) − z_i| / Δz)."""
    n, k = probs.shape
    v_min, v_max = float(support[0]), float(support[-1])
    dz = (v_max - v_min) / (k - 1)
    out = torch.zeros(n, k, dtype=torch.float64)
    for s in range(n):
        for j in range(k):
            tz = float(reward[s]) + float(discount[s]) * float(bootstrap[s]) * float(support[j])
            tz = min(max(tz, v_min), v_max)
            for i in range(k):
                out[s, i] += float(probs[s, j]) * max(0.0, 1.0 - abs(tz - float(support[i])) / dz)
    return out


def random_case(seed, n=24, k=11):
    g = torch.Generator().manual_seed(seed)
    v_min = float(torch.empty(1).uniform_(-5, 0, generator=g))
    v_max = v_min + float(torch.empty(1).uniform_(1, 20, generator=g))
    support = torch.linspace(v_min, v_max, k, dtype=torch.float64)
    probs = torch.softmax(torch.randn(n, k, generator=g, dtype=torch.float64) * 2, -1)
    # rewards well outside the support on both sides, and inside
    reward = torch.empty(n, dtype=torch.float64).uniform_(v_min - 10, v_max + 10, generator=g)
    discount = torch.rand(n, generator=g, dtype=torch.float64)
    discount[:4] = 0.0  # gamma = 0
    discount[4:8] = 1.0
    bootstrap = (torch.rand(n, generator=g) > 0.3).double()  # ~30 % terminal
    return probs, support, reward, discount, bootstrap


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matches_brute_force_and_conserves_mass(seed):
    probs, support, reward, discount, bootstrap = random_case(seed)
    assert (bootstrap == 0).any() and (reward < support[0]).any() and (reward > support[-1]).any()
    got = project_categorical(probs, support, reward, discount, bootstrap)
    ref = reference_projection(probs, support, reward, discount, bootstrap)
    torch.testing.assert_close(got, ref, atol=1e-10, rtol=0)
    torch.testing.assert_close(got.sum(-1), torch.ones(len(probs), dtype=torch.float64))
    assert (got >= 0).all()


def test_trailing_singleton_and_broadcast_shapes_agree():
    probs, support, reward, discount, bootstrap = random_case(3)
    flat = project_categorical(probs, support, reward, discount, bootstrap)
    col = project_categorical(probs, support, reward[:, None], discount[:, None], bootstrap[:, None])
    torch.testing.assert_close(flat, col)
    scalar = project_categorical(probs, support, reward, 0.9, 1.0)
    torch.testing.assert_close(scalar, project_categorical(
        probs, support, reward, torch.full_like(reward, 0.9), torch.ones_like(reward)))


def test_terminal_transition_has_mean_reward():
    support = torch.linspace(-1.0, 32.0, 51, dtype=torch.float64)
    g = torch.Generator().manual_seed(4)
    probs = torch.softmax(torch.randn(6, 51, generator=g, dtype=torch.float64), -1)
    reward = torch.tensor([-0.7, 0.0, 3.3, 17.123, 31.99, 32.0], dtype=torch.float64)
    out = project_categorical(probs, support, reward, torch.full((6,), 0.95),
                              torch.zeros(6, dtype=torch.float64))
    torch.testing.assert_close(out @ support, reward, atol=1e-10, rtol=0)
    # at most two neighbouring atoms carry the mass of a terminal target
    assert ((out > 0).sum(-1) <= 2).all()


def test_mean_is_preserved_inside_the_support():
    """Away from the edges the projection keeps the mean: E[m] = r + γ·E[Z]."""
    support = torch.linspace(0.0, 10.0, 21, dtype=torch.float64)
    probs = torch.zeros(1, 21, dtype=torch.float64)
    probs[0, 4:9] = torch.tensor([0.1, 0.2, 0.4, 0.2, 0.1], dtype=torch.float64)
    f64 = {"dtype": torch.float64}
    out = project_categorical(probs, support, torch.tensor([1.3], **f64),
                              torch.tensor([0.9], **f64), torch.tensor([1.0], **f64))
    torch.testing.assert_close(out @ support, 1.3 + 0.9 * (probs @ support), atol=1e-12, rtol=0)


def test_bad_shapes_raise():
    support = torch.linspace(0, 1, 5)
    with pytest.raises(ValueError, match="atoms"):
        project_categorical(torch.ones(3, 4) / 4, support, torch.zeros(3), 0.9, 1.0)
    with pytest.raises(ValueError, match="reward must have shape"):
        project_categorical(torch.ones(3, 5) / 5, support, torch.zeros(4), 0.9, 1.0)


def test_support_bounds_follow_the_grid_and_shape():
    assert support_bounds(RunwayInspectionEnv(preset("grid9x"), batch_size=1).n_tiles) == (0.0, 288.0)
    c_shape = RunwayInspectionEnv(preset("outdoor", shape="C"), batch_size=1)
    assert c_shape.n_tiles < 32
    assert support_bounds(c_shape.n_tiles, v_margin=2.0) == (-2.0, float(c_shape.n_tiles))
    assert support_bounds(32, v_min=-1.0, v_max=40.0) == (-1.0, 40.0)
    with pytest.raises(ValueError, match="v_margin"):
        support_bounds(32, v_margin=-1.0)
    with pytest.raises(ValueError, match="v_min must be < v_max"):
        support_bounds(32, v_min=33.0)
