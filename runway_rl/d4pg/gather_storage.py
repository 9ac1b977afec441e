"""`GatherTensorStorage`: TorchRL's ``LazyTensorStorage`` whose batch reads use ``index_select``.

A replay sample reads N random rows of every entry. The stock ``get`` indexes the
storage TensorDict with the index tensor, which runs ``aten::index`` per entry: on a
1e6-transition buffer of the learner's 9 entries that took 0.48 ms per batch of 256 (2-core
AMD EPYC, one thread), against 0.25 ms with one ``index_select`` per entry (the same rows;
RESULTS, "Learner throughput"). Everything else (writes, checkpoints, other index kinds:
slices, ints, negative or out-of-range indices, multi-dimensional storages) is the stock
path, so a read returns exactly what ``LazyTensorStorage`` returns (tested).

It relies on the storage's private ``_storage`` TensorDict (TorchRL 0.14), on the replay
buffer's ``sample`` calling ``get``, and on ``TensorDict._new_unsafe``:
``tests/test_torchrl_internals.py`` fails if an upgrade changes any of them;
``tests/test_d4pg_replay.py`` compares the reads with the stock ones.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, is_tensor_collection
from torchrl.data import LazyTensorStorage


class GatherTensorStorage(LazyTensorStorage):
    """``LazyTensorStorage`` (same arguments) with an ``index_select`` fast path for a 1-D
    int64 index tensor of rows in [0, len) of a 1-D TensorDict storage."""

    def get(self, index):
        data = self._storage if self.initialized else None
        if (isinstance(index, torch.Tensor) and index.dtype == torch.int64 and index.ndim == 1
                and index.numel() > 0 and self.ndim == 1 and is_tensor_collection(data)):
            lo, hi = torch.aminmax(index)
            if int(lo) >= 0 and int(hi) < len(self):
                return _gather(data, index)
        return super().get(index)


def _gather(td, index: torch.Tensor):
    """Rows ``index`` [N] of every entry of ``td`` (nested TensorDicts included), built with
    ``TensorDict._new_unsafe`` (no per-entry validation: the entries come out of a valid
    TensorDict; ``td.apply`` did the same in 0.25 ms against 0.1 ms for the learner's batch)."""
    out = {k: _gather(v, index) if is_tensor_collection(v) else v.index_select(0, index)
           for k, v in td.items()}
    return TensorDict._new_unsafe(out, batch_size=index.shape + td.batch_size[1:],
                                  device=td.device)


__all__ = ["GatherTensorStorage"]
