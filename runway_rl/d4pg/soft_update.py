"""`ForeachSoftUpdate`: TorchRL's ``SoftUpdate`` with one fused ``_foreach_lerp_`` per step.

theta_target <- eps·theta_target + (1 − eps)·theta (paper: 1 − eps = 0.001 every update).
Same constructor, state and semantics as ``torchrl.objectives.SoftUpdate`` (it is a
subclass); only ``step`` differs: the stock one builds ``.data`` TensorDicts for every
source/target pair on every call (~1 ms per update on this CPU for two small MLPs),
this one lerps cached flat lists of tensors in a single call. Build it after the loss
has been moved to its device (the lists are cached on the first step).
"""

from __future__ import annotations

import torch
from torchrl.objectives import SoftUpdate


class ForeachSoftUpdate(SoftUpdate):
    """Drop-in ``SoftUpdate`` whose ``step`` is one ``torch._foreach_lerp_``."""

    def _flat_pairs(self) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
        pairs = self.__dict__.get("_flat_pairs_val")
        if pairs is None:
            sources, targets = [], []
            for key, src in self._sources.items(True, True):
                key = (key,) if isinstance(key, str) else key
                tgt = self._targets.get(("target_" + key[0], *key[1:]))
                sources.append(src)
                targets.append(tgt)
            pairs = self.__dict__["_flat_pairs_val"] = (sources, targets)
        return pairs

    @torch.no_grad()
    def hard_update(self) -> None:
        """theta_target <- theta for every network (e.g. after pre-training the actor)."""
        sources, targets = self._flat_pairs()
        torch._foreach_copy_(targets, sources)

    @torch.no_grad()
    def step(self) -> None:
        if not self.initialized:
            raise RuntimeError(f"{type(self).__name__} must be initialized (init_()) "
                               "before step()")
        sources, targets = self._flat_pairs()
        torch._foreach_lerp_(targets, sources, 1.0 - self.eps)
