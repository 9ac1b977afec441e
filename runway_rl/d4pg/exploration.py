"""Gaussian exploration with per-episode decay (paper Appendix A).

action = clip(mu(s) + N(0, sigma²)), sigma = sigma_scale·(a_max − a_min)·decay^episode
per action axis (m/s²). Built on TorchRL's ``AdditiveGaussianModule`` (which projects
onto the spec's bounds); under ``set_exploration_type(ExplorationType.DETERMINISTIC)``
the noise module is a no-op, so the same policy object serves evaluation.
"""

from __future__ import annotations

import torch
from tensordict.nn import TensorDictModule, TensorDictSequential
from torchrl.data import Bounded
from torchrl.modules import AdditiveGaussianModule

from runway_rl.d4pg.networks import ACTION_KEY


class GaussianExploration(TensorDictSequential):
    """``actor`` followed by clipped additive Gaussian noise on ("agents", "action").

    ``action_spec``: the unbatched per-agent Bounded spec, shape (A,). Call
    ``set_episode(n)`` whenever the episode count changes (sigma is a buffer, updated in
    place, so policies shared with collector workers see the new value).
    """

    def __init__(self, actor: TensorDictModule, action_spec: Bounded, sigma_scale: float = 1 / 3,
                 decay: float = 0.99998, action_key=ACTION_KEY):
        if not isinstance(action_spec, Bounded) or action_spec.ndim != 1:
            raise ValueError("action_spec must be an unbatched Bounded spec of shape (A,) "
                             "(use env.agent_action_spec)")
        if not sigma_scale >= 0:
            raise ValueError(f"sigma_scale must be >= 0 (got {sigma_scale!r})")
        if not 0.0 < decay <= 1.0:
            raise ValueError(f"decay must lie in (0, 1] (got {decay!r})")
        noise = AdditiveGaussianModule(spec=action_spec, sigma_init=float(sigma_scale),
                                       sigma_end=float(sigma_scale), action_key=action_key,
                                       device=action_spec.device)
        # per-axis width (a_max − a_min) as the noise std; "sigma" carries scale·decay^n
        width = (action_spec.space.high - action_spec.space.low).to(torch.float32)
        noise.register_buffer("std", width.clone())
        super().__init__(actor, noise)
        self.sigma_scale, self.decay = float(sigma_scale), float(decay)
        self.episode = 0.0

    @property
    def noise(self) -> AdditiveGaussianModule:
        return self.module[-1]

    @property
    def sigma_per_axis(self) -> torch.Tensor:
        """Current noise std per action axis [A] (m/s²)."""
        return self.noise.sigma * self.noise.std

    @property
    def sigma(self) -> float:
        """Current noise std (m/s²), the largest over the action axes (for logging)."""
        return float(self.sigma_per_axis.max())

    def set_episode(self, n_episodes: float) -> None:
        """sigma <- sigma_scale·(a_max − a_min)·decay^n_episodes (n may be fractional,
        e.g. episodes completed per world)."""
        n = float(n_episodes)
        if not n >= 0:
            raise ValueError(f"n_episodes must be >= 0 (got {n_episodes!r})")
        self.episode = n
        self.noise.sigma.fill_(self.sigma_scale * self.decay ** n)
