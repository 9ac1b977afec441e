"""The one table formatter (Markdown, CSV) and the evaluation rows of ``eval.md``.

``markdown_table(columns, rows)`` / ``write_table`` serve every table of the project:
``eval.md`` (``python -m runway_rl.evaluate``), Table 1 (``reporting/table.py``) and the
baselines table (``benchmarks/baselines_table.py``). Cells are strings; ``num`` formats
numbers the same way everywhere ("—" for none, "∞" for never).

Columns of an evaluation row (``EVAL_COLUMNS``): the paper's (case, simulated time,
flight time, from ``reporting.paper``) beside ours (success, time, the lower bound and
the gap to it, speed, distance, tiles left, time off the area).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

EVAL_COLUMNS = ["case", "guidance", "mode", "failure", "success %", "time s",
                "paper sim time s", "paper exp time s", "lower bound s", "gap s", "speed m/s",
                "distance m", "tiles left", "off area s"]


def num(x, nd: int = 1) -> str:
    """A table cell: "—" for None, "∞" for inf, a float with ``nd`` decimals, else str."""
    if x is None:
        return "—"
    if isinstance(x, float):
        return "∞" if math.isinf(x) else f"{x:.{nd}f}"
    return str(x)


def markdown_table(columns: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A Markdown table (header, rule, one line per row), newline-terminated."""
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def write_table(columns: Sequence[str], rows: Sequence[Sequence[str]], stem: Path,
                csv_too: bool = True) -> list[Path]:
    """Write ``stem``.md (and ``stem``.csv); returns the paths written."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    md = stem.with_name(stem.name + ".md")
    md.write_text(markdown_table(columns, rows))
    if not csv_too:
        return [md]
    with open(stem.with_name(stem.name + ".csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        w.writerows(rows)
    return [md, stem.with_name(stem.name + ".csv")]


def failure_label(failure) -> str:
    if failure is None:
        return "none"
    if failure == "random":
        return "random"
    if failure[0] == "any":
        return f"any quad, any time in {failure[1]:g} s"
    return f"quad {failure[0]} at {failure[1]:g} s"


def eval_row(case: str, guidance: str, stats: dict, paper: tuple = (None, None)) -> list[str]:
    """One ``EVAL_COLUMNS`` row; paper = (simulated, experiment) times (s) from
    ``reporting.paper.paper_times``."""
    t, sd = stats.get("solve_time_mean"), stats.get("solve_time_std")
    time = "—" if t is None else f"{t:.1f} ± {sd:.1f}" if sd is not None else f"{t:.1f}"
    return [case, guidance, stats.get("dynamics", "—"), failure_label(stats.get("failure")),
            num(100 * stats["success_rate"], 0), time, num(paper[0]), num(paper[1]),
            num(stats.get("lower_bound_mean")), num(stats.get("gap_mean")),
            num(stats.get("mean_speed"), 2), num(stats.get("mean_distance")),
            num(stats.get("tiles_left_mean"), 2), num(stats.get("time_off_area_mean"))]


__all__ = ["EVAL_COLUMNS", "eval_row", "failure_label", "markdown_table", "num", "write_table"]
