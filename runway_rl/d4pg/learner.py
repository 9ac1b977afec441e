"""`D4PGLearner`: one gradient step of D4PG = loss, two Adam steps, soft target update."""

from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule

from runway_rl.d4pg.loss import D4PGLoss
from runway_rl.d4pg.soft_update import ForeachSoftUpdate


class D4PGLearner:
    """Holds ``D4PGLoss``, Adam for actor and critic, and a ``SoftUpdate(eps=1 − target_eps)``
    (``ForeachSoftUpdate``, the same update in one fused call).

    The actor / critic modules passed in keep sharing their weights with the loss, so a
    policy built on ``actor`` (e.g. inside a collector) always acts with the latest weights.
    """

    def __init__(self, actor: TensorDictModule, critic: TensorDictModule, *, v_min: float,
                 v_max: float, n_atoms: int = 51, lr_actor: float = 1e-4,
                 lr_critic: float = 1e-4, target_eps: float = 0.001, device="cpu"):
        for name, v in (("lr_actor", lr_actor), ("lr_critic", lr_critic)):
            if not v > 0:
                raise ValueError(f"{name} must be > 0 (got {v!r})")
        if not 0.0 < target_eps <= 1.0:
            raise ValueError(f"target_eps must lie in (0, 1] (got {target_eps!r})")
        self.device = torch.device(device)
        self.loss = D4PGLoss(actor.to(self.device), critic.to(self.device), v_min=v_min,
                             v_max=v_max, n_atoms=n_atoms)
        self.target_updater = ForeachSoftUpdate(self.loss, eps=1.0 - target_eps)
        # fused Adam: one kernel for all parameters (the default on CPU is a Python loop)
        self.actor_optim = torch.optim.Adam(_trainable(self.loss.actor_network_params),
                                            lr=lr_actor, fused=True)
        self.critic_optim = torch.optim.Adam(_trainable(self.loss.critic_network_params),
                                             lr=lr_critic, fused=True)
        self.n_updates = 0

    def update(self, sample: TensorDictBase) -> dict[str, torch.Tensor]:
        """One step on a replay sample [N]; leaves "td_error" [N] in ``sample``.

        Returns detached scalar tensors (no host sync): loss_actor, loss_critic, q_mean,
        target_mean.
        """
        moved = sample if sample.device == self.device else sample.to(self.device)
        out = self.loss(moved)
        self.actor_optim.zero_grad(set_to_none=True)
        self.critic_optim.zero_grad(set_to_none=True)
        # both backward passes before either step: the actor loss reads the critic weights
        (out["loss_actor"] + out["loss_critic"]).backward()
        self.critic_optim.step()
        self.actor_optim.step()
        self.target_updater.step()
        self.n_updates += 1
        if moved is not sample:  # hand the priorities back on the sample's own device
            key = self.loss.tensor_keys.priority
            home = sample.device or next(iter(sample.values(True, True))).device
            sample.set(key, moved.get(key).to(home))
        return {k: v.detach() for k, v in out.items()}

    def state_dict(self) -> dict[str, Any]:
        """Networks, target networks, optimisers and the update count."""
        return {"loss": self.loss.state_dict(), "actor_optim": self.actor_optim.state_dict(),
                "critic_optim": self.critic_optim.state_dict(),
                "target_updater": self.target_updater.state_dict(),
                "n_updates": self.n_updates}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        missing = {"loss", "actor_optim", "critic_optim", "n_updates"} - set(state)
        if missing:
            raise ValueError(f"learner state lacks {sorted(missing)}")
        self.loss.load_state_dict(state["loss"])
        self.actor_optim.load_state_dict(state["actor_optim"])
        self.critic_optim.load_state_dict(state["critic_optim"])
        if "target_updater" in state:
            self.target_updater.load_state_dict(state["target_updater"])
        self.n_updates = int(state["n_updates"])


def _trainable(params) -> list[torch.Tensor]:
    """The parameters (not buffers such as TanhModule's bounds) of a TensorDictParams."""
    return [p for p in params.values(True, True) if p.requires_grad]
