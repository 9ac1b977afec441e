"""`D4PGLoss`: distributional deterministic policy gradient (Barth-Maron et al. 2018),
with optional behaviour cloning toward demonstrations (Nair et al. 2018).

A ``torchrl.objectives.LossModule`` (TorchRL ships no D4PG). It reads flat n-step
transitions of batch [N] (see ``transitions.py``):

    ("agents", "observation") [N, O], ("agents", "action") [N, A]
    ("next", "agents", "observation") [N, O]   observation k <= n steps later
    ("next", "agents", "reward") [N, 1]        sum_{i<k} gamma^i r_{t+i}
    ("next", "terminated") [N, 1] bool         terminated at the END of the window
    "gamma" [N, 1]                             gamma^k, k = steps actually taken
    "priority_weight" [N] (optional)           importance weights from prioritised replay
    "demo" [N] bool (optional)                 the transition is a demonstration's

and returns "loss_critic" (cross-entropy of the online critic's return distribution
against the categorical projection of r + gamma^k·(1 − terminated)·Z_target(s', mu_target(s')))
and "loss_actor" (−mean critic value of mu(s), critic weights frozen, plus
``bc_weight`` × the Q-filtered behaviour-cloning term on demonstrations). It writes
the per-sample cross-entropy [N] to "td_error" for priority updates. Target copies of
both networks come from ``convert_to_functional``; update them with ``SoftUpdate``.

The arithmetic lives in ``losses`` on plain tensors (what the learner calls, and what
``torch.compile`` compiles): the critic's state features are computed once and shared
by its two passes on the same states (replayed action; policy action with the critic's
weights frozen), and the target networks are module copies bound once to the target
parameters instead of swapping parameters in and out on every call.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule

from runway_rl.d4pg.networks import (
    ACTION_KEY,
    LOGITS_KEY,
    ActionJoinCritic,
    policy_parts,
    squash,
)
from runway_rl.d4pg.projection import project_categorical


class D4PGLoss(LossModule):
    """D4PG critic + actor losses on a fixed categorical support.

    Args:
        actor: deterministic policy built by ``make_actor`` (MLP + tanh to the bounds).
        critic: ``make_critic``'s module (an ``ActionJoinCritic`` writing the logits).
        v_min, v_max: support bounds (returns, in reward units; e.g. [−margin, n_tiles]).
        n_atoms: number of atoms (>= 2), evenly spaced on [v_min, v_max].
        reduction: "mean" (default: importance-weighted mean, sum(w·l)/sum(w), TorchRL's
            convention), "sum" or "none".
        use_prioritized_weights: "auto" (use "priority_weight" when present), True, False.
            Weights apply to the critic loss only, as in Barth-Maron et al. (Alg. 1).
        target_noise: TD3-style target smoothing: std of the Gaussian noise added to the
            target actor's action, as a fraction of the half-range (a_max); 0 = off.
        target_noise_clip: the noise is clipped to ± this fraction of the half-range.
        q_filter: behaviour cloning only where the critic values the demonstrated action
            above the policy's (Nair et al. 2018); False: on every demonstration.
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
        demo: NestedKey = "demo"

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
                 use_prioritized_weights: str | bool = "auto", target_noise: float = 0.0,
                 target_noise_clip: float = 0.5, q_filter: bool = True):
        for name, v in (("v_min", v_min), ("v_max", v_max)):
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{name} must be a finite number (got {v!r})")
        if not v_min < v_max:
            raise ValueError(f"v_min must be < v_max (got v_min={v_min}, v_max={v_max})")
        if not isinstance(n_atoms, int) or n_atoms < 2:
            raise ValueError(f"n_atoms must be an integer >= 2 (got {n_atoms!r})")
        if reduction not in ("mean", "sum", "none"):
            raise ValueError(f"reduction must be 'mean', 'sum' or 'none' (got {reduction!r})")
        if not target_noise >= 0 or not target_noise_clip >= 0:
            raise ValueError(f"target_noise and target_noise_clip must be >= 0 (got "
                             f"{target_noise!r}, {target_noise_clip!r})")
        if not isinstance(getattr(critic, "module", None), ActionJoinCritic):
            raise TypeError("critic must be built by make_critic (an ActionJoinCritic "
                             f"body), got {type(critic).__name__}")
        policy_parts(actor)  # checks the actor's structure (make_actor's) early
        super().__init__()
        self.reduction = reduction
        self.use_prioritized_weights = use_prioritized_weights
        self.target_noise, self.target_noise_clip = float(target_noise), float(target_noise_clip)
        self.q_filter = bool(q_filter)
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

    # ------------------------------------------------------------- networks
    @property
    def critic_body(self) -> ActionJoinCritic:
        return self.critic_network.module

    def target_nets(self) -> tuple[torch.nn.Module, torch.Tensor, torch.Tensor, ActionJoinCritic]:
        """(target actor MLP, action low [A], high [A], target critic body): copies of the
        online modules whose weights ARE the target parameters (bound once, shared
        storage, so SoftUpdate's in-place update reaches them). Cached; ``_apply``
        (``.to``, ``.double``…) drops every ``_cache*`` attribute and they are rebound."""
        nets = self.__dict__.get("_cache_target_nets")
        if nets is None:
            actor = copy.deepcopy(self.actor_network)
            self.target_actor_network_params.to_module(actor)
            critic = copy.deepcopy(self.critic_network)
            self.target_critic_network_params.to_module(critic)
            nets = self.__dict__["_cache_target_nets"] = (*policy_parts(actor), critic.module)
        return nets

    def act(self, obs: torch.Tensor, target: bool = False) -> torch.Tensor:
        """Action [N, A] of the online (or target) actor for observations [N, O]."""
        mlp, low, high = self.target_nets()[:3] if target else policy_parts(self.actor_network)
        return squash(mlp(obs), low, high)

    def load_state_dict(self, *args, **kwargs):
        self.__dict__.pop("_cache_target_nets", None)
        return super().load_state_dict(*args, **kwargs)

    def mean_value(self, logits: torch.Tensor) -> torch.Tensor:
        """Expected return [...] of logits [..., n_atoms] on the support."""
        return torch.softmax(logits, dim=-1) @ self.support

    def _check_atoms(self, logits: torch.Tensor) -> torch.Tensor:
        if logits.shape[-1] != self.n_atoms:
            raise ValueError(f"critic outputs {logits.shape[-1]} atoms, the loss expects "
                             f"n_atoms={self.n_atoms}")
        return logits

    # ------------------------------------------------------------ the math
    def target_probs(self, next_obs: torch.Tensor, reward: torch.Tensor,
                     discount: torch.Tensor, bootstrap: torch.Tensor) -> torch.Tensor:
        """Projected n-step target [N, n_atoms] (no grad). reward, discount, bootstrap
        [N, 1] (bootstrap: 1 − terminated)."""
        with torch.no_grad():
            mlp, low, high, critic = self.target_nets()
            na = squash(mlp(next_obs), low, high)
            if self.target_noise > 0:
                half = (high - low) / 2
                eps = (torch.randn_like(na) * self.target_noise).clamp(
                    -self.target_noise_clip, self.target_noise_clip)
                na = torch.maximum(torch.minimum(na + eps * half, high), low)
            probs = torch.softmax(self._check_atoms(critic(next_obs, na)), -1)
            return project_categorical(probs, self.support, reward, discount, bootstrap)

    def losses(self, obs: torch.Tensor, action: torch.Tensor, reward: torch.Tensor,
               discount: torch.Tensor, bootstrap: torch.Tensor, next_obs: torch.Tensor,
               weight: torch.Tensor | None = None, demo: torch.Tensor | None = None,
               bc_weight: torch.Tensor | float = 0.0) -> dict[str, torch.Tensor]:
        """Both losses from tensors: obs / next_obs [N, O], action [N, A], reward /
        discount / bootstrap [N, 1], weight [N] importance weights or None, demo [N]
        bool (demonstrations) or None, bc_weight a scalar.

        Returns loss_critic, loss_actor (DPG + bc_weight·BC; reduced unless
        reduction="none"), td_error [N] (per-sample cross-entropy, detached), q_mean,
        target_mean, and with demonstrations loss_bc (Q-filtered squared error to the
        demonstrated action / half-range², mean over demonstrations) and bc_accepted
        (fraction of demonstrations the Q-filter keeps).
        """
        target = self.target_probs(next_obs, reward, discount, bootstrap)
        body = self.critic_body
        feat = body.features(obs)
        logits = self._check_atoms(body.join(feat, action))
        ce = -(target * torch.log_softmax(logits, dim=-1)).sum(-1)  # [N]
        pi = self.act(obs)
        q_pi = self.mean_value(body.join(feat.detach(), pi, frozen=True))  # grad -> mu only
        out = {"loss_critic": self._reduce(ce, weight), "td_error": ce.detach()}
        loss_actor = self._reduce(-q_pi, None)
        with torch.no_grad():
            q_data = self.mean_value(logits)
            out["q_mean"] = q_data.mean()
            out["target_mean"] = (target @ self.support).mean()
        if demo is not None:
            _, low, high = policy_parts(self.actor_network)
            half = (high - low) / 2
            d = demo.to(pi.dtype)
            keep = d * (q_data > q_pi.detach()).to(pi.dtype) if self.q_filter else d
            sq = (((pi - action) / half) ** 2).sum(-1)  # [N], 0..4·A
            n_demo = d.sum().clamp_min(1.0)
            loss_bc = (keep * sq).sum() / n_demo
            loss_actor = loss_actor + bc_weight * (
                keep * sq if self.reduction == "none" else loss_bc)
            out["loss_bc"] = loss_bc.detach()
            out["bc_accepted"] = (keep.sum() / n_demo).detach()
        out["loss_actor"] = loss_actor
        return out

    def _reduce(self, x: torch.Tensor, weight: torch.Tensor | None) -> torch.Tensor:
        if self.reduction == "none":
            return x
        if weight is None:
            return x.mean() if self.reduction == "mean" else x.sum()
        if self.reduction == "sum":
            return (x * weight).sum()
        return (x * weight).sum() / weight.sum()

    # ------------------------------------------------- TensorDict interface
    def _column(self, td: TensorDictBase, key: NestedKey, dtype: torch.dtype) -> torch.Tensor:
        x = td.get(key, None)
        if x is None:
            raise ValueError(f"D4PGLoss: the sample has no {key!r} entry (see transitions.py)")
        x = x.to(dtype)
        return x if x.shape == td.batch_size + (1,) else x.reshape(td.batch_size + (1,))

    def tensors(self, td: TensorDictBase) -> dict[str, torch.Tensor | None]:
        """The keyword arguments of ``losses`` read from a sample [N]."""
        k = self.tensor_keys
        obs_key, = self.actor_network.in_keys
        obs = td.get(obs_key, None)
        if obs is None:
            raise ValueError(f"D4PGLoss: the sample has no {obs_key!r} entry")
        dt = obs.dtype
        nxt = td.get(("next", *_tup(obs_key)), None)
        if nxt is None:
            raise ValueError(f"D4PGLoss: the sample has no {('next', *_tup(obs_key))!r} entry")
        use_w = self.use_prioritized_weights
        weight = td.get(k.priority_weight, None) if use_w in ("auto", True) else None
        if use_w is True and weight is None:
            raise ValueError(f"D4PGLoss: use_prioritized_weights=True but the sample has no "
                             f"{k.priority_weight!r} entry")
        action = td.get(k.action, None)
        if action is None:
            raise ValueError(f"D4PGLoss: the sample has no {k.action!r} entry")
        return {"obs": obs, "action": action.to(dt),
                "reward": self._column(td, ("next", *_tup(k.reward)), dt),
                "discount": self._column(td, k.discount, dt),
                "bootstrap": 1.0 - self._column(td, ("next", *_tup(k.terminated)), dt),
                "next_obs": nxt,
                "weight": None if weight is None else weight.to(dt).reshape(td.batch_size),
                "demo": td.get(k.demo, None)}

    def target_distribution(self, tensordict: TensorDictBase) -> torch.Tensor:
        """Projected n-step target [N, n_atoms] of a sample (no grad)."""
        t = self.tensors(tensordict)
        return self.target_probs(t["next_obs"], t["reward"], t["discount"], t["bootstrap"])

    def loss_actor(self, tensordict: TensorDictBase) -> torch.Tensor:
        """−mean Z(s, mu(s)) with the critic's weights frozen (gradient reaches mu only)."""
        t = self.tensors(tensordict)
        with torch.no_grad():
            feat = self.critic_body.features(t["obs"])
        q = self.mean_value(self.critic_body.join(feat, self.act(t["obs"]), frozen=True))
        return self._reduce(-q, None)

    def forward(self, tensordict: TensorDictBase, bc_weight: float = 0.0) -> TensorDict:
        """Both losses (scalars unless reduction="none") and diagnostics; writes the
        per-sample cross-entropy to "td_error"."""
        out = self.losses(**self.tensors(tensordict), bc_weight=bc_weight)
        tensordict.set(self.tensor_keys.priority, out.pop("td_error"))
        return TensorDict(out, batch_size=[])


def _tup(key: NestedKey) -> tuple:
    return (key,) if isinstance(key, str) else tuple(key)
