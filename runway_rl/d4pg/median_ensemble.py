"""`MedianEnsembleActor`: K trained actors flown as one policy, each action component the
median of theirs.

Policies trained by one recipe from different seeds are each fast in most worlds and slow
in a few, and not the same few. The per-component median of K >= 3 follows the majority
where one member flies a detour. The mean would not: it blends the near bang-bang commands
of members that disagree into weaker ones (indoor 1Q, five seeds: RESULTS, "Session 26").
For an even K it is the lower median (``torch.median``'s convention). The median is taken
by ``sort`` so that the ONNX exporter can write it (TopK).

Reads ("agents", "observation") [..., O] and writes ("agents", "action") [..., A] m/s², as
one actor of ``make_actor`` does; ``act(obs)`` is the same as a plain tensor function.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn

from runway_rl.d4pg.networks import ACTION_KEY, OBS_KEY, policy_parts, squash


class MedianEnsembleActor(TensorDictModuleBase):
    """The per-component median of the actions of ``actors`` (each built by ``make_actor``
    for one task: the same observation size and action bounds)."""

    def __init__(self, actors: Sequence[nn.Module]):
        super().__init__()
        actors = list(actors)
        if not actors:
            raise ValueError("an ensemble needs at least one actor")
        first = _signature(actors[0])
        for i, actor in enumerate(actors[1:], start=1):
            if _signature(actor) != first:
                raise ValueError(f"ensemble member {i} has another observation size or action "
                                 f"bounds ({_signature(actor)}) than member 0 ({first})")
        self.members = nn.ModuleList(actors)
        self.in_keys, self.out_keys = [OBS_KEY], [ACTION_KEY]

    def __len__(self) -> int:
        return len(self.members)

    def act(self, obs: torch.Tensor) -> torch.Tensor:
        """Action [..., A] m/s² for observations [..., O]: the median over the members."""
        acts = torch.stack([squash(mlp(obs), low, high)
                            for mlp, low, high in map(policy_parts, self.members)])
        return acts.sort(dim=0).values[(len(self.members) - 1) // 2]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        tensordict.set(ACTION_KEY, self.act(tensordict.get(OBS_KEY)))
        return tensordict


def _signature(actor: nn.Module) -> tuple:
    """(observation size, action low, action high) of a ``make_actor`` actor."""
    mlp, low, high = policy_parts(actor)
    first = next(m for m in mlp.modules() if isinstance(m, nn.Linear))
    return first.in_features, tuple(low.tolist()), tuple(high.tolist())


__all__ = ["MedianEnsembleActor"]
