"""Per-world episode statistics accumulated step by step, with no host sync.

Definitions (all per world, counted only until the world's episode ends):

* success: every tile inspected before the step limit; solve time = steps · dt (s).
* return: each quad's rewards summed over the episode; the world's value is the mean
  over the quads still working at the end.
* distance (m): path length flown by each quad while working (the jump of a failed quad
  to its parking spot is not flight); the world's value is the mean over its Q quads.
* speed (m/s): distance / time working, per quad, averaged over the quads that flew.
* time off the area (s): dt times the number of steps a working quad ends away from
  every existing tile, averaged over the Q quads.
* tiles left: tiles not inspected when the episode ends (0 on success).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase

from runway_rl.envs.coverage import over_area

POS, ALIVE, REWARD = ("agents", "position"), ("agents", "alive"), ("agents", "reward")


class EpisodeStats:
    """Accumulates the statistics of B worlds of Q quads (see module docstring)."""

    def __init__(self, b: int, q: int, dt: float, edges_x: torch.Tensor,
                 edges_y: torch.Tensor, mask: torch.Tensor, device=None):
        z = lambda *s: torch.zeros(s, dtype=torch.float64, device=device)
        self.dt = dt
        self.edges_x, self.edges_y, self.mask = edges_x, edges_y, mask
        self.active = torch.ones(b, dtype=torch.bool, device=device)  # episode running
        self.ret, self.dist = z(b, q), z(b, q)
        self.fly_steps = torch.zeros(b, q, dtype=torch.int64, device=device)
        self.off_steps = torch.zeros(b, q, dtype=torch.int64, device=device)
        self.steps = torch.zeros(b, dtype=torch.int64, device=device)
        self.success = torch.zeros(b, dtype=torch.bool, device=device)
        self.alive_end = torch.ones(b, q, dtype=torch.bool, device=device)
        self.tiles_left = torch.zeros(b, dtype=torch.int64, device=device)

    def update(self, td: TensorDictBase, nxt: TensorDictBase) -> torch.Tensor:
        """Add one step from td (before) to nxt (after). Returns the still-running mask [B]."""
        act = self.active
        a2 = act.unsqueeze(-1)
        flew = a2 & nxt.get(ALIVE).squeeze(-1)  # [B, Q] working during this step
        p1 = nxt.get(POS)
        self.dist += (p1 - td.get(POS)).norm(dim=-1) * flew
        self.fly_steps += flew
        self.off_steps += flew & ~over_area(p1, self.edges_x, self.edges_y, self.mask)
        self.ret += nxt.get(REWARD).squeeze(-1) * a2
        self.alive_end = torch.where(a2, flew, self.alive_end)
        self.steps += act
        done = nxt.get("done").view(-1)
        ending = act & done
        self.success |= ending & nxt.get("terminated").view(-1)
        left = (self.mask & ~nxt.get("inspected")).flatten(1).sum(-1)
        self.tiles_left = torch.where(ending, left, self.tiles_left)
        self.active = act & ~done
        return self.active

    def per_world(self) -> dict[str, torch.Tensor]:
        """Per-world values [B] (float64) and flags, after the last update."""
        q_alive = self.alive_end.sum(-1).clamp_min(1)
        fly_time = self.fly_steps * self.dt
        flown = self.fly_steps > 0
        speed = torch.where(flown, self.dist / fly_time.clamp_min(1e-12), 0.0)
        n_flown = flown.sum(-1)
        return {
            "success": self.success,
            "solve_time": self.steps * self.dt,
            "return": (self.ret * self.alive_end).sum(-1) / q_alive,
            "distance": self.dist.mean(-1),
            "speed": speed.sum(-1) / n_flown.clamp_min(1),
            "has_speed": n_flown > 0,
            "time_off_area": (self.off_steps * self.dt).mean(-1),
            "tiles_left": self.tiles_left.to(torch.float64),
        }


def _mean(x: torch.Tensor) -> float | None:
    return float(x.mean()) if x.numel() else None


def _std(x: torch.Tensor) -> float | None:
    return float(x.std(unbiased=False)) if x.numel() else None


def summarize(w: dict[str, torch.Tensor]) -> dict:
    """Plain-float summary of ``per_world()`` (None where nothing qualifies)."""
    ok = w["success"]
    t_ok = w["solve_time"][ok]
    timed_out = ~ok
    return {
        "n_worlds": int(ok.numel()),
        "success_rate": float(ok.double().mean()),
        "solve_time_mean": _mean(t_ok),
        "solve_time_std": _std(t_ok),
        "mean_return": _mean(w["return"]),
        "mean_speed": _mean(w["speed"][w["has_speed"]]),
        "mean_distance": _mean(w["distance"]),
        "tiles_left_mean": _mean(w["tiles_left"]),
        "tiles_left_timeout_mean": _mean(w["tiles_left"][timed_out]),
        "time_off_area_mean": _mean(w["time_off_area"]),
    }


__all__ = ["EpisodeStats", "summarize"]
