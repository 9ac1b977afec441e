"""`D4PGLearner`: one gradient step of D4PG = loss, two Adam steps, soft target update;
``step`` adds the replay around it (sample → device → update → priorities)."""

from __future__ import annotations

import math
import warnings
from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule

from runway_rl.d4pg.fused_adam_step import FusedAdamStep
from runway_rl.d4pg.loss import D4PGLoss
from runway_rl.d4pg.replay import set_beta
from runway_rl.d4pg.soft_update import ForeachSoftUpdate

LR_SCHEDULES = ("constant", "linear", "cosine")


class D4PGLearner:
    """Holds ``D4PGLoss``, Adam for actor and critic, and a ``SoftUpdate(eps=1 − target_eps)``
    (``ForeachSoftUpdate``, the same update in one fused call).

    The actor / critic modules passed in keep sharing their weights with the loss, so a
    policy built on ``actor`` (e.g. inside a collector) always acts with the latest weights.

    Args (beyond the paper's learning rates and soft-update factor):
        lr_schedule: "constant", or "linear" / "cosine" decay of both learning rates to
            ``lr_final`` × their initial value over ``lr_decay_updates`` updates.
        bc_weight, bc_weight_final, bc_anneal_updates: weight of the behaviour-cloning
            term on demonstrations, annealed linearly from the first to the second value.
        compile: ``torch.compile`` the loss arithmetic (forward and backward); the first
            updates pay the compilation (tens of seconds on CPU, cached afterwards).
        actor_warmup: the first updates step the critic only (the actor keeps its
            weights, e.g. pre-trained ones, while the critic learns their value).
        loss_kwargs: passed to ``D4PGLoss`` (target_noise, target_noise_clip, q_filter).
    """

    def __init__(self, actor: TensorDictModule, critic: TensorDictModule, *, v_min: float,
                 v_max: float, n_atoms: int = 51, lr_actor: float = 1e-4,
                 lr_critic: float = 1e-4, target_eps: float = 0.001, device="cpu",
                 lr_schedule: str = "constant", lr_final: float = 0.1,
                 lr_decay_updates: int = 100_000, bc_weight: float = 0.0,
                 bc_weight_final: float | None = None, bc_anneal_updates: int = 0,
                 compile: bool = False, actor_warmup: int = 0, **loss_kwargs):
        for name, v in (("lr_actor", lr_actor), ("lr_critic", lr_critic)):
            if not v > 0:
                raise ValueError(f"{name} must be > 0 (got {v!r})")
        if not 0.0 < target_eps <= 1.0:
            raise ValueError(f"target_eps must lie in (0, 1] (got {target_eps!r})")
        if lr_schedule not in LR_SCHEDULES:
            raise ValueError(f"lr_schedule must be one of {LR_SCHEDULES} (got {lr_schedule!r})")
        if not 0.0 < lr_final <= 1.0 or lr_decay_updates < 1:
            raise ValueError(f"lr_final must lie in (0, 1] and lr_decay_updates be >= 1 "
                             f"(got {lr_final!r}, {lr_decay_updates!r})")
        if not bc_weight >= 0 or bc_anneal_updates < 0:
            raise ValueError(f"bc_weight and bc_anneal_updates must be >= 0 (got "
                             f"{bc_weight!r}, {bc_anneal_updates!r})")
        self.device = torch.device(device)
        self.loss = D4PGLoss(actor.to(self.device), critic.to(self.device), v_min=v_min,
                             v_max=v_max, n_atoms=n_atoms, **loss_kwargs)
        self.target_updater = ForeachSoftUpdate(self.loss, eps=1.0 - target_eps)
        # fused Adam: one kernel for all parameters (the default on CPU is a Python loop)
        self.actor_optim = torch.optim.Adam(_trainable(self.loss.actor_network_params),
                                            lr=lr_actor, fused=True)
        self.critic_optim = torch.optim.Adam(_trainable(self.loss.critic_network_params),
                                             lr=lr_critic, fused=True)
        self.schedulers = [_scheduler(o, lr_schedule, lr_final, lr_decay_updates)
                           for o in (self.actor_optim, self.critic_optim)]
        # the same fused kernels without Adam.step's per-call Python (fused_adam_step.py)
        self._actor_step = FusedAdamStep(self.actor_optim)
        self._critic_step = FusedAdamStep(self.critic_optim)
        self.bc = (float(bc_weight), float(bc_weight if bc_weight_final is None
                                           else bc_weight_final), int(bc_anneal_updates))
        if compile:
            # bind the target networks first: their first binding deep-copies modules,
            # which dynamo cannot trace, and the graph broke into 11 pieces there for good
            self.loss.target_nets()
        self.losses = torch.compile(self.loss.losses) if compile else self.loss.losses
        self.actor_warmup = int(actor_warmup)
        self.n_updates = 0

    @property
    def bc_weight(self) -> float:
        """Behaviour-cloning weight at the current update (linear anneal)."""
        start, end, n = self.bc
        frac = 1.0 if n == 0 else min(self.n_updates / n, 1.0)
        return start + (end - start) * frac

    def update(self, sample: TensorDictBase) -> dict[str, torch.Tensor]:
        """One step on a replay sample [N]; leaves "td_error" [N] in ``sample``.

        Returns detached scalar tensors (no host sync): loss_actor, loss_critic, q_mean,
        target_mean (and loss_bc, bc_accepted with demonstrations in the sample).
        """
        moved = sample if sample.device == self.device else sample.to(self.device)
        inputs = self.loss.tensors(moved)
        out = self.losses(**inputs, bc_weight=self.bc_weight if inputs["demo"] is not None
                          else 0.0)
        self._actor_step.zero_grad()
        self._critic_step.zero_grad()
        # both backward passes before either step: the actor loss reads the critic weights
        (out["loss_actor"] + out["loss_critic"]).backward()
        self._critic_step.step()
        if self.n_updates >= self.actor_warmup:
            self._actor_step.step()
        for s in self.schedulers:
            if s is not None:
                s.step()
        self.target_updater.step()
        self.n_updates += 1
        td_error = out.pop("td_error")
        sample.set(self.loss.tensor_keys.priority,
                   td_error if moved is sample else td_error.to(_home(sample)))
        return {k: v.detach() for k, v in out.items()}

    def step(self, replay, demos=None, demo_share: float = 0.0,
             beta: float | None = None) -> dict[str, torch.Tensor]:
        """Sample → device → update → priorities, for one update.

        replay: the main buffer (TorchRL); demos: an optional buffer of demonstrations
        that supplies round(demo_share × batch) of the batch (marked "demo"), the rest
        coming from ``replay``; beta: importance exponent of a prioritised main buffer.
        Priorities are written back to the main buffer only.
        """
        if beta is not None:
            set_beta(replay, beta)
        n_demo = 0 if demos is None else round(demo_share * replay.batch_size)
        if n_demo <= 0:
            sample = replay.sample()
            metrics = self.update(sample)
            if "priority_weight" in sample:
                replay.update_tensordict_priority(sample)
            return metrics
        n_main = replay.batch_size - n_demo
        with warnings.catch_warnings():
            # both buffers are sampled below their constructor's batch size on purpose
            warnings.filterwarnings("ignore", message="Got conflicting batch_sizes")
            from_demos = demos.sample(n_demo).exclude("index", "priority_weight")
            main = replay.sample(n_main) if n_main else None
        from_demos.set("demo", torch.ones(n_demo, dtype=torch.bool))
        if main is None:
            return self.update(from_demos)
        weights = main.get("priority_weight", None)
        keep = from_demos.keys(True, True)
        main_part = main.select(*keep, strict=False)
        main_part.set("demo", torch.zeros(n_main, dtype=torch.bool))
        batch = torch.cat([main_part, from_demos.select(*main_part.keys(True, True))])
        if weights is not None:  # demonstrations weigh as the mean main item
            batch.set("priority_weight", torch.cat([weights, weights.mean().expand(n_demo)]))
        metrics = self.update(batch)
        if weights is not None:
            main.set("td_error", batch.get("td_error")[:n_main])
            replay.update_tensordict_priority(main)
        return metrics

    def state_dict(self) -> dict[str, Any]:
        """Networks, target networks, optimisers, schedules and the update count."""
        return {"loss": self.loss.state_dict(), "actor_optim": self.actor_optim.state_dict(),
                "critic_optim": self.critic_optim.state_dict(),
                "target_updater": self.target_updater.state_dict(),
                "schedulers": [None if s is None else s.state_dict() for s in self.schedulers],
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
        for s, saved in zip(self.schedulers, state.get("schedulers") or []):
            if s is not None and saved is not None:
                s.load_state_dict(saved)
        self.n_updates = int(state["n_updates"])


def _scheduler(optim: torch.optim.Optimizer, kind: str, final: float, n: int):
    """torch's LinearLR / CosineAnnealingLR to ``final`` × lr over ``n`` updates."""
    if kind == "constant":
        return None
    if kind == "linear":
        return torch.optim.lr_scheduler.LinearLR(optim, start_factor=1.0, end_factor=final,
                                                 total_iters=n)
    lr = optim.param_groups[0]["lr"]
    return _ClampedCosine(optim, T_max=n, eta_min=final * lr)


class _ClampedCosine(torch.optim.lr_scheduler.CosineAnnealingLR):
    """Cosine decay that stays at its floor after ``T_max`` (torch's climbs back up)."""

    def get_lr(self):
        if self.last_epoch >= self.T_max:
            return [self.eta_min for _ in self.base_lrs]
        return [self.eta_min + (b - self.eta_min) * (1 + math.cos(math.pi * self.last_epoch
                                                                  / self.T_max)) / 2
                for b in self.base_lrs]


def _home(sample: TensorDictBase) -> torch.device:
    return sample.device or next(iter(sample.values(True, True))).device


def _trainable(params) -> list[torch.Tensor]:
    """The parameters (not buffers such as TanhModule's bounds) of a TensorDictParams."""
    return [p for p in params.values(True, True) if p.requires_grad]
