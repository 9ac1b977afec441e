"""Run any guidance on a fixed, seeded set of worlds and summarise the episodes.

``evaluate`` is used by the evaluate CLI, by the baselines table and by the training
loop. All worlds start from one reset and run until each is done (no auto-reset; a
finished world keeps stepping but no longer counts), under deterministic exploration
and ``torch.no_grad()``. The loop is hand-written rather than ``env.rollout`` so that
the statistics accumulate on the fly instead of stacking every step.
"""

from __future__ import annotations

import math
from typing import Any

import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from runway_rl.envs.config import RunwayConfig
from runway_rl.envs.runway_env import RunwayInspectionEnv
from runway_rl.evaluation.episode_stats import EpisodeStats, summarize
from runway_rl.evaluation.initial_conditions import failure_steps, initial_positions, parse_failure
from runway_rl.evaluation.lower_bound import solve_time_lower_bound
from runway_rl.guidance.base import Guidance


def evaluation_config(env_cfg: RunwayConfig, dynamics: str | None = None,
                      max_steps: int | None = None) -> RunwayConfig:
    """env_cfg with the evaluation overrides applied (checked by RunwayConfig)."""
    if not isinstance(env_cfg, RunwayConfig):
        raise TypeError(f"env_cfg must be a RunwayConfig, got {type(env_cfg).__name__}")
    changes: dict[str, Any] = {}
    if dynamics is not None:
        changes["dynamics"] = dynamics
    if max_steps is not None:
        changes["max_steps"] = max_steps
    return env_cfg.replace(**changes) if changes else env_cfg


def run_episodes(env: RunwayInspectionEnv, guidance, init_pos: torch.Tensor,
                 fail_steps: torch.Tensor) -> dict[str, torch.Tensor]:
    """Roll out ``guidance`` from scripted starts until every world is done.

    init_pos [B, Q, 2] m, fail_steps [B, Q] int64. Returns ``EpisodeStats.per_world()``.
    """
    b, q = env.n_worlds, env.n_agents
    dev = env.device
    if isinstance(guidance, Guidance):
        guidance.reset()  # also resets itself at step_count == 0; this frees old state
    given = TensorDict({"agents": TensorDict({"position": init_pos.to(dev, torch.float32)},
                                             batch_size=(b, q), device=dev),
                        "failure_step": fail_steps.to(dev)}, batch_size=(b,), device=dev)
    stats = EpisodeStats(b, q, env.cfg.dt, env.edges_x, env.edges_y, env.mask, device=dev)
    check_every = 1 if torch.device(dev or "cpu").type == "cpu" else 20
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        td = env.reset(given)
        for t in range(env.cfg.max_steps):
            td = guidance(td)
            nxt = env.step(td).get("next")
            running = stats.update(td, nxt)
            td = nxt
            if (t + 1) % check_every == 0 and not bool(running.any()):
                break
    return stats.per_world()


def fly_seeded_worlds(cfg: RunwayConfig, guidance, n_worlds: int, seed: int, fail=None,
                      device=None) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """Fly ``guidance`` on the ``n_worlds`` worlds of ``seed`` (starts and failures as in
    ``initial_conditions``; ``fail`` a parsed failure spec or None). cfg is used as given
    (``evaluation_config`` first). Returns (init_pos [B, Q, 2] m, ``EpisodeStats.per_world()``)."""
    env = RunwayInspectionEnv(cfg, batch_size=n_worlds, device=device, seed=seed)
    init_pos = initial_positions(cfg, n_worlds, seed)
    return init_pos, run_episodes(env, guidance, init_pos, failure_steps(cfg, n_worlds, fail, seed))


def evaluate(env_cfg: RunwayConfig, guidance, *, n_worlds: int = 256, seed: int = 2024,
             dynamics: str | None = None, failure=None, device=None,
             max_steps: int | None = None) -> dict:
    """Evaluate ``guidance`` on ``n_worlds`` seeded worlds; plain JSON-ready numbers.

    dynamics: "kinematics" / "dynamics" overrides env_cfg.dynamics. failure: None, an
    (agent index, time s) pair, or "random" (see ``initial_conditions``). Returns
    success_rate, solve_time_mean / _std (s, successful episodes; None if none),
    mean_return, mean_speed (m/s), mean_distance (m per quad), tiles_left_mean (all
    worlds) and tiles_left_timeout_mean (timed-out worlds), time_off_area_mean (s per
    quad), lower_bound_mean (s), gap_mean (s, solve time − bound on successes),
    n_worlds, dynamics, failure.
    """
    if not isinstance(n_worlds, int) or n_worlds < 1:
        raise ValueError(f"n_worlds must be an integer >= 1, got {n_worlds!r}")
    cfg = evaluation_config(env_cfg, dynamics, max_steps)
    fail = parse_failure(failure, cfg)
    init_pos, per_world = fly_seeded_worlds(cfg, guidance, n_worlds, seed, fail, device)
    out = summarize(per_world)
    bound = solve_time_lower_bound(cfg, init_pos)
    ok = per_world["success"].cpu()
    out["lower_bound_mean"] = float(bound.mean())
    gap = per_world["solve_time"].cpu()[ok] - bound[ok]
    out["gap_mean"] = float(gap.mean()) if gap.numel() else None
    out["dynamics"] = cfg.dynamics
    out["failure"] = list(fail) if isinstance(fail, tuple) else fail
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in out.items()}


__all__ = ["evaluate", "evaluation_config", "fly_seeded_worlds", "run_episodes"]
