"""Rebuild the paper's Table 1 from our runs: ``python -m runway_rl.table``.

Reads ``results/*/eval.json`` (or run dirs) and writes ``table1.md`` and ``table1.csv``
under ``--out``: for each trained case, success, mean solve time, speed and distance in
kinematics and dynamics evaluation (and with quad 0 failing at 20 s for multi-quad
cases), beside the paper's simulated time and the lower bound. Rows of the 2Q / 2QF models
without a failure are set beside the paper's 2QN row (its 2Q / 2QF numbers are flights
with a failure); the last column names the paper row.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

from runway_rl.paper import TABLE1, paper_row

MODES = (("kinematics", "kinematics"), ("dynamics", "dynamics"),
         ("kinematics_failure_random", "kinematics, random failures as in training"),
         ("dynamics_failure_random", "dynamics, random failures as in training"),
         ("dynamics_failure_20s", "dynamics, quad 0 fails at 20 s"))
COLUMNS = ["case", "ours: mode", "success %", "time s", "speed m/s", "distance m",
           "lower bound s", "paper sim time s", "paper exp time s", "paper exp success %",
           "paper row"]


def _f(x, nd=1):
    if x is None:
        return "—"
    if isinstance(x, float) and x == float("inf"):
        return "∞"
    return f"{x:.{nd}f}" if isinstance(x, float) else str(x)


def rows_for(name: str, ev: dict) -> list[list[str]]:
    case = TABLE1.get(name, (name,))[0]
    out = []
    for key, label in MODES:
        s = ev.get("results", {}).get(key)
        if s is None:
            continue
        ref_case, sim, exp, exp_succ = TABLE1.get(paper_row(name, failure="failure" in key),
                                                  (None, None, None, None))
        out.append([case, label, _f(100 * s["success_rate"], 0), _f(s.get("solve_time_mean")),
                    _f(s.get("mean_speed"), 2), _f(s.get("mean_distance")),
                    _f(s.get("lower_bound_mean")), _f(sim), _f(exp), _f(exp_succ),
                    ref_case or "—"])
    return out


def collect(results: Path) -> list[list[str]]:
    rows = []
    for ev_file in sorted(results.glob("*/eval.json")) + sorted(results.glob("*/*/eval.json")):
        name = ev_file.parent.name if ev_file.parent.parent == results else ev_file.parent.parent.name
        rows += rows_for(name, json.loads(ev_file.read_text()))
    return rows


def write_table(rows: list[list[str]], out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    md = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    md += ["| " + " | ".join(r) + " |" for r in rows]
    (out / "table1.md").write_text("\n".join(md) + "\n")
    with open(out / "table1.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        w.writerows(rows)
    return [out / "table1.md", out / "table1.csv"]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description="Rebuild Table 1 from results/")
    ap.add_argument("--results", type=Path, default=Path("results"))
    ap.add_argument("--out", type=Path, default=Path("figures"))
    args = ap.parse_args(argv)
    rows = collect(args.results)
    if not rows:
        raise SystemExit(f"no eval.json under {args.results}/*/ — train and export a run first")
    for p in write_table(rows, args.out):
        print(p)
    print((args.out / "table1.md").read_text())


if __name__ == "__main__":
    main()
