"""Which guidance flies: a trained policy (torch or ONNX) or a classical baseline.

``load_guidance(name, run=..., ...)`` returns ``(module, env_cfg, label)``: a TensorDict
module reading the env's keys and writing ("agents", "action") [1, Q, 2] m/s², the task
it was built for, and a label for the flight log. The baselines predict the vehicles'
motion with ``model`` ("dynamics": the point mass + integral controller, as real quads).
"""

from __future__ import annotations

import logging
from pathlib import Path

from runway_rl.envs.config import RunwayConfig

log = logging.getLogger("runway_rl.guide")
NAMES = ("learned", "planner", "greedy", "zigzag", "rollout")
POLICIES = ("torch", "onnx")


def load_guidance(name: str, *, run: str | None = None, checkpoint: str | None = None,
                  env_cfg: RunwayConfig | None = None, policy: str = "torch",
                  onnx_file: str | None = None, model: str = "dynamics", threads: int = 1,
                  rollout_budget: float | None = None, time_scale: float = 1.0):
    """(guidance module, env config, label) — see module docstring.

    learned: from ``checkpoint`` or ``run`` (``load_policy``), or from ``onnx_file`` alone;
    policy="onnx" flies it with onnxruntime (``onnx_file``, else ``RUN/actor.onnx``, else an
    in-memory export). Baselines: the task of ``run`` if given, else ``env_cfg``.
    rollout: one step of lookahead (``guidance.rollout``) over the torch policy of ``run`` /
    ``checkpoint``, else over the receding planner; its copies fly ``model``. Its ticks are
    slow: indoors (``results/indoor1q``, ``results/indoor2q``) p50 ~60-70 ms, p99 130-160 ms
    in lockstep, under dt; outdoors (``results/outdoor1q``) p50 ~170 ms, p99 ~370 ms without a
    limit, 40 % of the ticks over dt (RESULTS, "Session 19"). ``rollout_budget`` (a share of
    the tick, dt / ``time_scale`` wall s: ``RolloutPlanner(budget_s=)``) caps them; where no
    copy finished in time the base's own command is sent.
    """
    if name not in NAMES:
        raise ValueError(f"guidance must be one of {list(NAMES)} (got {name!r})")
    if policy not in POLICIES:
        raise ValueError(f"policy must be one of {list(POLICIES)} (got {policy!r})")
    src = checkpoint or run
    if name == "learned":
        if policy == "onnx":
            from runway_rl.runtime.onnx_actor import OnnxActor, export_onnx

            path = Path(onnx_file) if onnx_file else (Path(src) / "actor.onnx" if src
                                                      and Path(src).is_dir() else None)
            if path is not None and path.is_file():
                actor = OnnxActor(path, threads=threads)
                return actor, actor.env_cfg, f"learned:onnx:{path}"
            if onnx_file:
                raise FileNotFoundError(f"onnx_file: no such file {onnx_file}")
            if src is None:
                raise ValueError("guidance=learned needs run=<run dir>, checkpoint=<file> "
                                 "or onnx_file=<actor.onnx>")
            from runway_rl.envs.runway_env import RunwayInspectionEnv
            from runway_rl.training.artifacts import load_policy

            torch_actor, cfg = load_policy(src)
            dim = RunwayInspectionEnv(cfg, batch_size=1).obs_dim
            actor = OnnxActor(export_onnx(torch_actor, cfg, dim), threads=threads)
            return actor, cfg, f"learned:onnx:{src}"
        if src is None:
            raise ValueError("guidance=learned needs run=<run dir> or checkpoint=<file> "
                             "(or policy=onnx onnx_file=<actor.onnx>)")
        from runway_rl.training.artifacts import load_policy

        actor, cfg = load_policy(src)
        return actor.eval(), cfg, f"learned:torch:{src}"
    if name == "rollout":
        from runway_rl.guidance.rollout import RolloutPlanner

        if src is None and env_cfg is None:
            raise ValueError("guidance=rollout needs the task: +experiment=NAME, or "
                             "run=<run dir> for the lookahead over its policy")
        if src is not None and policy != "torch":
            raise ValueError(f"guidance=rollout flies the torch policy (got policy={policy!r})")
        if rollout_budget is None:
            log.warning("guidance=rollout without a budget: a tick flies 1 + 8·Q copies of the "
                        "world until they finish (indoors p99 ~150 ms; outdoors ~40 % of the "
                        "ticks over a 5 Hz tick)")
        actor = None
        if src is not None:
            from runway_rl.training.artifacts import load_policy

            actor, env_cfg = load_policy(src)
            actor = actor.eval()
        budget = (None if rollout_budget is None
                  else float(rollout_budget) * env_cfg.dt / float(time_scale))
        label = "rollout" if src is None else f"rollout:torch:{src}"
        return (RolloutPlanner(env_cfg.replace(dynamics=model), policy=actor, budget_s=budget),
                env_cfg, label)
    if src is not None:
        from runway_rl.training.artifacts import load_policy

        _, env_cfg = load_policy(src)
    if env_cfg is None:
        raise ValueError(f"guidance={name} needs the task: +experiment=NAME or run=<run dir>")
    from runway_rl.guidance import make_guidance

    cfg = env_cfg.replace(dynamics=model)
    return make_guidance(name, cfg), env_cfg, name


__all__ = ["NAMES", "POLICIES", "load_guidance"]
