"""`GatherTensorStorage`: TorchRL's ``LazyTensorStorage`` whose batch reads use ``index_select``.

A replay sample reads N random rows of every entry. The stock ``get`` indexes the
storage TensorDict with the index tensor, which runs ``aten::index`` per entry: on a
1e6-transition buffer of the learner's 9 entries that took 0.48 ms per batch of 256 (2-core
AMD EPYC, one thread), against 0.25 ms with one ``index_select`` per entry (the same rows;
RESULTS, "Learner throughput"). Everything else (writes, checkpoints, other index kinds:
slices, ints, negative or out-of-range indices, multi-dimensional storages) is the stock
path, so a read returns exactly what ``LazyTensorStorage`` returns (tested).

It relies on the storage's private ``_storage`` TensorDict (TorchRL 0.14) and on the
replay buffer's ``sample`` calling ``get``: ``tests/test_torchrl_internals.py`` fails if an
upgrade changes either; ``tests/test_d4pg_replay.py`` compares the reads with the stock ones.
"""

from __future__ import annotations

import torch
from tensordict import is_tensor_collection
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
                return data.apply(lambda x: x.index_select(0, index), batch_size=index.shape)
        return super().get(index)


__all__ = ["GatherTensorStorage"]
