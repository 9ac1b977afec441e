"""The ablation studies (issue 13): which ``results/NAME`` each study figure reads.

One place for the result names; ``sweeps/sweep/*.yaml`` export to the same names
(``tests/test_reporting_sweeps.py`` checks it):

* grid size — ``outdoor2q`` (8x4), ``grid4x`` (16x8), ``grid9x`` (24x12);
* delay — ``delay_d{D}_hist`` / ``delay_d{D}_nohist``, D in ``DELAY_STEPS``: the delay
  experiment with and without the action history in the observation
  (``+sweep=delay`` with ``sweeps/history/{hist,nohist}.yaml``);
* swarm size — Q = 2: ``outdoor2qn``, else ``outdoor2q`` flown without a failure;
  ``swarm3``, ``swarm5``, ``swarm8``, ``swarm12``;
* shapes and penalty — ``shape_c``, ``shape_l``, ``outdoor2qep``.

A result is ``results/NAME/eval.json``, or one ``results/NAME/<seed dir>/eval.json`` per
seed; the figures average the seeds' numbers.
"""

from __future__ import annotations

import math
from pathlib import Path

GRID_SIZES = ("outdoor2q", "grid4x", "grid9x")
DELAY_STEPS = (0, 1, 3, 5)
SWARMS = {2: ("outdoor2qn", "outdoor2q"), 3: ("swarm3",), 5: ("swarm5",), 8: ("swarm8",),
          12: ("swarm12",)}  # Q: result names, the first present is used
SHAPES = ("shape_c", "shape_l", "outdoor2qep")


def delay_result(delay_steps: int, history: bool) -> str:
    """``delay_d{D}_hist`` (action history in the observation) or ``delay_d{D}_nohist``."""
    return f"delay_d{delay_steps}_{'hist' if history else 'nohist'}"


def delay_results() -> list[str]:
    """Every delay result name, with history first: 2 x len(DELAY_STEPS)."""
    return [delay_result(d, h) for h in (True, False) for d in DELAY_STEPS]


def result_runs(results: Path, name: str) -> list[Path]:
    """Run dirs of ``results/NAME`` holding an eval.json: itself, else its seed dirs."""
    d = Path(results) / name
    if (d / "eval.json").is_file():
        return [d]
    return sorted(s for s in d.glob("*") if (s / "eval.json").is_file()) if d.is_dir() else []


def mean_of(values) -> float:
    """Mean of the numbers in ``values`` that are not None / NaN; NaN when none."""
    xs = [float(v) for v in values if v is not None and not math.isnan(float(v))]
    return sum(xs) / len(xs) if xs else math.nan


def as_float(v) -> float:
    """A number to plot: None (missing) becomes NaN, a gap in the line."""
    return math.nan if v is None else float(v)


def note(figure: str, why: str) -> None:
    """The one-line note of a figure that is not built."""
    print(f"skipped {figure}: {why}")


__all__ = ["DELAY_STEPS", "GRID_SIZES", "SHAPES", "SWARMS", "as_float", "delay_result", "delay_results",
           "mean_of", "note", "result_runs"]
