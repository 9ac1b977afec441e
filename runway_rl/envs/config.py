"""Configuration of the runway inspection task (SI units); presets come from ``conf/env/``.

`RunwayConfig(**cfg.env)` builds from the Hydra ``env`` node. Every field is
validated in ``__post_init__``; a bad value raises ``ValueError`` naming the field.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

SHAPES = ("rect", "C", "L")
DYNAMICS = ("kinematics", "dynamics")


@dataclass
class RunwayConfig:
    """One inspection task.

    Geometry: the area is ``length`` x ``width`` m centred at the origin, x along the
    length, split into ``tiles_long`` x ``tiles_wide`` tiles; ``shape`` keeps a subset
    of them ("rect", "C", "L", or an explicit boolean mask [tiles_long, tiles_wide]).
    """

    length: float = 4.0  # m, along x
    width: float = 4.0  # m, along y
    tiles_long: int = 8
    tiles_wide: int = 4
    shape: Any = "rect"  # "rect" | "C" | "L" | nested list of bools [tiles_long][tiles_wide]
    n_agents: int = 1
    dt: float = 0.2  # s
    max_steps: int = 300
    accel_max: float = 2.0  # m/s², per axis
    vel_max: float = 4.0  # m/s, per axis
    delay_steps: int = 3  # D: the applied acceleration is the one commanded D steps earlier
    action_history: bool = True  # append own last D commands to the observation
    others_history: bool = False  # and the other quads' (needs action_history; see observation)
    dynamics: str = "kinematics"  # "kinematics" (ideal) | "dynamics" (point mass + I-controller)
    mass: float = 0.5  # kg
    k_i: float = 0.5  # integral gain of the acceleration controller (diag)
    zero_overspeed_command: bool = True  # authors' rule in dynamics mode
    proximity_c1: float = 1.0
    proximity_c2: float = 0.43  # m
    offrunway_penalty: float = 0.0  # per step, per quad off the area
    failure_prob: float = 0.0  # probability that one quad fails in an episode (Q > 1)
    failure_window: float = 30.0  # s, failure time drawn uniformly in [0, window)
    park_offset: float = 1.0  # m: failed quads are parked this far outside the lower corner
    init_extent: float = 2.0 / 3.0  # initial positions uniform in ±init_extent·(L, W)

    def __post_init__(self) -> None:
        def need(cond: bool, name: str, what: str) -> None:
            if not cond:
                raise ValueError(
                    f"RunwayConfig.{name} {what} (got {getattr(self, name)!r})"
                )

        def number(v) -> bool:
            return isinstance(v, (int, float)) and not isinstance(v, bool)

        def integer(v) -> bool:
            return isinstance(v, int) and not isinstance(v, bool)

        for name in ("length", "width", "dt", "accel_max", "vel_max", "mass"):
            v = getattr(self, name)
            need(number(v) and math.isfinite(v) and v > 0, name, "must be a finite number > 0")
        for name in ("tiles_long", "tiles_wide", "n_agents", "max_steps"):
            need(integer(getattr(self, name)) and getattr(self, name) >= 1, name,
                 "must be an integer >= 1")
        need(integer(self.delay_steps) and self.delay_steps >= 0, "delay_steps",
             "must be an integer >= 0")
        need(self.dynamics in DYNAMICS, "dynamics", f"must be one of {DYNAMICS}")
        need(number(self.park_offset) and math.isfinite(self.park_offset)
             and self.park_offset > 0, "park_offset",
             "must be a finite number > 0 (failed quads are parked outside the area)")
        for name in ("k_i", "proximity_c1", "offrunway_penalty", "failure_window",
                     "init_extent"):
            v = getattr(self, name)
            need(number(v) and math.isfinite(v) and v >= 0, name, "must be a finite number >= 0")
        need(number(self.proximity_c2) and self.proximity_c2 > 0, "proximity_c2", "must be > 0")
        need(number(self.failure_prob) and 0.0 <= self.failure_prob <= 1.0, "failure_prob",
             "must lie in [0, 1]")
        for name in ("action_history", "others_history", "zero_overspeed_command"):
            need(isinstance(getattr(self, name), bool), name, "must be a bool")
        need(self.action_history or not self.others_history, "others_history",
             "needs action_history=true (the others' commands follow the own ones)")
        self.tile_mask()  # validates `shape`

    # ----------------------------------------------------------------- geometry
    @property
    def tile_size(self) -> tuple[float, float]:
        """(tile length along x, tile width along y) in m."""
        return self.length / self.tiles_long, self.width / self.tiles_wide

    @property
    def n_tiles(self) -> int:
        """Number of tiles that exist (inside the mask)."""
        return sum(sum(row) for row in self.tile_mask())

    def tile_mask(self) -> list[list[bool]]:
        """Boolean mask [tiles_long][tiles_wide]: which tiles exist."""
        from runway_rl.envs.geometry import shape_mask

        try:
            mask = shape_mask(self.shape, self.tiles_long, self.tiles_wide)
        except ValueError as err:
            raise ValueError(f"RunwayConfig.shape {err}") from None
        return mask

    def replace(self, **changes: Any) -> RunwayConfig:
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def preset(name: str, **overrides: Any) -> RunwayConfig:
    """The env-level defaults of ``conf/env/NAME.yaml`` ("indoor", "outdoor"), or an
    experiment's env (``conf/experiment/NAME.yaml``, e.g. "grid9x"), with field overrides.

    Read from the Hydra config (``runway_rl.experiments``): the numbers live only there.
    """
    from runway_rl.experiments import env_preset

    return env_preset(name, **overrides)


__all__ = ["DYNAMICS", "SHAPES", "RunwayConfig", "preset"]
