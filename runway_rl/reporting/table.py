"""Rebuild the paper's Table 1 from our runs: ``python -m runway_rl.reporting.table``.

Reads ``results/*/eval.json`` (or run dirs) and writes ``table1.md`` and ``table1.csv``
under ``--out``: every row of the paper's Table 1 in its order, each beside ours — for
every trained result set beside that row, its success, mean solve time, speed and
distance in kinematics and dynamics evaluation (and with failures for multi-quad
cases), the lower bound, and the planner's numbers on the same worlds and mode. Rows of
the 2Q / 2QF models without a failure are set beside the paper's 2QN row (its 2Q / 2QF
numbers are flights with a failure). A paper row with no trained result gets one row,
"not trained", with the planner's numbers in the paper's condition (dynamics; quad 0
failing at 20 s for 2Q / 2QF) on the experiment's worlds; the zigzag row is our zigzag on
outdoor 1Q. Results no paper row compares with (swarms, delays) follow at the end.
Planner numbers a result's eval.json lacks are computed and cached under ``--cache``
(``reporting.baselines``), never written into results/.
"""

from __future__ import annotations

from pathlib import Path

from runway_rl.cli import ArgumentParser, run_argparse
from runway_rl.reporting.baselines import DEFAULT_CACHE, Baselines
from runway_rl.reporting.paper import TABLE1, paper_row
from runway_rl.reporting.records import read_json
from runway_rl.reporting.tables import num, write_table

MODES = (("kinematics", "kinematics"), ("dynamics", "dynamics"),
         ("kinematics_failure_random", "kinematics, random failures as in training"),
         ("dynamics_failure_random", "dynamics, random failures as in training"),
         ("dynamics_failure_any60s", "dynamics, a failure in every world (any quad, first 60 s)"),
         ("dynamics_failure_20s", "dynamics, quad 0 fails at 20 s"),
         ("dynamics_failure_10s", "dynamics, quad 0 fails at 10 s"))
MODE_LABEL = dict(MODES)
COLUMNS = ["paper row", "ours", "mode", "success %", "time s", "speed m/s", "distance m",
           "lower bound s", "planner success %", "planner time s", "paper sim time s",
           "paper exp time s", "paper exp success %"]
# the mode of a paper row with no trained result: the paper's flights
PAPER_MODE = {"outdoor2q": "dynamics_failure_20s", "outdoor2qf": "dynamics_failure_20s"}
ZIGZAG_ROW = "zigzag_outdoor1q"


def result_files(results: Path) -> list[tuple[str, Path]]:
    """(experiment name, run dir) of every ``results/NAME/eval.json`` (and
    ``results/NAME/<seed>/eval.json``)."""
    out = []
    for ev_file in sorted(results.glob("*/eval.json")) + sorted(results.glob("*/*/eval.json")):
        top = ev_file.parent.parent == results
        out.append((ev_file.parent.name if top else ev_file.parent.parent.name, ev_file.parent))
    return out


def row(paper_key: str | None, ours: str, mode: str, s: dict | None, planner: dict) -> list:
    """One ``COLUMNS`` row: ``s`` our statistics (None: not trained), ``planner`` the
    planner's in the same mode ({} when it has none, {"error": ...} when it failed)."""
    s = s or {}
    label, sim, exp, exp_succ = TABLE1.get(paper_key, (paper_key or "—", None, None, None))
    succ = s.get("success_rate")
    p_succ = planner.get("success_rate")
    return [label, ours, MODE_LABEL.get(mode, mode), num(None if succ is None else 100 * succ, 0),
            num(s.get("solve_time_mean")), num(s.get("mean_speed"), 2),
            num(s.get("mean_distance")),
            num(s.get("lower_bound_mean", planner.get("lower_bound_mean"))),
            "error" if "error" in planner else num(None if p_succ is None else 100 * p_succ, 0),
            "error" if "error" in planner else num(planner.get("solve_time_mean")),
            num(sim), num(exp), num(exp_succ)]


def _planner(b: dict, mode: str) -> dict:
    p = b.get("planner") or {}
    return p if "error" in p else p.get(mode) or {}


def collect(results: Path, source: Baselines | None = None) -> list[list[str]]:
    """Every paper row (``TABLE1`` order) with ours and the planner's beside it, then the
    results no paper row compares with."""
    source = source or Baselines()
    by_row: dict[str, list] = {k: [] for k in TABLE1}
    extra = []
    for name, run in result_files(results):
        ev = read_json(run / "eval.json").get("results", {})
        modes = [m for m, _ in MODES if m in ev]
        base = source.of_run(run, ("planner",), modes)
        label = name if run.parent == results else f"{name}/{run.name}"
        for m in modes:
            key = paper_row(name, failure="failure" in m)
            line = row(key if key in TABLE1 else None, f"{label} (learned)", m, ev[m],
                       _planner(base, m))
            (by_row[key] if key in TABLE1 else extra).append(line)
    # the zigzag row: our zigzag on outdoor 1Q, on the learned result's worlds when it exists
    case = ZIGZAG_ROW.removeprefix("zigzag_")
    zz_modes = ("kinematics", "dynamics")
    zz = source.of(results, case, ("zigzag", "planner"), zz_modes)
    for m in zz_modes:
        z = zz.get("zigzag") or {}
        by_row[ZIGZAG_ROW].append(row(ZIGZAG_ROW, f"{case} (zigzag)", m,
                                      z if "error" in z else z.get(m), _planner(zz, m)))
    for key, lines in by_row.items():
        if not lines:  # not trained: the planner in the paper's condition
            mode = PAPER_MODE.get(key, "dynamics")
            base = source.of_experiment(key, ("planner",), [mode])
            lines.append(row(key, f"{key} (not trained)", mode, None, _planner(base, mode)))
    return [line for lines in by_row.values() for line in lines] + extra


def main(argv=None) -> None:
    ap = ArgumentParser(description="Rebuild Table 1 from results/")
    ap.add_argument("--results", type=Path, default=Path("results"))
    ap.add_argument("--out", type=Path, default=Path("figures"))
    ap.add_argument("--cache", type=Path, default=DEFAULT_CACHE,
                    help="where baseline numbers missing from results are cached")
    args = ap.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    rows = collect(args.results, Baselines(args.cache))
    paths = write_table(COLUMNS, rows, args.out / "table1")
    for p in paths:
        print(p)
    print(paths[0].read_text())


if __name__ == "__main__":
    run_argparse(main)  # a bad argument or input: one line on stderr, exit status 2
