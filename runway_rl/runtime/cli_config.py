"""Typed schemas of ``conf/guide.yaml``, ``conf/sitl.yaml``, ``conf/export.yaml`` and
``conf/ensemble.yaml``.

Registered in Hydra's ConfigStore as ``base_guide``, ``base_sitl``, ``base_export`` and
``base_ensemble``. The guide and SITL schemas extend the training schema so that ``+experiment=NAME`` overlays
compose unchanged; an unknown key or a wrong type fails at composition, naming the key,
and ``check_*`` reject bad values with one line naming the key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore

from runway_rl.training.schema import TrainConfig


@dataclass
class FrameConfig:
    origin: list[float] = field(default_factory=lambda: [0.0, 0.0])  # m: (north, east)
    heading_deg: float = 0.0  # runway +x, degrees clockwise from north
    altitude: float = 10.0  # m above the local origin


@dataclass
class LimitsConfig:
    position: list[float] | None = None  # [x_max, y_max] m; null: 3x the env's p_scale
    speed: float | None = None  # m/s per axis; null: 3x vel_max


@dataclass
class GuideConfig(TrainConfig):
    guidance: str = "learned"  # learned | planner | greedy | zigzag | rollout (with run=: over its policy)
    run: str | None = None  # run directory (policy + task)
    checkpoint: str | None = None  # or a policy file / checkpoint
    policy: str = "torch"  # torch | onnx (learned)
    onnx_file: str | None = None  # exported actor (default: RUN/actor.onnx)
    model: str = "dynamics"  # motion model the baselines predict with
    transport: str = "json"  # json | mavlink
    listen: str = "127.0.0.1:14550"  # host:port of the ground station (port 0: ephemeral)
    vehicles: list[int] | None = None  # system id per quad (default 1..Q)
    vehicle_addresses: list[str] | None = None  # host:port per quad (default: reply)
    frame: FrameConfig = field(default_factory=FrameConfig)
    failure_timeout: float = 1.0  # s of silence that fails a quad
    stale_after: float = 0.5  # s of transit delay beyond which a state is stale
    rejoin: bool = False  # a failed quad that comes back flies again
    no_new_state: str = "predict"  # predict | keep | decide: a quad with no new state since the last tick
    predict_max: int = 2  # predict: missing states in a row to predict, then keep
    start_timeout: float = 30.0  # s after the first quad is heard to wait for the others
    limits: LimitsConfig = field(default_factory=LimitsConfig)
    time_scale: float = 1.0  # mission seconds per wall second (1: real time)
    max_steps: int | None = None  # default: env.max_steps
    hold_repeats: int = 3
    setpoint_copies: int = 2  # each tick's setpoints sent this many times (1: short of bandwidth)
    prewarm_ms: float = 10.0  # wake this early, keep warming the caches until the tick
    gc_between_ticks: bool = True  # Python's garbage collection only between ticks
    log: str | None = None  # flight log (default: Hydra run dir / flight.jsonl)
    threads: int = 1  # torch intra-op threads
    rollout_budget: float | None = 0.25  # share of a tick the lookahead may take, < 0.5 (null: none)


@dataclass
class LinkConfig:
    drop_rate: float = 0.0  # probability a packet is lost, each way
    drop_on: str = "both"  # both | setpoints (to the vehicles) | states (to the ground)
    outages: list[Any] = field(default_factory=list)  # [[quad, start_s, end_s], ...]
    latency: float = 0.0  # s one way, both ways
    seed: int = 0


@dataclass
class SitlConfig(TrainConfig):
    transport: str = "json"  # json | mavlink
    ground: str = "127.0.0.1:14550"  # where the ground station listens
    bind: str = "127.0.0.1"  # host the vehicles' sockets bind to (ephemeral ports)
    vehicles: list[int] | None = None  # system id per quad (default 1..Q)
    frame: FrameConfig = field(default_factory=FrameConfig)
    world: int = 0  # index of the eval.seed evaluation world to start from
    start: list[Any] | None = None  # or explicit starts [[x, y], ...] m
    time_scale: float = 1.0
    duration: float | None = None  # s of mission time (default: env.max_steps·dt + 10)
    heartbeat_period: float = 1.0  # s
    hold_tau: float = 1.0  # s, braking time constant of a held quad
    link: LinkConfig = field(default_factory=LinkConfig)
    failures: list[Any] = field(default_factory=list)  # [[quad, time_s(, mode)], ...]
    threads: int = 1


@dataclass
class ExportConfig:
    run: str | None = None  # run directory of a trained policy
    checkpoint: str | None = None  # or a policy file / checkpoint
    format: str = "onnx"
    out: str | None = None  # default: RUN/actor.onnx
    check: int = 10000  # observations on which ONNX and torch must agree (0: skip)
    tolerance: float = 1e-5  # max |a_onnx − a_torch| / accel_max
    opset: int = 17
    threads: int = 1


@dataclass
class EnsembleConfig:
    runs: list[str] = field(default_factory=list)  # member run directories (policy.pt)
    out: str | None = None  # the ensemble's directory: ensemble.json, eval.json, eval.md
    combine: str = "median"
    baselines: bool = True  # also fly the classical baselines on the same worlds (eval.json)
    threads: int = 1


def _positive(cfg, key: str, allow_zero: bool = False) -> None:
    v = cfg[key]
    ok = isinstance(v, (int, float)) and math.isfinite(v) and (v >= 0 if allow_zero else v > 0)
    if not ok:
        raise ValueError(f"{key} must be a finite number {'>=' if allow_zero else '>'} 0 "
                         f"(got {v!r})")


def check_guide(cfg) -> None:
    """One-line ValueError naming the first bad key of a guide config."""
    for key in ("failure_timeout", "stale_after", "time_scale"):
        _positive(cfg, key)
    _positive(cfg, "start_timeout", allow_zero=True)
    _positive(cfg, "prewarm_ms", allow_zero=True)
    if cfg.threads < 1:
        raise ValueError(f"threads must be >= 1 (got {cfg.threads})")
    if cfg.hold_repeats < 1:
        raise ValueError(f"hold_repeats must be >= 1 (got {cfg.hold_repeats})")
    if cfg.predict_max < 1:
        raise ValueError(f"predict_max must be >= 1 (got {cfg.predict_max})")
    if cfg.setpoint_copies < 1:
        raise ValueError(f"setpoint_copies must be >= 1 (got {cfg.setpoint_copies})")
    if cfg.max_steps is not None and cfg.max_steps < 1:
        raise ValueError(f"max_steps must be >= 1 (got {cfg.max_steps})")
    from runway_rl.runtime.loop import NO_NEW_STATE

    if cfg.no_new_state not in NO_NEW_STATE:
        raise ValueError(f"no_new_state must be one of {list(NO_NEW_STATE)} "
                         f"(got {cfg.no_new_state!r})")
    if cfg.model not in ("kinematics", "dynamics"):
        raise ValueError(f"model must be kinematics or dynamics (got {cfg.model!r})")
    if cfg.rollout_budget is not None:
        _positive(cfg, "rollout_budget")
        if cfg.rollout_budget >= 0.5:
            # measured in real time against SITL: 0.4 left a tile at max_steps outdoors, 0.7
            # flew the quad off the area (RESULTS, "Session 20")
            raise ValueError(f"rollout_budget must be < 0.5 of a tick (got {cfg.rollout_budget}): "
                             "a later command reaches the vehicles after their next step")


def check_sitl(cfg) -> None:
    """One-line ValueError naming the first bad key of a SITL config."""
    for key in ("time_scale", "heartbeat_period", "hold_tau"):
        _positive(cfg, key)
    if cfg.duration is not None:
        _positive(cfg, "duration")
    if cfg.world < 0:
        raise ValueError(f"world must be >= 0 (got {cfg.world})")


ConfigStore.instance().store(name="base_guide", node=GuideConfig)
ConfigStore.instance().store(name="base_sitl", node=SitlConfig)
ConfigStore.instance().store(name="base_export", node=ExportConfig)
ConfigStore.instance().store(name="base_ensemble", node=EnsembleConfig)

__all__ = ["EnsembleConfig", "ExportConfig", "GuideConfig", "SitlConfig", "check_guide", "check_sitl"]
