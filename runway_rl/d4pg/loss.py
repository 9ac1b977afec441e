"""`D4PGLoss`: distributional deterministic policy gradient (Barth-Maron et al. 2018).

A ``torchrl.objectives.LossModule`` (TorchRL ships no D4PG). It reads flat n-step
transitions of batch [N] (see ``transitions.py``):

    ("agents", "observation") [N, O], ("agents", "action") [N, A]
    ("next", "agents", "observation") [N, O]   observation k <= n steps later
    ("next", "agents", "reward") [N, 1]        sum_{i<k} gamma^i r_{t+i}
    ("next", "terminated") [N, 1] bool         terminated at the END of the window
    "gamma" [N, 1]                             gamma^k, k = steps actually taken
    "priority_weight" [N] (optional)           importance weights from prioritised replay

and returns "loss_critic" (cross-entropy of the online critic's return distribution
against the categorical projection of r + gamma^k·(1 − terminated)·Z_target(s', mu_target(s')))
and "loss_actor" (−mean critic value of mu(s), critic weights frozen). It writes the
per-sample cross-entropy [N] to "td_error" for priority updates. Target copies of both
networks come from ``convert_to_functional``; update them with ``SoftUpdate``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule

from runway_rl.d4pg.networks import ACTION_KEY, LOGITS_KEY
from runway_rl.d4pg.projection import project_categorical


class D4PGLoss(LossModule):
    """D4PG critic + actor losses on a fixed categorical support.

    Args:
        actor: deterministic policy module (reads the observation, writes the action key).
        critic: module reading observation and action, writing ``n_atoms`` logits.
        v_min, v_max: support bounds (returns, in reward units; e.g. [−margin, n_tiles]).
        n_atoms: number of atoms (>= 2), evenly spaced on [v_min, v_max].
        reduction: "mean" (default: importance-weighted mean, sum(w·l)/sum(w), TorchRL's
            convention), "sum" or "none".
        use_prioritized_weights: "auto" (use "priority_weight" when present), True, False.
            Weights apply to the critic loss only, as in Barth-Maron et al. (Alg. 1).
    """

    @dataclass
    class _AcceptedKeys:
        """Configurable keys (``loss.set_keys(...)``); reward/terminated live under "next"."""

        action: NestedKey = ACTION_KEY
        logits: NestedKey = LOGITS_KEY
        reward: NestedKey = ("agents", "reward")
        terminated: NestedKey = "terminated"
        discount: NestedKey = "gamma"
        priority: NestedKey = "td_error"
        priority_weight: NestedKey = "priority_weight"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys
    out_keys = ["loss_actor", "loss_critic", "q_mean", "target_mean"]  # noqa: RUF012 (TorchRL API)

    actor_network: TensorDictModule
    actor_network_params: TensorDictParams
    target_actor_network_params: TensorDictParams
    critic_network: TensorDictModule
    critic_network_params: TensorDictParams
    target_critic_network_params: TensorDictParams

    def __init__(self, actor: TensorDictModule, critic: TensorDictModule, v_min: float,
                 v_max: float, n_atoms: int = 51, *, reduction: str = "mean",
                 use_prioritized_weights: str | bool = "auto"):
        for name, v in (("v_min", v_min), ("v_max", v_max)):
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{name} must be a finite number (got {v!r})")
        if not v_min < v_max:
            raise ValueError(f"v_min must be < v_max (got v_min={v_min}, v_max={v_max})")
        if not isinstance(n_atoms, int) or n_atoms < 2:
            raise ValueError(f"n_atoms must be an integer >= 2 (got {n_atoms!r})")
        if reduction not in ("mean", "sum", "none"):
            raise ValueError(f"reduction must be 'mean', 'sum' or 'none' (got {reduction!r})")
        super().__init__()
        self.reduction = reduction
        self.use_prioritized_weights = use_prioritized_weights
        self.convert_to_functional(actor, "actor_network", create_target_params=True)
        self.convert_to_functional(critic, "critic_network", create_target_params=True)
        device = next(iter(self.critic_network_params.values(True, True))).device
        self.register_buffer("support", torch.linspace(float(v_min), float(v_max), n_atoms,
                                                       device=device))
        self.v_min, self.v_max, self.n_atoms = float(v_min), float(v_max), n_atoms

    @property
    def in_keys(self) -> list:
        """Every entry the loss reads from a sample."""
        k = self.tensor_keys
        obs = list(self.actor_network.in_keys)
        keys = {*obs, *self.critic_network.in_keys, *[("next", *_tup(x)) for x in obs],
                ("next", *_tup(k.reward)), ("next", *_tup(k.terminated)), k.discount}
        return sorted(keys, key=str)

    # ----------------------------------------------------------------- helpers
    def _run(self, name: str, td: TensorDictBase, params: TensorDictBase) -> TensorDictBase:
        """Run network ``name`` on ``td`` with ``params``. The online parameters are the
        module's own tensors (``convert_to_functional`` shares them), so that call skips
        the ~0.2 ms ``to_module`` swap; target / detached parameters are swapped in."""
        module = getattr(self, name)
        if params is getattr(self, name + "_params") and self._shares_params(name):
            return module(td)
        with params.to_module(module, preserve_module_state=False):
            return module(td)

    def _shares_params(self, name: str) -> bool:
        """Whether module ``name`` holds exactly its online parameters (the same
        Parameter objects, buffers on the same storage). Cached; ``LossModule._apply``
        (``.to``, ``.float``...) drops every ``_cache*`` attribute."""
        cache = self.__dict__.setdefault("_cache_shares", {})
        if name not in cache:
            params = getattr(self, name + "_params")
            own = TensorDict.from_module(getattr(self, name))
            keys = set(params.keys(True, True))
            same = keys == set(own.keys(True, True))
            for k in keys if same else ():
                p, o = params.get(k), own.get(k)
                same &= (p is o) if isinstance(o, torch.nn.Parameter) else (
                    p.data_ptr() == o.data_ptr() and p.shape == o.shape)
            cache[name] = bool(same)
        return cache[name]

    def _critic_logits(self, td: TensorDictBase, params: TensorDictBase) -> torch.Tensor:
        logits = self._run("critic_network", td, params).get(self.tensor_keys.logits)
        if logits.shape[-1] != self.n_atoms:
            raise ValueError(f"critic outputs {logits.shape[-1]} atoms, the loss expects "
                             f"n_atoms={self.n_atoms}")
        return logits

    def _act(self, td: TensorDictBase, params: TensorDictBase) -> TensorDictBase:
        return self._run("actor_network", td, params)

    def _column(self, td: TensorDictBase, key: NestedKey, dtype: torch.dtype) -> torch.Tensor:
        x = td.get(key, None)
        if x is None:
            raise ValueError(f"D4PGLoss: the sample has no {key!r} entry (see transitions.py)")
        x = x.to(dtype)
        return x if x.shape == td.batch_size + (1,) else x.reshape(td.batch_size + (1,))

    @property
    def _detached_critic_params(self) -> TensorDictBase:
        """Detached view of the critic's weights, cached (``LossModule._erase_cache``
        drops every ``_cache*`` attribute when the module is moved)."""
        cached = self.__dict__.get("_cache_detached_critic")
        if cached is None:
            cached = self.__dict__["_cache_detached_critic"] = self.critic_network_params.detach()
        return cached

    def mean_value(self, logits: torch.Tensor) -> torch.Tensor:
        """Expected return [...] of logits [..., n_atoms] on the support."""
        return torch.softmax(logits, dim=-1) @ self.support

    # ------------------------------------------------------------------ losses
    def target_distribution(self, tensordict: TensorDictBase) -> torch.Tensor:
        """Projected n-step target [N, n_atoms] from the target actor and critic (no grad)."""
        with torch.no_grad():
            nxt = tensordict.get("next").select(*self.actor_network.in_keys, strict=True)
            nxt = self._act(nxt, self.target_actor_network_params)
            probs = torch.softmax(self._critic_logits(nxt, self.target_critic_network_params), -1)
            dt = probs.dtype
            reward = self._column(tensordict, ("next", *_tup(self.tensor_keys.reward)), dt)
            discount = self._column(tensordict, self.tensor_keys.discount, dt)
            terminated = self._column(tensordict, ("next", *_tup(self.tensor_keys.terminated)),
                                      dt)
            return project_categorical(probs, self.support, reward, discount, 1.0 - terminated)

    def loss_critic(self, tensordict: TensorDictBase
                    ) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor]]:
        """(reduced cross-entropy, (online logits [N, K] detached, target [N, K])).

        Writes the per-sample cross-entropy [N] to "td_error" (the priority)."""
        target = self.target_distribution(tensordict)
        td = tensordict.select(*self.critic_network.in_keys, strict=True)
        logits = self._critic_logits(td, self.critic_network_params)
        ce = -(target * torch.log_softmax(logits, dim=-1)).sum(-1)  # [N]
        tensordict.set(self.tensor_keys.priority, ce.detach())
        weights = self._maybe_get_priority_weight(tensordict)
        return self._reduce_loss(ce, weights=weights), (logits.detach(), target)

    def loss_actor(self, tensordict: TensorDictBase) -> torch.Tensor:
        """−mean Z(s, mu(s)) with the critic's weights detached (gradient reaches mu only)."""
        td = tensordict.select(*self.actor_network.in_keys, strict=True)
        td = self._act(td, self.actor_network_params)
        logits = self._critic_logits(td, self._detached_critic_params)
        return self._reduce_loss(-self.mean_value(logits))

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        """Both losses (scalars unless reduction="none") and two diagnostics (no grad)."""
        loss_critic, (logits, target) = self.loss_critic(tensordict)
        loss_actor = self.loss_actor(tensordict)
        with torch.no_grad():
            q_mean = self.mean_value(logits).mean()
            target_mean = (target @ self.support).mean()
        return TensorDict({"loss_actor": loss_actor, "loss_critic": loss_critic,
                           "q_mean": q_mean, "target_mean": target_mean}, batch_size=[])


def _tup(key: NestedKey) -> tuple:
    return (key,) if isinstance(key, str) else tuple(key)
