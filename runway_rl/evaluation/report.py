"""Evaluation results as JSON and as a Markdown table in the shape of the paper's Table 1.

Columns: the paper's (case, simulated time, success) and ours (speed, distance, tiles
left, time off the area, the lower bound and the gap to it). The paper's numbers come
from ``runway_rl.paper.TABLE1``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from runway_rl.paper import TABLE1

COLUMNS = ["case", "guidance", "mode", "failure", "success %", "time s", "paper sim time s",
           "paper exp time s", "lower bound s", "gap s", "speed m/s", "distance m", "tiles left",
           "off area s"]


def clean(obj: Any) -> Any:
    """A copy with NaN / inf floats replaced by None (strict JSON)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [clean(v) for v in obj]
    return obj


def write_json(path: Path, obj: Any) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(clean(obj), indent=2, sort_keys=True, allow_nan=False) + "\n")
    return path


def _num(x, nd: int = 1) -> str:
    if x is None:
        return "—"
    if isinstance(x, float) and math.isinf(x):
        return "∞"
    return f"{x:.{nd}f}"


def failure_label(failure) -> str:
    if failure is None:
        return "none"
    if failure == "random":
        return "random"
    return f"quad {failure[0]} at {failure[1]:g} s"


def paper_times(case: str | None) -> tuple:
    """The paper's (simulated, flight experiment) solve times (s) of a TABLE1 case name."""
    entry = TABLE1.get(case) if case else None
    return (entry[1], entry[2]) if entry else (None, None)


def table_row(case: str, guidance: str, stats: dict, paper: tuple = (None, None)) -> list[str]:
    """One Markdown row; paper = (simulated, experiment) times from ``paper_times``."""
    t, sd = stats.get("solve_time_mean"), stats.get("solve_time_std")
    time = "—" if t is None else f"{t:.1f} ± {sd:.1f}" if sd is not None else f"{t:.1f}"
    return [case, guidance, stats.get("dynamics", "—"), failure_label(stats.get("failure")),
            _num(100 * stats["success_rate"], 0), time, _num(paper[0]), _num(paper[1]),
            _num(stats.get("lower_bound_mean")), _num(stats.get("gap_mean")),
            _num(stats.get("mean_speed"), 2), _num(stats.get("mean_distance")),
            _num(stats.get("tiles_left_mean"), 2), _num(stats.get("time_off_area_mean"))]


def markdown_table(rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


__all__ = [
    "COLUMNS",
    "clean",
    "failure_label",
    "markdown_table",
    "paper_times",
    "table_row",
    "write_json",
]
