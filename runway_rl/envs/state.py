"""The world state of B batched worlds, and how a (partial) reset blends new starts in.

A plain slotted object: the env is an ``nn.Module`` (TorchRL's ``EnvBase``), whose
attribute hooks cost ~10 µs per assignment — too much for a dozen updates per step.

Layouts: [B, Q, ...] for motion and commands, positions mirrored as [2, Q, B] (so that
the coverage and proximity ops broadcast along the long, contiguous world axis), and the
tiles as [B, S_L·S_W] float 0/1 (1 = inspected or outside the area), row-major over
[S_L, S_W] like the "inspected" output.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass(slots=True)
class WorldState:
    pos: torch.Tensor  # [B, Q, 2] m
    vel: torch.Tensor  # [B, Q, 2] m/s
    pos_t: torch.Tensor  # [2, Q, B] m, a copy of pos
    history: torch.Tensor  # [B, Q, D, 2] m/s², last D commands, oldest first
    force: torch.Tensor  # [B, Q, 2] N, integral controller state (dynamics mode)
    acc_meas: torch.Tensor  # [B, Q, 2] m/s², Δv/dt of the last step (dynamics mode)
    tiles: torch.Tensor  # [B, S_L·S_W] float 0/1, updated in place by inspect_tiles
    tiles_sum: torch.Tensor  # [B] float, tiles.sum over the grid (== S_L·S_W: all done)
    inspected: torch.Tensor  # [B, S_L, S_W] bool, as last written out
    alive: torch.Tensor  # [B, Q] bool
    fail_step: torch.Tensor  # [B, Q] int64, −1 = never
    steps: torch.Tensor  # [B] int64
    failures: bool = False  # whether a failure is scheduled or happened (step checks it)

    @classmethod
    def initial(cls, b: int, q: int, delay: int, done_init: torch.Tensor,
                dtype: torch.dtype, device) -> WorldState:
        """All worlds at the origin, at rest, nothing inspected. done_init [S_L, S_W] 0/1."""
        z = lambda *s: torch.zeros(s, dtype=dtype, device=device)
        tiles = done_init.reshape(1, -1).expand(b, -1).clone()
        return cls(pos=z(b, q, 2), vel=z(b, q, 2), pos_t=z(2, q, b), history=z(b, q, delay, 2),
                   force=z(b, q, 2), acc_meas=z(b, q, 2), tiles=tiles,
                   tiles_sum=tiles.sum(dim=1),
                   inspected=tiles.bool().view(b, *done_init.shape),
                   alive=torch.ones(b, q, dtype=torch.bool, device=device),
                   fail_step=torch.full((b, q), -1, dtype=torch.int64, device=device),
                   steps=torch.zeros(b, dtype=torch.int64, device=device))

    def reset_worlds(self, mask: torch.Tensor, pos: torch.Tensor, fail_step: torch.Tensor,
                     done_init: torch.Tensor) -> None:
        """Restart the worlds where mask [B] (bool) is set: positions pos [B, Q, 2] m at rest,
        failure schedule fail_step [B, Q], fresh tiles (done_init [S_L, S_W] 0/1).

        Blends with lerp / products instead of torch.where (slow on CPU); lerp is exact at
        weights 0 and 1. Every entry becomes a new tensor (outputs are never mutated).
        """
        b = mask.shape[0]
        mf = mask.to(self.pos.dtype)
        keep = (1 - mf).view(b, 1, 1)
        self.pos = torch.lerp(self.pos, pos, mf.view(b, 1, 1))
        self.pos_t = transposed(self.pos)
        self.vel, self.force, self.acc_meas = self.vel * keep, self.force * keep, self.acc_meas * keep
        self.history = self.history * keep.unsqueeze(-1)
        self.tiles = torch.lerp(self.tiles, done_init.reshape(1, -1), mf.view(b, 1))
        self.tiles_sum = torch.lerp(self.tiles_sum, done_init.sum(), mf)
        self.alive = self.alive | mask.view(b, 1)
        self.fail_step = self.fail_step + (fail_step - self.fail_step) * mask.view(b, 1)
        self.steps = self.steps * ~mask
        self.failures = bool((self.fail_step >= 0).any() or not self.alive.all())

    def rows(self, index: torch.Tensor) -> WorldState:
        """The worlds at index [N] (int64; repeats allowed), each entry a new tensor: e.g.
        copies of some worlds to fly ahead from (``guidance/rollout.py``)."""
        return WorldState(
            pos=self.pos[index], vel=self.vel[index], pos_t=self.pos_t[:, :, index],
            history=self.history[index], force=self.force[index],
            acc_meas=self.acc_meas[index], tiles=self.tiles[index],
            tiles_sum=self.tiles_sum[index], inspected=self.inspected[index],
            alive=self.alive[index], fail_step=self.fail_step[index], steps=self.steps[index],
            failures=self.failures)


def transposed(x: torch.Tensor) -> torch.Tensor:
    """[B, Q, 2] -> a contiguous copy [2, Q, B] (never a view, even for B = Q = 1)."""
    return x.permute(2, 1, 0).clone(memory_format=torch.contiguous_format)
