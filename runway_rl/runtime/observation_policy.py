"""A trained policy as a plain tensor function of the observation: the ground station's
fast path.

Through TensorDict a trained actor costs the tick about as much again as its MLP (module
dispatch, key lookups, the TensorDict the guidance would read: ~0.3 ms of a 1.2 ms tick at
B = 1, two quads); a trained policy reads the observation alone, so the loop builds only
that and calls ``policy(obs)``: obs [1, Q, O] -> action [1, Q, 2] m/s². The classical
guidances read the whole TensorDict and keep that path.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from runway_rl.d4pg.networks import policy_parts, squash


class TorchPolicyFunction:
    """An actor of ``make_actor`` as a = low + (high − low)·(tanh(MLP(obs)) + 1) / 2 (the
    actor's own MLP and bounds, so the same numbers as the TensorDict path). The MLP's
    linear layers are called as ``F.linear`` on their own weights (what ``nn.Linear`` calls,
    without the module call: ~25 µs of ~0.2 ms for the 512-512-512 actor at B = 1), its
    other layers as they are."""

    def __init__(self, actor):
        self.mlp, self.low, self.high = policy_parts(actor)
        self.mlp.eval()
        self._layers = [(None, m.weight, m.bias) if type(m) is nn.Linear else (m, None, None)
                        for m in self.mlp]

    def __call__(self, obs: torch.Tensor) -> torch.Tensor:
        x = obs
        for module, w, b in self._layers:
            x = F.linear(x, w, b) if module is None else module(x)
        return squash(x, self.low, self.high)


def observation_policy(guidance):
    """The tensor function of ``guidance`` if it is a trained policy (torch actor of
    ``make_actor``, or the ``act`` of one that has it: an ``OnnxActor``, a
    ``MedianEnsembleActor``), else None (a classical guidance: TensorDict path)."""
    from runway_rl.guidance.base import Guidance

    if isinstance(guidance, Guidance):
        return None
    if callable(getattr(guidance, "act", None)):
        return guidance.act
    try:
        return TorchPolicyFunction(guidance)
    except ValueError:
        return None  # some other TensorDict module: use it as it is


__all__ = ["TorchPolicyFunction", "observation_policy"]
