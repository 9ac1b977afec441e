"""Record one batched flight for plotting: positions, alive flags, inspection times."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from runway_rl.envs import RunwayConfig, RunwayInspectionEnv


@dataclass
class Flight:
    """positions [T+1, B, Q, 2] m, alive [T+1, B, Q] bool, inspect_time [B, S_L, S_W] s
    (NaN: never inspected), done_time [B] s (NaN: not solved), plus the env used."""

    positions: torch.Tensor
    alive: torch.Tensor
    inspect_time: torch.Tensor
    done_time: torch.Tensor
    env: RunwayInspectionEnv


def record_flight(env_cfg: RunwayConfig, guidance, init_pos: torch.Tensor,
                  failure_step: torch.Tensor | None = None) -> Flight:
    """Fly ``guidance`` from init_pos [B, Q, 2] m (failure_step [B, Q], −1 = none)."""
    b, q = init_pos.shape[:2]
    env = RunwayInspectionEnv(env_cfg, batch_size=b, seed=0)
    fail = failure_step if failure_step is not None else torch.full((b, q), -1)
    given = TensorDict({"agents": TensorDict({"position": init_pos.float()}, batch_size=(b, q)),
                        "failure_step": fail.long()}, batch_size=(b,))
    if hasattr(guidance, "reset"):
        guidance.reset()
    dt = env_cfg.dt
    inspect_time = torch.full(env.mask.shape, float("nan")).expand(b, -1, -1).clone()
    done_time = torch.full((b,), float("nan"))
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        td = env.reset(given)
        pos, alive = [td["agents", "position"].clone()], [td["agents", "alive"][..., 0].clone()]
        prev = td["inspected"].clone()
        for t in range(env_cfg.max_steps):
            td = guidance(td)
            nxt = env.step(td)["next"]
            new = nxt["inspected"] & ~prev
            inspect_time[new] = (t + 1) * dt
            fin = nxt["terminated"][:, 0] & done_time.isnan()
            done_time[fin] = (t + 1) * dt
            prev = nxt["inspected"].clone()
            pos.append(nxt["agents", "position"].clone())
            alive.append(nxt["agents", "alive"][..., 0].clone())
            td = nxt
            if not done_time.isnan().any():
                break
    return Flight(torch.stack(pos), torch.stack(alive), inspect_time, done_time, env)
