"""Rebuild the paper's Table 1 from our runs: ``python -m runway_rl.reporting.table``.

Reads ``results/*/eval.json`` (or run dirs) and writes ``table1.md`` and ``table1.csv``
under ``--out``: for each trained case, success, mean solve time, speed and distance in
kinematics and dynamics evaluation (and with quad 0 failing at 20 s for multi-quad
cases), beside the paper's simulated time and the lower bound. Rows of the 2Q / 2QF models
without a failure are set beside the paper's 2QN row (its 2Q / 2QF numbers are flights
with a failure); the last column names the paper row.
"""

from __future__ import annotations

from pathlib import Path

from runway_rl.cli import ArgumentParser, run_argparse
from runway_rl.reporting.paper import TABLE1, paper_row
from runway_rl.reporting.records import read_json
from runway_rl.reporting.tables import num, write_table

MODES = (("kinematics", "kinematics"), ("dynamics", "dynamics"),
         ("kinematics_failure_random", "kinematics, random failures as in training"),
         ("dynamics_failure_random", "dynamics, random failures as in training"),
         ("dynamics_failure_20s", "dynamics, quad 0 fails at 20 s"))
COLUMNS = ["case", "ours: mode", "success %", "time s", "speed m/s", "distance m",
           "lower bound s", "paper sim time s", "paper exp time s", "paper exp success %",
           "paper row"]


def rows_for(name: str, ev: dict) -> list[list[str]]:
    """Table 1 rows of experiment ``name`` from its eval.json ``ev``."""
    case = TABLE1.get(name, (name,))[0]
    out = []
    for key, label in MODES:
        s = ev.get("results", {}).get(key)
        if s is None:
            continue
        ref_case, sim, exp, exp_succ = TABLE1.get(paper_row(name, failure="failure" in key),
                                                  (None, None, None, None))
        out.append([case, label, num(100 * s["success_rate"], 0), num(s.get("solve_time_mean")),
                    num(s.get("mean_speed"), 2), num(s.get("mean_distance")),
                    num(s.get("lower_bound_mean")), num(sim), num(exp), num(exp_succ),
                    ref_case or "—"])
    return out


def collect(results: Path) -> list[list[str]]:
    """Rows of every ``results/NAME/eval.json`` (and ``results/NAME/<seed>/eval.json``)."""
    rows = []
    for ev_file in sorted(results.glob("*/eval.json")) + sorted(results.glob("*/*/eval.json")):
        top = ev_file.parent.parent == results
        rows += rows_for(ev_file.parent.name if top else ev_file.parent.parent.name,
                         read_json(ev_file))
    return rows


def main(argv=None) -> None:
    ap = ArgumentParser(description="Rebuild Table 1 from results/")
    ap.add_argument("--results", type=Path, default=Path("results"))
    ap.add_argument("--out", type=Path, default=Path("figures"))
    args = ap.parse_args(argv)
    rows = collect(args.results)
    if not rows:
        ap.exit(2, f"error: no eval.json under {args.results}/*/ — train and export a run "
                   "first\n")
    paths = write_table(COLUMNS, rows, args.out / "table1")
    for p in paths:
        print(p)
    print(paths[0].read_text())


if __name__ == "__main__":
    run_argparse(main)  # a bad argument or input: one line on stderr, exit status 2
