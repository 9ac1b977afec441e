"""Categorical (L2 / Cramér) projection of an n-step Bellman target onto a fixed support.

Bellemare et al. 2017 (C51), Barth-Maron et al. 2018 (D4PG). Hand-written: TorchRL only
has this projection inlined in ``DistributionalDQNLoss.forward`` (discrete actions), not
as a reusable function.
"""

from __future__ import annotations

import torch

from runway_rl.d4pg.support import support_bounds  # noqa: F401  (also imported from here)


def project_categorical(probs: torch.Tensor, support: torch.Tensor, reward: torch.Tensor,
                        discount: torch.Tensor, bootstrap: torch.Tensor) -> torch.Tensor:
    """Project the distribution of ``reward + discount·bootstrap·Z`` onto ``support``.

    probs [..., K] (rows sum to 1), support [K] increasing and evenly spaced,
    reward / discount / bootstrap [...] or [..., 1] (bootstrap: 1 = not terminated).
    Returns [..., K] probabilities: atom j of the shifted distribution, clamped to
    [v_min, v_max], splits its mass between the two nearest atoms in proportion to
    proximity, i.e. m_i = sum_j p_j · max(0, 1 − |Tz_j − z_i| / Δz). Mass is conserved.
    """
    k = support.shape[-1]
    if probs.shape[-1] != k:
        raise ValueError(f"probs has {probs.shape[-1]} atoms but the support has {k}")
    lead = probs.shape[:-1]

    def col(x, name: str) -> torch.Tensor:
        x = torch.as_tensor(x, dtype=probs.dtype, device=probs.device)
        if x.ndim == 0 or x.shape == lead + (1,):
            return x
        if x.shape == lead:
            return x.unsqueeze(-1)
        raise ValueError(f"{name} must have shape {list(lead)} or {list(lead) + [1]}, "
                         f"got {list(x.shape)}")

    v_min, v_max = support[0], support[-1]
    delta = (v_max - v_min) / (k - 1)
    scale = col(discount, "discount") * col(bootstrap, "bootstrap")
    tz = col(reward, "reward") + scale * support  # [..., K] shifted atoms
    b = ((tz - v_min) / delta).clamp(0, k - 1)  # fractional atom index
    low = b.floor()
    up_w = b - low  # weight of the upper neighbour; 0 when b sits on an atom
    low_i = low.long()
    up_i = (low_i + 1).clamp(max=k - 1)  # when b = k-1, up_w = 0, the index is irrelevant
    out = torch.zeros_like(probs)
    out.scatter_add_(-1, low_i, probs * (1 - up_w))
    out.scatter_add_(-1, up_i, probs * up_w)
    return out
