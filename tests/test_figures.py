"""Figures, table, animation and the evaluate CLI from the exported shared tiny run
(the ``results/outdoor2q`` of ``tiny_run``; no retraining)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, cli_env

from runway_rl.reporting.smoothing import ema


@pytest.fixture(scope="module")
def results(tiny_run) -> Path:
    """The shared tiny run's export: results/outdoor2q (read only)."""
    return tiny_run.parent / "results"


def test_export_holds_the_small_artefacts(results):
    d = results / "outdoor2q"
    for name in ("policy.pt", "config.yaml", "eval.json", "learning_curve.csv"):
        assert (d / name).stat().st_size > 0, name
    assert sum(f.stat().st_size for f in d.iterdir()) < 5 * 2**20
    with open(d / "learning_curve.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [int(float(r["updates"])) for r in rows] == [0, 0, 0, 10, 20]  # + DAgger, after it


def test_export_over_an_earlier_one_leaves_none_of_its_files(tiny_run, tmp_path):
    """Exporting a never-resumed run over an export of a resumed one: the earlier
    ``resumes.yaml`` goes, every file is the new run's."""
    from runway_rl.training.artifacts import export

    dest = tmp_path / "results" / "outdoor2q"
    dest.mkdir(parents=True)
    (dest / "resumes.yaml").write_text("- updates: 43438\n")
    (dest / "policy.pt").write_bytes(b"old")
    assert not (tiny_run / "resumes.yaml").exists()
    export(tiny_run, dest)
    assert not (dest / "resumes.yaml").exists()
    assert (dest / "policy.pt").read_bytes() == (tiny_run / "policy.pt").read_bytes()


def test_figures_and_table(results, tmp_path):
    from runway_rl.reporting.baselines import Baselines
    from runway_rl.reporting.figures import build_all
    from runway_rl.reporting.records import read_json
    from runway_rl.reporting.table import COLUMNS, collect
    from runway_rl.reporting.tables import num, write_table

    source = Baselines(tmp_path / "cache", ("eval.final_n_worlds=2", "env.max_steps=5"))
    paths = build_all(results, tmp_path, baselines=False, source=source)
    names = {p.name for p in paths}
    assert {"learning_curves.png", "learning_curves.pdf", "trajectory_outdoor2q.png",
            "trajectory_outdoor2q_failure20s.png"} <= names
    assert all(p.stat().st_size > 1000 for p in paths)
    rows = collect(results, source)
    ours = [r for r in rows if r[1] == "outdoor2q (learned)"]
    modes = [r[2] for r in ours]
    assert modes == ["kinematics", "dynamics", "kinematics, random failures as in training",
                     "dynamics, random failures as in training",
                     "dynamics, a failure in every world (any quad, first 60 s)",
                     "dynamics, quad 0 fails at 20 s", "dynamics, quad 0 fails at 10 s"]
    # failure-free rows against the paper's 2QN (38.5 s), failure rows against its 2Q (44.7 s)
    sim = COLUMNS.index("paper sim time s")
    assert [(r[0], r[sim]) for r in ours] == [
        ("outdoor 2QN (no failure)", "38.5")] * 2 + [("outdoor 2Q (failure-tolerant)", "44.7")] * 5
    # the planner beside each: the eval.json's, flown on the same worlds
    planner = read_json(results / "outdoor2q" / "eval.json")["baselines"]["planner"]
    key = ["kinematics", "dynamics", "kinematics_failure_random", "dynamics_failure_random",
           "dynamics_failure_any60s", "dynamics_failure_20s", "dynamics_failure_10s"]
    assert [r[COLUMNS.index("planner success %")] for r in ours] == [
        num(100 * planner[k]["success_rate"], 0) for k in key]
    md, _ = write_table(COLUMNS, rows, tmp_path / "table1")
    assert md.read_text().count("\n") == 2 + len(rows)


def test_animation_gif(results, tmp_path):
    from runway_rl.reporting.animate import main

    out = tmp_path / "f.gif"
    main(["--run", str(results / "outdoor2q"), "--fail-at", "1", "--out", str(out)])
    assert out.read_bytes()[:3] == b"GIF"


def test_ema_matches_the_paper_smoothing():
    assert list(ema([0.0, 10.0, 10.0], 0.9)) == pytest.approx([0.0, 1.0, 1.9])
    assert list(ema([float("nan"), 2.0, float("nan")], 0.5)) == pytest.approx(
        [float("nan"), 2.0, 2.0], nan_ok=True)


def test_short_curves_are_drawn_as_measured_long_ones_smoothed():
    from runway_rl.reporting.learning_curves import curve_values
    from runway_rl.reporting.smoothing import ema

    short = [{"success_rate": v} for v in (0.0, 0.98, 0.98, 0.99)]  # pre-training row first
    assert np.allclose(curve_values(short, "success_rate"), [0.0, 0.98, 0.98, 0.99])
    long_ = [{"success_rate": 0.0}] + [{"success_rate": 0.98}] * 11
    y = curve_values(long_, "success_rate")
    assert np.allclose(y, ema([r["success_rate"] for r in long_], 0.9)) and y[-1] < 0.7
    assert np.isnan(curve_values([{"success_rate": None}, {}], "success_rate")).all()


def test_evaluate_cli_reproduces_the_runs_eval_json(results, tmp_path):
    """``python -m runway_rl.evaluate run=results/NAME`` gives the run's numbers, writes
    into Hydra's output directory and leaves the run's files as they are."""
    import json
    import subprocess
    import sys

    run = results / "outdoor2q"
    before = {p.name: p.read_bytes() for p in run.iterdir()}
    ev = json.loads((run / "eval.json").read_text())["results"]
    out = subprocess.run(
        [sys.executable, "-m", "runway_rl.evaluate", f"run={run}", "n_worlds=4",
         "failure=[0,20.0]", "modes=[dynamics]", f"hydra.run.dir={tmp_path}/h"],
        cwd=ROOT, env=cli_env(), capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr[-2000:]
    assert {p.name: p.read_bytes() for p in run.iterdir()} == before
    doc = json.loads((tmp_path / "h" / "eval.json").read_text())
    for key in ("success_rate", "mean_return", "mean_distance", "tiles_left_mean"):
        assert doc["results"]["dynamics_failure_20s"][key] == ev["dynamics_failure_20s"][key], key
    assert set(doc["results"]) == set(ev)  # a copy of the run's, this mode re-evaluated
    # the case is the run's experiment, not the evaluate CLI's default name
    assert doc["name"] == "outdoor2q"
    row = (tmp_path / "h" / "eval.md").read_text().splitlines()[2]
    assert row.startswith("| outdoor2q | learned | dynamics | quad 0 at 20 s |")
    assert "| 44.7 |" in row  # the paper's outdoor 2Q sim time, not indoor 1Q's 14.0


def test_failure_figure_time_falls_inside_the_flight():
    from runway_rl.reporting.figures import failure_time

    assert failure_time(float("nan"), 0.2) == 20.0  # unsolved: the paper's 20 s
    assert failure_time(45.0, 0.2) == 20.0  # long outdoor flight: the paper's 20 s
    t = failure_time(16.0, 0.2)  # indoor flight solved in 16 s: a failure at 20 s never happens
    assert t == 6.0 and f"{t:g}" == "6"  # whole seconds: the file name has no extra dot
    assert failure_time(0.1, 0.2) == 0.2  # never before the first step


def test_paper_row_follows_guidance_and_failure():
    from runway_rl.reporting.paper import paper_row

    assert paper_row("outdoor1q", "zigzag") == "zigzag_outdoor1q"  # the paper flew its zigzag
    assert paper_row("outdoor2q", "zigzag", failure=True) == "outdoor2q"  # no zigzag row there
    assert paper_row("outdoor2q") == paper_row("outdoor2qf") == "outdoor2qn"
    assert paper_row("outdoor2q", failure=True) == "outdoor2q"
    assert paper_row("outdoor2qf", "learned", failure=True) == "outdoor2qf"
    assert paper_row("indoor1q", "planner") == "indoor1q"


def test_learning_curves_split_table1_tasks_from_the_studies():
    from runway_rl.reporting.figures import curve_figures

    curves = {n: [Path(f"{n}.csv")] for n in ("indoor1q", "outdoor2qf", "swarm3", "shape_c",
                                              "delay_d3_hist")}
    groups = curve_figures(curves)
    assert {k: sorted(v) for k, v in groups.items()} == {
        "learning_curves": ["indoor1q", "outdoor2qf"],
        "learning_curves_studies": ["shape_c", "swarm3"]}
    assert list(curve_figures({"swarm3": []})) == ["learning_curves_studies"]


def test_an_unchanged_figure_rebuilds_to_the_same_bytes(tmp_path):
    """PNG and PDF carry no date: rebuilding a figure changes no byte (and git sees only
    the figures whose content changed)."""
    import time

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from runway_rl.reporting.save import save_figure

    def draw(out):
        fig, ax = plt.subplots()
        ax.plot([0, 1, 2], [1, 0, 2])
        return save_figure(fig, out)

    first = [p.read_bytes() for p in draw(tmp_path / "a" / "fig")]
    time.sleep(1.1)  # a PDF creation date would now differ by a second
    second = [p.read_bytes() for p in draw(tmp_path / "b" / "fig")]
    assert first == second and all(len(b) > 1000 for b in first)


def test_curves_against_episodes_skip_dagger_rounds(tmp_path):
    """DAgger's per-round rows (all at 0 episodes) survive the CSV round trip and are left
    out of curves drawn against episodes; the rows around them stay in order."""
    from runway_rl.training.artifacts import read_curve, without_dagger_rounds, write_curve

    rows = [{"updates": 0, "episodes": 0, "wall_s": 0.0, "success_rate": 0.0},
            *({"updates": 0, "episodes": 0, "wall_s": 10.0 * (r + 1), "dagger_round": r,
               "success_rate": 0.5} for r in range(3)),
            {"updates": 0, "episodes": 0, "wall_s": 40.0, "success_rate": 0.9},
            {"updates": 10, "episodes": 5, "wall_s": 50.0, "success_rate": 0.95}]
    write_curve(tmp_path / "c.csv", rows)
    back = read_curve(tmp_path / "c.csv")
    assert [r["dagger_round"] for r in back] == [None, 0.0, 1.0, 2.0, None, None]
    assert [r["wall_s"] for r in without_dagger_rounds(back)] == [0.0, 40.0, 50.0]
