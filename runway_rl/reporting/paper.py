"""The paper's reported numbers (Hovell, Ulrich et al. 2022; ``docs/paper.md``), keyed by
our experiment names, and the coverage-time reference points computed for this project.
Times in s (simulation / flight experiment), success in %."""

from __future__ import annotations

TABLE1 = {
    # name: (case, sim time s, experiment time s, experiment success %)
    "indoor1q": ("indoor 1Q", 14.0, 21.2, 90),
    "indoor2q": ("indoor 2QN", 11.0, 15.7, 100),
    "outdoor1q": ("outdoor 1Q", 63.6, 76.6, 100),
    "zigzag_outdoor1q": ("outdoor zigzag 1Q", None, 88.8, 100),
    "outdoor2qn": ("outdoor 2QN (no failure)", 38.5, 56.5, 100),
    "outdoor2q": ("outdoor 2Q (failure-tolerant)", 44.7, 70.0, 100),
    "outdoor2qf": ("outdoor 2QF (failure-intolerant)", float("inf"), float("inf"), 0),
    "grid4x": ("2Q 4x grid", 157.0, 248.0, 100),
    "grid9x": ("2Q 9x grid", 281.0, 528.0, 100),
    "shape_c": ("2Q C-shape", 27.6, 51.9, 100),
    "shape_l": ("2Q L-shape", 25.6, 42.0, 100),
    "outdoor2qep": ("2QEP", 38.8, 47.7, 100),
}

# docs/paper.md: training success rates (%) of the grid-size study (two fault-tolerant quads)
TRAINING_SUCCESS = {"outdoor2q": 97, "grid4x": 80, "grid9x": 34}

# the paper's 2Q / 2QF numbers are flights in which a quad fails: without a failure the
# same models compare with its failure-free 2QN row
NO_FAILURE_ROW = {"outdoor2q": "outdoor2qn", "outdoor2qf": "outdoor2qn"}

# docs/paper.md "Coverage-time reference points" (one quad at rest, no failure):
# (label, experiment, start as fractions of (L/2, W/2), achievable s without delay / D = 3)
REFERENCE_POINTS = [
    ("outdoor 1Q, corner", "outdoor1q", [[-1.0, -1.0]], (25.6, 26.2)),
    ("outdoor 1Q, centre", "outdoor1q", [[0.0, 0.0]], (34.4, 35.0)),
    ("indoor 1Q, corner", "indoor1q", [[-1.0, -1.0]], (9.0, 9.6)),
    ("indoor 1Q, centre", "indoor1q", [[0.0, 0.0]], (9.4, 10.0)),
]


def paper_row(case: str, guidance: str = "learned", failure: bool = False) -> str:
    """The TABLE1 key an evaluation of ``case`` by ``guidance`` (with or without a failure)
    is set beside: the paper's zigzag row where it has one, the 2QN row for the 2Q / 2QF
    models flown without a failure, else ``case`` itself (which may have no row)."""
    if guidance == "zigzag" and f"zigzag_{case}" in TABLE1:
        return f"zigzag_{case}"
    return case if failure else NO_FAILURE_ROW.get(case, case)


def paper_times(key: str | None) -> tuple:
    """The paper's (simulated, flight experiment) solve times (s) of a TABLE1 key."""
    entry = TABLE1.get(key) if key else None
    return (entry[1], entry[2]) if entry else (None, None)


__all__ = ["NO_FAILURE_ROW", "REFERENCE_POINTS", "TABLE1", "TRAINING_SUCCESS", "paper_row",
           "paper_times"]
