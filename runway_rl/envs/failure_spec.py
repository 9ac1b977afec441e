"""The failure spec of the CLIs, the configs and the evaluation: None (no failure), "random"
(drawn as in training), "anyT" (e.g. "any60": one quad, chosen uniformly, fails at a time
uniform in [0, T s)) or (agent index, time s). ``parse_failure`` is its one parser; plain
Python, so a config's failure is checked before torch loads.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from runway_rl.envs.config import RunwayConfig

_SPECS = "None, 'random', 'anyT' (T s, e.g. 'any60') or (agent, time_s)"


def parse_failure(failure: Any, cfg: RunwayConfig):
    """Normalise a failure spec: None, "random", ("any", T s) or (agent index, time s)."""
    if failure is None or (isinstance(failure, str) and failure.lower() in ("none", "null")):
        return None
    if (isinstance(failure, (tuple, list)) and len(failure) == 2
            and isinstance(failure[0], str) and failure[0] == "any"):
        failure = f"any{failure[1]}"  # already parsed: ("any", T)
    if isinstance(failure, str):
        if failure == "random":
            return "random"
        if failure.startswith("any"):
            try:
                window = float(failure[3:])
            except ValueError:
                window = float("nan")
            if not (window >= cfg.dt and window < float("inf")):
                raise ValueError(f"failure {failure!r}: the window after 'any' must be a "
                                 f"time in s >= dt = {cfg.dt:g} (e.g. 'any60')")
            if cfg.n_agents < 2:
                raise ValueError("a failure needs n_agents >= 2 (the only quad would be lost)")
            return "any", window
        raise ValueError(f"failure must be {_SPECS}, got {failure!r}")
    if not isinstance(failure, Sequence) and not hasattr(failure, "__len__"):
        raise ValueError(f"failure must be {_SPECS}, got {failure!r}")
    items = list(failure)
    if len(items) != 2:
        raise ValueError(f"failure must be (agent, time_s), got {failure!r}")
    agent, t = items
    if float(agent) != int(agent) or not 0 <= int(agent) < cfg.n_agents:
        raise ValueError(f"failure agent must be an index in [0, {cfg.n_agents}), got {agent!r}")
    if cfg.n_agents < 2:
        raise ValueError("a failure needs n_agents >= 2 (the only quad would be lost)")
    if not float(t) >= 0:
        raise ValueError(f"failure time must be >= 0 s, got {t!r}")
    return int(agent), float(t)


__all__ = ["parse_failure"]
