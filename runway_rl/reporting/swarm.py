"""The swarm study: ``swarm_size.{png,pdf}``, ``swarm_pattern.{png,pdf}``, ``swarm_sweep.md``.

* ``swarm_size``: success and solve time (dynamics, no failure) vs the number of quads Q
  — learned (Q = 2: ``outdoor2qn``, else ``outdoor2q`` flown without a failure; 3, 5, 8,
  12: ``swarm*``), planner and greedy on the same worlds, the lower bound. Built when a
  swarm (Q >= 3) has a result; the baselines of a Q with no result fly the experiment's.
* ``swarm_pattern``: the largest swarm with a trained policy, learned above and planner
  below (world 0 of the evaluation worlds, dynamics), titled with the degenerate-sweep
  metrics of ``coverage_pattern`` over ``n_worlds`` worlds;
* ``swarm_sweep.md``: those metrics for every swarm with a policy, learned and planner.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from runway_rl.reporting.baselines import Baselines, stat
from runway_rl.reporting.coverage_pattern import flight_metrics, is_degenerate_sweep
from runway_rl.reporting.grid_size import learned_stat
from runway_rl.reporting.save import save_figure
from runway_rl.reporting.studies import SWARMS, as_float, note, result_runs
from runway_rl.reporting.tables import num, write_table

MODE = "dynamics"
SWEEP_COLUMNS = ["result", "guidance", "quads", "worlds", "along share", "column share",
                 "row share", "overlap (quads per column)", "degenerate sweep"]


def swarm_names(results: Path) -> dict[int, str | None]:
    """Q → the result name used for it (the first of ``SWARMS[Q]`` present) or None."""
    return {q: next((n for n in names if result_runs(results, n)), None)
            for q, names in SWARMS.items()}


def swarm_size_figure(results: Path, out: Path, baselines: Baselines) -> list[Path]:
    """Write ``out/swarm_size.{png,pdf}``; [] and a note when no swarm has a result."""
    names = swarm_names(results)
    if not any(names[q] for q in names if q > 2):
        swarms = ",".join(n for q, (n, *_) in SWARMS.items() if q > 2)
        note("swarm_size", f"no result in {results}/{{{swarms}}}")
        return []
    qs = list(names)
    fig, (ax_s, ax_t) = plt.subplots(1, 2, figsize=(10, 3.6))
    learned = [result_runs(results, names[q]) if names[q] else [] for q in qs]
    ax_s.plot(qs, [100 * learned_stat(r, MODE, "success_rate") for r in learned], "o-",
              color="C0", label="learned")
    ax_t.plot(qs, [learned_stat(r, MODE, "solve_time_mean") for r in learned], "o-",
              color="C0", label="learned")
    base = [baselines.of(results, names[q] or SWARMS[q][0], ("planner", "greedy"), [MODE])
            for q in qs]
    for g, color in (("planner", "C1"), ("greedy", "C3")):
        ax_s.plot(qs, [_pct(stat(b, g, MODE, "success_rate")) for b in base], "s--",
                  color=color, label=g)
        ax_t.plot(qs, [as_float(stat(b, g, MODE, "solve_time_mean")) for b in base], "s--",
                  color=color, label=g)
    ax_t.plot(qs, [as_float(stat(b, "planner", MODE, "lower_bound_mean")) for b in base], ".:",
              color="grey", label="lower bound")
    for ax, title in ((ax_s, "success rate (%)"), (ax_t, "solve time (s)")):
        ax.set_xticks(qs)
        ax.set_xlabel("quads Q")
        ax.set_title(f"{title}, {MODE}, no failure")
        ax.legend(fontsize=7)
    ax_s.set_ylim(-5, 105)
    ax_t.set_ylim(bottom=0)
    fig.tight_layout()
    return save_figure(fig, out / "swarm_size")


def swarm_pattern(results: Path, out: Path, n_worlds: int = 8) -> list[Path]:
    """Write ``out/swarm_pattern.{png,pdf}`` and ``out/swarm_sweep.md|csv``; [] and a note
    when no swarm (Q >= 3) has a trained policy."""
    from runway_rl.evaluation.initial_conditions import initial_positions
    from runway_rl.guidance import make_guidance
    from runway_rl.reporting.figures import eval_seed
    from runway_rl.reporting.record import record_flight
    from runway_rl.reporting.trajectories import draw_flight
    from runway_rl.training.artifacts import load_policy

    with_policy = [(q, n) for q, n in swarm_names(results).items() if q > 2 and n
                   and (result_runs(results, n)[0] / "policy.pt").is_file()]
    if not with_policy:
        note("swarm_pattern", f"no trained swarm policy in {results}/swarm*")
        return []
    rows, flights = [], {}
    for _, name in with_policy:
        actor, env_cfg = load_policy(result_runs(results, name)[0])
        env_cfg = env_cfg.replace(dynamics="dynamics")
        start = initial_positions(env_cfg, n_worlds, eval_seed())
        for g, guide in (("learned", actor), ("planner", make_guidance("planner", env_cfg))):
            fl = record_flight(env_cfg, guide, start)
            m = flight_metrics(fl)
            flights[name, g] = (fl, m)
            rows.append([name, g, str(m["n_agents"]), str(m["n_worlds"]),
                         num(m["along_share"], 2), num(m["column_share"], 2),
                         num(m["row_share"], 2), num(m["overlap"], 2),
                         "yes" if is_degenerate_sweep(m) else "no"])
    paths = write_table(SWEEP_COLUMNS, rows, out / "swarm_sweep")
    largest = with_policy[-1][1]
    fig, axes = plt.subplots(2, 1, figsize=(9, 7))
    for ax, g in zip(axes, ("learned", "planner")):
        fl, m = flights[largest, g]
        draw_flight(ax, fl, 0)
        done = float(fl.done_time[0])
        ax.set_title(f"{largest}: {g} — " + ("not solved" if math.isnan(done) else
                                              f"solved in {done:.1f} s")
                     + f"; along {m['along_share']:.2f}, columns {m['column_share']:.2f}"
                     f" per quad ({m['n_worlds']} worlds)", fontsize=9)
        ax.legend(fontsize=6, loc="upper right", ncol=2)
    fig.tight_layout()
    return paths + save_figure(fig, out / "swarm_pattern")


def _pct(v) -> float:
    return math.nan if v is None else 100 * float(v)


__all__ = ["SWEEP_COLUMNS", "swarm_names", "swarm_pattern", "swarm_size_figure"]
