"""Success and solve time vs grid size: ``grid_size.{png,pdf}``.

x: the number of tiles of ``results/{outdoor2q, grid4x, grid9x}`` (8x4, 16x8, 24x12).
Lines: learned (mean over seeds), planner and zigzag on the same worlds, solid without a
failure and dashed with quad 0 failing at 20 s (``MODES``, dynamics evaluation); the
lower bound (no failure); the paper's simulated times (Table 1) and training success
rates (97 / 80 / 34 %, stars), and ours at the end of training (the smoothed last point of
the learning curve, failures as in training: hollow diamonds). Built when grid4x or
grid9x has a result; the baselines of a grid with no result fly the experiment's worlds.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import torch

from runway_rl.reporting.baselines import Baselines, stat
from runway_rl.reporting.paper import TABLE1, TRAINING_SUCCESS
from runway_rl.reporting.records import read_json
from runway_rl.reporting.save import save_figure
from runway_rl.reporting.smoothing import ema
from runway_rl.reporting.studies import GRID_SIZES, as_float, mean_of, note, result_runs
from runway_rl.training.artifacts import read_curve

MODES = (("dynamics", "no failure", "-", "o"),
         ("dynamics_failure_20s", "quad 0 fails at 20 s", "--", "^"))
GUIDES = (("learned", "C0"), ("planner", "C1"), ("zigzag", "C2"))


def learned_stat(runs: list[Path], mode: str, key: str) -> float:
    """Mean over the runs' eval.json ``results[mode][key]``; NaN when none has it."""
    return mean_of([(read_json(r / "eval.json").get("results", {}).get(mode) or {}).get(key)
                    for r in runs])


def training_success(runs: list[Path], weight: float = 0.9) -> float:
    """Success rate (0..1) at the end of training: the learning curve's last point,
    smoothed as the paper's curves (mean over the runs), from the evaluation after any
    pre-training on (the curve's last row at 0 updates: the untrained actor's row before
    DAgger would otherwise weigh on a curve of a few points); NaN without a curve."""
    last = []
    for r in runs:
        f = r / "learning_curve.csv"
        rows = read_curve(f) if f.is_file() else []
        start = max((i for i, row in enumerate(rows) if not row.get("updates")), default=0)
        ys = [row.get("success_rate") for row in rows[start:]]
        if any(y is not None for y in ys):
            last.append(float(ema([math.nan if y is None else y for y in ys], weight)[-1]))
    return mean_of(last)


def grid_size_figure(results: Path, out: Path, baselines: Baselines) -> list[Path]:
    """Write ``out/grid_size.{png,pdf}``; [] (and a note) when neither grid4x nor grid9x
    has a result."""
    runs = {n: result_runs(results, n) for n in GRID_SIZES}
    if not any(runs[n] for n in GRID_SIZES[1:]):
        note("grid_size", f"no result in {results}/{{{','.join(GRID_SIZES[1:])}}}")
        return []
    tasks = {n: baselines.task(results, n) for n in GRID_SIZES}
    x = [int(torch.tensor(tasks[n].tile_mask()).sum()) for n in GRID_SIZES]
    ticks = [f"{tasks[n].tiles_long}x{tasks[n].tiles_wide}\n({x[i]})"
             for i, n in enumerate(GRID_SIZES)]
    base = {n: baselines.of(results, n, ("planner", "zigzag"), [m for m, *_ in MODES])
            for n in GRID_SIZES}
    fig, (ax_s, ax_t) = plt.subplots(1, 2, figsize=(10, 3.8))
    for mode, label, ls, marker in MODES:
        for g, color in GUIDES:
            if g == "learned":
                succ = [learned_stat(runs[n], mode, "success_rate") for n in GRID_SIZES]
                time = [learned_stat(runs[n], mode, "solve_time_mean") for n in GRID_SIZES]
            else:
                succ = [as_float(stat(base[n], g, mode, "success_rate")) for n in GRID_SIZES]
                time = [as_float(stat(base[n], g, mode, "solve_time_mean")) for n in GRID_SIZES]
            kw = {"color": color, "ls": ls, "marker": marker, "label": f"{g}, {label}",
                  "mfc": "none" if ls == "--" else color}
            ax_s.plot(x, [100 * s for s in succ], **kw)
            ax_t.plot(x, time, **kw)
    bound = [as_float(stat(base[n], "planner", "dynamics", "lower_bound_mean")) for n in GRID_SIZES]
    ax_t.plot(x, bound, color="grey", ls=":", marker=".", label="lower bound")
    ax_t.plot(x, [TABLE1[n][1] for n in GRID_SIZES], "k*", ms=10, ls="none",
              label="paper (simulated)")
    ax_s.plot(x, [TRAINING_SUCCESS[n] for n in GRID_SIZES], "k*", ms=10, ls="none",
              label="paper (training success)")
    ax_s.plot(x, [100 * training_success(runs[n]) for n in GRID_SIZES], "D", mfc="none",
              color="C0", ms=9, ls="none", label="learned (end of training)")
    for ax, title in ((ax_s, "success rate (%)"), (ax_t, "solve time (s)")):
        ax.set_xticks(x, ticks)
        ax.set_xlabel("grid (number of tiles)")
        ax.set_title(title)
    ax_s.set_ylim(-5, 105)
    ax_t.set_ylim(bottom=0)
    handles = {}
    for ax in (ax_s, ax_t):
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    fig.tight_layout(rect=(0, 0.16, 1, 1))
    fig.legend(handles.values(), handles.keys(), loc="lower center", ncol=4, fontsize=7,
               frameon=False)
    return save_figure(fig, out / "grid_size")


__all__ = ["MODES", "grid_size_figure", "learned_stat", "training_success"]
