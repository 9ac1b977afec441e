"""The interface every guidance implements, and what all baselines share.

A guidance is a ``TensorDictModuleBase`` that reads the env's keys and writes
``("agents", "action")`` [B, Q, 2] m/s² within ±accel_max, batched over worlds.
``Guidance`` adds what the classical baselines need:

* per-world state in tensors, reset where ``"step_count"`` == 0 (``reset()`` clears all);
* delay compensation: the env applies the command issued D steps earlier, so the
  guidance remembers its last D commands [B, Q, D, 2] and predicts each quad's
  position and velocity at the moment the new command will act (``predict``), with the
  env's own motion model (``runway_rl.envs.dynamics``) for the mode of the guidance's
  cfg — a guidance built for "kinematics" and run in "dynamics" mode predicts with
  the wrong model, as a policy trained in kinematics would;
* failed quads get a zero command.

Subclasses implement ``control(td, pos, vel, path, fresh)`` returning [B, Q, 2] m/s² from
the predicted state, and may override ``alloc_state`` / ``reset_worlds``.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from runway_rl.envs.config import RunwayConfig
from runway_rl.envs.coverage import segment_hits
from runway_rl.envs.dynamics import dynamics_step, kinematics_step
from runway_rl.envs.geometry import tile_edges

POS, VEL, ALIVE, ACTION = (("agents", "position"), ("agents", "velocity"),
                           ("agents", "alive"), ("agents", "action"))


def model_step(cfg: RunwayConfig, pos: torch.Tensor, vel: torch.Tensor, acc: torch.Tensor,
               cmd: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """One dt of the env's motion model for ``cfg.dynamics``: pos [..., 2] m, vel m/s, acc
    m/s² (the last step's, Δv/dt: the controller state is m·acc), cmd m/s² (the command that
    acts) -> (pos, vel, acc) after the step. Kinematics clamps vel to ±v_max first (its
    precondition) and leaves acc as it was."""
    if cfg.dynamics == "kinematics":
        vel = vel.clamp(-cfg.vel_max, cfg.vel_max)
        pos, vel = kinematics_step(pos, vel, cmd, cfg.dt, cfg.vel_max)
        return pos, vel, acc
    pos, vel, _, acc = dynamics_step(pos, vel, cfg.mass * acc, cmd, acc, dt=cfg.dt,
                                     vel_max=cfg.vel_max, mass=cfg.mass, k_i=cfg.k_i,
                                     zero_overspeed=cfg.zero_overspeed_command)
    return pos, vel, acc


class Guidance(TensorDictModuleBase):
    """Base of the classical baselines (see module docstring)."""

    # TensorDictModuleBase reads its keys from these (class) attributes
    in_keys = [POS, VEL, ALIVE, "inspected", "step_count"]  # noqa: RUF012
    out_keys = [ACTION]  # noqa: RUF012

    def __init__(self, cfg: RunwayConfig):
        super().__init__()
        if not isinstance(cfg, RunwayConfig):
            raise TypeError(f"cfg must be a RunwayConfig, got {type(cfg).__name__}")
        self.cfg = cfg
        ex, ey = tile_edges(cfg.length, cfg.width, cfg.tiles_long, cfg.tiles_wide,
                            dtype=torch.float32)
        self.register_buffer("edges_x", ex, persistent=False)
        self.register_buffer("edges_y", ey, persistent=False)
        self.register_buffer("mask", torch.tensor(cfg.tile_mask(), dtype=torch.bool),
                             persistent=False)
        self._batch: tuple[int, int] | None = None

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget every world's state (the next call starts afresh)."""
        self._batch = None

    def _alloc(self, b: int, q: int, like: torch.Tensor) -> None:
        d = self.cfg.delay_steps
        self.history = like.new_zeros(b, q, d, 2)  # last D commands, oldest first, m/s²
        self.last_vel = like.new_zeros(b, q, 2)  # m/s, to recover the controller state
        self.alloc_state(b, q, like)
        self._batch = (b, q)

    def alloc_state(self, b: int, q: int, like: torch.Tensor) -> None:
        """Allocate subclass state for [B, Q] worlds (called once per batch shape)."""

    def reset_worlds(self, fresh: torch.Tensor, td: TensorDictBase) -> None:
        """Reset subclass state where fresh [B] is True (a new episode starts)."""

    # ------------------------------------------------------------- prediction
    def predict(self, pos: torch.Tensor, vel: torch.Tensor, steps: int | None = None,
                path: bool = False):
        """Position [B, Q, 2] m and velocity m/s after the pending commands act.

        With ``path=True`` also returns the positions after each pending step,
        [B, Q, D + 1, 2] (the current position first).
        """
        c = self.cfg
        n = c.delay_steps if steps is None else steps
        acc_prev = (vel - self.last_vel) / c.dt
        points = [pos]
        for i in range(n):  # D is small (3): a loop over time, not over worlds or agents
            pos, vel, acc_prev = model_step(c, pos, vel, acc_prev, self.history[:, :, i])
            points.append(pos)
        if path:
            return pos, vel, torch.stack(points, dim=2)
        return pos, vel

    def pending_after(self, inspected: torch.Tensor, path: torch.Tensor,
                      alive: torch.Tensor) -> torch.Tensor:
        """Tiles still to inspect once the pending commands have flown, [B, S_L·S_W] bool.

        inspected [B, S_L, S_W] bool; path [B, Q, D + 1, 2] m from ``predict(path=True)``;
        alive [B, Q] bool.
        """
        b = inspected.shape[0]
        done = inspected | ~self.mask
        if path.shape[2] > 1:
            hits = segment_hits(path[:, :, :-1], path[:, :, 1:], self.edges_x, self.edges_y)
            done = done | (hits & alive.view(b, -1, 1, 1, 1)).flatten(1, 2).any(dim=1)
        return ~done.reshape(b, -1)

    def flew_again(self, quad: int) -> None:
        """Quad ``quad``'s vehicle flew its last command for one more step than this
        guidance decided (a ground station that lost a state and kept the command): shift
        it into the delay line once more, in every world (B = 1 at a ground station)."""
        if self.cfg.delay_steps > 0 and self._batch is not None:
            h = self.history[:, quad]
            self.history[:, quad] = torch.cat([h[:, 1:], h[:, -1:]], dim=1)

    # ---------------------------------------------------------------- forward
    def control(self, td: TensorDictBase, pos: torch.Tensor, vel: torch.Tensor,
                path: torch.Tensor, fresh: torch.Tensor) -> torch.Tensor:
        """Commands [B, Q, 2] m/s² from the predicted state pos [B, Q, 2] m, vel m/s,
        the predicted path [B, Q, D + 1, 2] m and the worlds just reset, fresh [B]."""
        raise NotImplementedError

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        pos, vel = td.get(POS), td.get(VEL)
        if pos.dim() != 3 or pos.shape[-1] != 2:
            raise ValueError(f"{POS!r} must have shape [B, Q, 2], got {list(pos.shape)}")
        b, q = pos.shape[:2]
        if q != self.cfg.n_agents:
            raise ValueError(f"guidance built for {self.cfg.n_agents} agents, got Q={q}")
        if self._batch != (b, q) or self.history.device != pos.device:
            self._alloc(b, q, pos)
        fresh = td.get("step_count").reshape(b) == 0
        if fresh.any():
            f3 = fresh.view(b, 1, 1)
            self.history = torch.where(f3.unsqueeze(-1), 0.0, self.history)
            self.last_vel = torch.where(f3, 0.0, self.last_vel)
            self.reset_worlds(fresh, td)
        alive = td.get(ALIVE).reshape(b, q)
        p_hat, v_hat, path = self.predict(pos, vel, path=True)
        acc = self.control(td, p_hat, v_hat, path, fresh)
        a = self.cfg.accel_max
        acc = torch.where(alive.unsqueeze(-1), acc.clamp(-a, a), 0.0).to(pos.dtype)
        if self.cfg.delay_steps > 0:
            self.history = torch.cat([self.history[:, :, 1:], acc.unsqueeze(2)], dim=2)
        self.last_vel = vel.clone()
        td.set(ACTION, acc)
        return td


__all__ = ["ACTION", "ALIVE", "POS", "VEL", "Guidance"]
