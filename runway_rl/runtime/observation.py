"""The TensorDict a guidance reads, built with the env's own functions and constants.

``ObservationBuilder(env_cfg).build(...)`` returns what ``RunwayInspectionEnv`` writes out
for one world (batch [1], agents [1, Q]): ("agents", "observation") [1, Q, O] from
``envs.observation.build_observation`` with the env's position scale ``p_scale``, v_max
and a_max; ("agents", "position") [1, Q, 2] m, ("agents", "velocity") m/s, ("agents",
"alive") [1, Q, 1]; "inspected" [1, S_L, S_W]; "failure_step" [1, Q]; "step_count" [1, 1];
"done" / "terminated" / "truncated" [1, 1]. Failed quads are parked at the env's park
point at rest, as in training.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict

from runway_rl.envs.config import RunwayConfig
from runway_rl.envs.observation import build_observation, kinematics_scale
from runway_rl.envs.runway_env import RunwayInspectionEnv


class ObservationBuilder:
    """Env-shaped input of a guidance for the task ``env_cfg`` (see module docstring)."""

    def __init__(self, env_cfg: RunwayConfig):
        self.env = env = RunwayInspectionEnv(env_cfg, batch_size=1)
        self.cfg = env_cfg
        self.q, self.obs_dim = env.n_agents, env.obs_dim
        self.p_scale, self.park = env.p_scale, env.park
        self._bq, self._b1 = torch.Size([1, self.q]), torch.Size([1])
        self._scale = kinematics_scale(self.p_scale, env_cfg.vel_max)  # [4], kept

    def observation(self, pos: torch.Tensor, vel: torch.Tensor, alive,
                    history: torch.Tensor | None, tiles: torch.Tensor,
                    signed: torch.Tensor | None = None):
        """The observation alone (what a trained policy reads): (("agents",
        "observation") [1, Q, O], position [1, Q, 2] m, velocity [1, Q, 2] m/s), failed quads
        parked. Arguments as ``build``'s; alive may also be Q Python bools, and ``signed``
        the tiles as the observation holds them (tiles·2 − 1: −1 to inspect, +1 done), if
        the caller keeps them."""
        c, q = self.cfg, self.q
        pos, vel = pos.view(1, q, 2), vel.view(1, q, 2)
        if not (all(alive) if isinstance(alive, list) else bool(alive.all())):
            a = torch.tensor(alive) if isinstance(alive, list) else alive
            a = a.view(1, q, 1)
            pos, vel = torch.where(a, pos, self.park), torch.where(a, vel, 0.0)
        hist = history.unsqueeze(0) if c.action_history and history is not None else None
        obs = build_observation(pos, vel, hist, tiles * 2 - 1 if signed is None else signed,
                                self.p_scale, c.vel_max, c.accel_max, c.others_history,
                                self._scale)
        return obs, pos, vel

    def build(self, pos: torch.Tensor, vel: torch.Tensor, alive: torch.Tensor,
              history: torch.Tensor | None, tiles: torch.Tensor, step: int,
              failure_step, all_done: bool | None = None) -> TensorDict:
        """pos, vel [Q, 2] (m, m/s; ignored for quads not alive), alive [Q] bool, history
        [Q, D, 2] m/s² (own last D commands, oldest first), tiles [1, S_L·S_W] float 0/1,
        step (ticks since the start), failure_step Q ints (−1: working); all_done: whether
        every tile is inspected, if the caller knows (else summed from tiles)."""
        c, q = self.cfg, self.q
        a = alive.view(1, q, 1)
        obs, pos, vel = self.observation(pos, vel, alive, history, tiles)
        done = bool(tiles.sum() >= tiles.shape[1]) if all_done is None else all_done
        trunc = step >= c.max_steps and not done
        terminated, truncated = torch.tensor([[done]]), torch.tensor([[trunc]])
        # shapes hold by construction: skip TensorDict's per-entry checks, as the env does
        agents = TensorDict._new_unsafe({"observation": obs, "position": pos.clone(),
                                         "velocity": vel.clone(), "alive": a.clone()},
                                        batch_size=self._bq)
        return TensorDict._new_unsafe(
            {"agents": agents, "inspected": tiles.bool().view(1, c.tiles_long, c.tiles_wide),
             "failure_step": torch.tensor([list(failure_step)], dtype=torch.int64),
             "step_count": torch.tensor([[step]], dtype=torch.int64),
             "done": torch.tensor([[done or trunc]]), "terminated": terminated,
             "truncated": truncated},
            batch_size=self._b1)


__all__ = ["ObservationBuilder"]
