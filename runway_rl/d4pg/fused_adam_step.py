"""`FusedAdamStep`: one ``torch.optim.Adam(fused=True)`` step as its two kernels.

``Adam.step`` with ``fused=True`` runs one fused kernel for every parameter, but on the way
it re-collects the parameters, gradients and state of each group in Python and wraps the
call in hooks and profiler records: ~0.1 ms per call on a 2-core AMD EPYC VM for the D4PG
critic's 7 tensors, against ~0.1 ms for the kernel itself (two optimisers per update).
This calls the same two operations torch's ``_fused_adam`` calls — ``_foreach_add_`` on the
step counters, then ``torch._fused_adam_`` — on lists it keeps, so the parameters and
optimiser state come out bit-identical to ``optim.step()`` (tested, with the private op's
signature, in ``tests/test_torchrl_internals.py``). The optimiser object stays the owner of
the state: ``state_dict`` / ``load_state_dict`` and the learning-rate schedulers (which write
``param_groups[0]["lr"]``) work as before.

The stock ``optim.step()`` runs instead whenever the fast path does not apply: the first
step (it creates the state), several parameter groups, an option the fast path does not
forward (amsgrad, differentiable, capturable, decoupled weight decay), or a parameter
without a gradient. The lists are made again when ``load_state_dict`` has replaced the
optimiser's state and param group.
"""

from __future__ import annotations

import torch


class FusedAdamStep:
    """``step()`` does what ``optim.step()`` does, and ``zero_grad()`` what
    ``optim.zero_grad(set_to_none=True)`` does, for a ``torch.optim.Adam`` built with
    ``fused=True`` (checked)."""

    def __init__(self, optim: torch.optim.Adam):
        if not isinstance(optim, torch.optim.Adam) or not optim.defaults.get("fused"):
            raise ValueError("FusedAdamStep needs a torch.optim.Adam built with fused=True")
        self.optim = optim
        self._lists = None  # (params, exp_avgs, exp_avg_sqs, steps) once the state exists
        self._for = None  # the (state, param group) objects the lists were made from

    def _fast_lists(self):
        """The cached tensor lists; rebuilt when the optimiser's state or param group is a
        new object (``load_state_dict`` replaces both), None where the fast path does not
        apply."""
        o = self.optim
        if len(o.param_groups) != 1:
            return None
        g = o.param_groups[0]
        if self._lists is not None and self._for[0] is o.state and self._for[1] is g:
            return self._lists
        if (g.get("amsgrad") or g.get("differentiable") or g.get("capturable")
                or g.get("decoupled_weight_decay") or g.get("foreach") or not g.get("fused")):
            return None
        states = [o.state.get(p) for p in g["params"]]
        if any(not s or "step" not in s for s in states):
            return None  # the first step creates the state
        self._lists = (list(g["params"]), [s["exp_avg"] for s in states],
                       [s["exp_avg_sq"] for s in states], [s["step"] for s in states])
        self._for = (o.state, g)
        return self._lists

    def step(self) -> None:
        lists = self._fast_lists()
        if lists is None:
            self.optim.step()
            return
        params, exp_avgs, exp_avg_sqs, steps = lists
        grads = [p.grad for p in params]
        if any(gr is None for gr in grads):
            self.optim.step()
            return
        g = self.optim.param_groups[0]
        beta1, beta2 = g["betas"]
        lr = g["lr"]
        if isinstance(lr, torch.Tensor) or isinstance(beta1, torch.Tensor):
            self.optim.step()  # tensor hyperparameters: torch's own handling
            return
        torch._foreach_add_(steps, 1)
        torch._fused_adam_(params, grads, exp_avgs, exp_avg_sqs, [], steps, amsgrad=False,
                           lr=lr, beta1=beta1, beta2=beta2,
                           weight_decay=g["weight_decay"], eps=g["eps"],
                           maximize=g["maximize"], grad_scale=None, found_inf=None)

    def zero_grad(self) -> None:
        """``optim.zero_grad(set_to_none=True)``: every parameter's gradient to None."""
        for g in self.optim.param_groups:
            for p in g["params"]:
                p.grad = None
