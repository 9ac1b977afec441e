"""The ablation studies' reporting: baselines beside a trained result, the study figures
from hand-made result dirs, Table 1 with every paper row, the degenerate-sweep metric."""

from __future__ import annotations

import csv
import hashlib
import itertools
import math
from pathlib import Path

import pytest
import torch
from conftest import TINY, compose

SMALL = ("eval.final_n_worlds=2", "env.max_steps=5")  # experiments with no result: cheap


def tree_digest(root: Path) -> str:
    h = hashlib.sha1()
    for p in sorted(root.rglob("*")):
        if p.is_file():
            h.update(str(p.relative_to(root)).encode() + p.read_bytes())
    return h.hexdigest()


def fake_stats(success: float, time: float | None, bound: float = 10.0) -> dict:
    return {"success_rate": success, "solve_time_mean": time, "lower_bound_mean": bound,
            "mean_speed": 4.0, "mean_distance": 200.0, "n_worlds": 2}


def make_result(results: Path, name: str, experiment: str, *overrides: str, time: float = 50.0,
                baselines: bool = True, curve: bool = True) -> Path:
    """results/NAME: config.yaml (the experiment, 2 worlds, 5 steps), an eval.json with
    made-up learned numbers (and baselines unless not), a 3-point learning curve."""
    from omegaconf import OmegaConf

    from runway_rl.envs import RunwayConfig
    from runway_rl.reporting.records import write_json
    from runway_rl.training.loop import BASELINES, final_cases

    cfg = compose(f"+experiment={experiment}", *SMALL, *overrides)
    d = results / name
    d.mkdir(parents=True)
    OmegaConf.save(cfg, d / "config.yaml", resolve=True)
    keys = list(final_cases(RunwayConfig(**OmegaConf.to_container(cfg.env, resolve=True))))
    ev = {"name": name, "results": {k: fake_stats(0.9, time) for k in keys}}
    if baselines:
        ev["baselines"] = {g: {k: fake_stats(1.0, time / 2) for k in keys} for g in BASELINES}
    write_json(d / "eval.json", ev)
    if curve:
        with open(d / "learning_curve.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["updates", "episodes", "success_rate", "solve_time_mean"])
            w.writerows([[0, 0, 0.0, ""], [10, 50, 0.5, 2 * time], [20, 100, 0.9, time]])
    return d


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    """Hand-made results: two grid sizes (grid4x without baselines), two delay runs, a
    swarm; nothing trained."""
    root = tmp_path_factory.mktemp("study_results") / "results"
    make_result(root, "outdoor2q", "outdoor2q", time=45.0)
    make_result(root, "grid4x", "grid4x", time=150.0, baselines=False)
    make_result(root, "delay_d0_hist", "delay", "env.delay_steps=0", time=20.0)
    make_result(root, "delay_d3_nohist", "delay", "env.delay_steps=3",
                "env.action_history=false", time=25.0)
    make_result(root, "swarm3", "swarm3", time=30.0)
    return root


def test_eval_json_holds_the_baselines_on_the_same_worlds(tiny_run):
    """Training writes planner, greedy and zigzag beside the learned results: every final
    mode, the same worlds (same lower bound; the planner re-flown here agrees)."""
    from omegaconf import OmegaConf

    from runway_rl.envs import RunwayConfig
    from runway_rl.evaluation.harness import evaluate
    from runway_rl.guidance import make_guidance
    from runway_rl.reporting.records import read_json

    ev = read_json(tiny_run / "eval.json")
    assert set(ev["baselines"]) == {"planner", "greedy", "zigzag"}
    for g, by_mode in ev["baselines"].items():
        assert set(by_mode) == set(ev["results"]), g
        for k, s in by_mode.items():
            assert s["lower_bound_mean"] == ev["results"][k]["lower_bound_mean"], (g, k)
            assert s["n_worlds"] == ev["results"][k]["n_worlds"] == 4
    cfg = OmegaConf.load(tiny_run / "config.yaml")
    env_cfg = RunwayConfig(**OmegaConf.to_container(cfg.env, resolve=True))
    again = evaluate(env_cfg, make_guidance("planner", env_cfg), n_worlds=4,
                     seed=cfg.eval.seed, dynamics="dynamics", failure=(0, 20.0))
    assert again == ev["baselines"]["planner"]["dynamics_failure_20s"]


def test_a_baseline_that_raises_is_recorded(monkeypatch):
    from runway_rl.envs import RunwayConfig
    from runway_rl.guidance import GUIDANCES
    from runway_rl.training.loop import baseline_evaluation

    class Broken:
        def __init__(self, cfg):
            raise ValueError("no pattern for this shape")

    monkeypatch.setitem(GUIDANCES, "broken", Broken)
    cfg = compose(*TINY, "+experiment=outdoor1q", "eval.final_n_worlds=2", "env.max_steps=5")
    env_cfg = RunwayConfig(**dict(cfg.env))
    got = baseline_evaluation(env_cfg, cfg, ("broken", "greedy"), modes=["dynamics"])
    assert got["broken"] == {"error": "ValueError: no pattern for this shape"}
    assert set(got["greedy"]) == {"dynamics"} and got["greedy"]["dynamics"]["n_worlds"] == 2


def test_study_figures_from_result_dirs(results, tmp_path, monkeypatch, capsys):
    """Every study figure builds from eval.json / learning_curve.csv files; baselines a
    result lacks are computed into the cache (not into results/) and read back from it."""
    import runway_rl.training.loop as train_mod
    from runway_rl.reporting.baselines import Baselines
    from runway_rl.reporting.figures import study_figures

    before = tree_digest(results)
    source = Baselines(tmp_path / "cache", SMALL)
    paths = study_figures(results, tmp_path / "fig", source)
    names = {p.name for p in paths}
    for stem in ("grid_size", "delay_curves", "delay_final", "swarm_size"):
        assert {f"{stem}.png", f"{stem}.pdf"} <= names, stem
    assert all(p.stat().st_size > 1000 for p in paths)
    assert tree_digest(results) == before  # nothing written into results/
    cached = sorted(p.name for p in (tmp_path / "cache").iterdir())
    assert any(n.startswith("planner-dynamics_failure_20s-") for n in cached)  # grid4x's
    notes = capsys.readouterr().out.splitlines()
    assert [n.split(":")[0].removeprefix("skipped ") for n in notes] == [
        "swarm_pattern", "trajectory_shape_c", "trajectory_shape_l", "trajectory_outdoor2qep"]

    def never(*args, **kwargs):
        raise AssertionError("computed again instead of read from the cache")

    monkeypatch.setattr(train_mod, "baseline_evaluation", never)
    again = study_figures(results, tmp_path / "fig2", source)
    assert {p.name for p in again} == names


def test_study_figures_skip_missing_results_with_one_line_each(tmp_path, capsys):
    from runway_rl.reporting.baselines import Baselines
    from runway_rl.reporting.figures import study_figures

    (tmp_path / "results").mkdir()
    assert study_figures(tmp_path / "results", tmp_path / "fig", Baselines(None)) == []
    notes = capsys.readouterr().out.splitlines()
    assert [n.split(":")[0].removeprefix("skipped ") for n in notes] == [
        "grid_size", "delay_curves", "delay_final", "swarm_size", "swarm_pattern",
        "trajectory_shape_c", "trajectory_shape_l", "trajectory_outdoor2qep"]
    assert not (tmp_path / "fig").exists()


def test_table_has_every_paper_row_with_the_planner(results, tmp_path):
    from runway_rl.reporting.baselines import Baselines
    from runway_rl.reporting.paper import TABLE1
    from runway_rl.reporting.table import COLUMNS, collect

    rows = collect(results, Baselines(tmp_path / "cache", SMALL))
    col = {c: i for i, c in enumerate(COLUMNS)}
    labels = [r[0] for r in rows if r[0] != "—"]
    assert list(dict.fromkeys(labels)) == [v[0] for v in TABLE1.values()]  # paper order
    paper_rows = [r for r in rows if r[0] != "—"]
    assert all(r[col["planner success %"]] not in ("—", "error") for r in paper_rows)
    by = {(r[0], r[1], r[2]): r for r in rows}
    # a trained result: ours and the planner from its eval.json
    r = by["2Q 4x grid", "grid4x (learned)", "dynamics"]
    assert (r[col["success %"]], r[col["time s"]]) == ("90", "150.0")
    # a failure row of the fault-tolerant 2Q against the paper's 2Q, the planner beside it
    r = by["outdoor 2Q (failure-tolerant)", "outdoor2q (learned)",
           "dynamics, quad 0 fails at 20 s"]
    assert (r[col["planner time s"]], r[col["paper sim time s"]]) == ("22.5", "44.7")
    # not trained: "—" for ours, the planner in the paper's condition
    r = by["2Q 9x grid", "grid9x (not trained)", "dynamics"]
    assert r[col["success %"]] == r[col["time s"]] == "—"
    r = by["outdoor 2QF (failure-intolerant)", "outdoor2qf (not trained)",
           "dynamics, quad 0 fails at 20 s"]
    assert r[col["paper sim time s"]] == "∞"
    assert {r[1] for r in rows if r[0] == "outdoor zigzag 1Q"} == {"outdoor1q (zigzag)"}
    # results no paper row compares with come last
    assert {r[1] for r in rows if r[0] == "—"} == {"delay_d0_hist (learned)",
                                                   "delay_d3_nohist (learned)",
                                                   "swarm3 (learned)"}


def test_delay_result_names_are_the_sweeps():
    from runway_rl.reporting.studies import delay_result, delay_results

    assert delay_result(3, True) == "delay_d3_hist"
    assert delay_result(0, False) == "delay_d0_nohist"
    assert len(set(delay_results())) == 8


def _line(points, steps: int = 20) -> torch.Tensor:
    """A path through ``points`` (x, y) m, ``steps`` samples per leg: [T+1, 2]."""
    legs = [torch.stack([torch.linspace(a[0], b[0], steps + 1)[:-1],
                         torch.linspace(a[1], b[1], steps + 1)[:-1]], -1)
            for a, b in itertools.pairwise(points)]
    return torch.cat(legs + [torch.tensor([points[-1]], dtype=torch.float32)])


def test_sweep_metrics_tell_stripes_from_a_whole_length_sweep():
    """Outdoor 8x4 tiles (15.5 m x 3.125 m): two quads zigzagging across the width in
    their own half are no degenerate sweep; two sweeping the whole length back and forth
    are; a failed quad's steps after its failure do not count."""
    from runway_rl.reporting.coverage_pattern import is_degenerate_sweep, path_metrics

    ex, ey = torch.linspace(-62, 62, 9), torch.linspace(-6.25, 6.25, 5)
    def zigzag(x0: float) -> torch.Tensor:  # across the width in 4 columns from x0 (m)
        return _line([(x0 + 15.5 * (j // 2), -5.0 if j % 4 in (0, 3) else 5.0)
                      for j in range(8)])

    stripes = torch.stack([zigzag(-54.25), zigzag(7.75)], 1)  # columns 0-3 and 4-7
    alive = torch.ones(stripes.shape[:2], dtype=torch.bool)
    m = path_metrics(stripes, alive, ex, ey)
    assert m["column_share"] == pytest.approx(0.5)
    assert m["overlap"] == pytest.approx(1.0)
    assert m["row_share"] == pytest.approx(1.0)
    assert not is_degenerate_sweep(m)
    sweep = torch.stack([_line([(-60, y), (60, y), (-60, y)]) for y in (-4.0, 4.0)], 1)
    m = path_metrics(sweep, torch.ones(sweep.shape[:2], dtype=torch.bool), ex, ey)
    assert m["along_share"] == pytest.approx(1.0)
    assert m["column_share"] == pytest.approx(1.0) and m["overlap"] == pytest.approx(2.0)
    assert m["row_share"] == pytest.approx(0.25)
    assert is_degenerate_sweep(m)
    dead = torch.ones(sweep.shape[:2], dtype=torch.bool)
    dead[3:, 1] = False  # quad 1 fails after 3 steps: it is over one column only
    m = path_metrics(sweep, dead, ex, ey)
    assert m["column_share"] == pytest.approx((1.0 + 1 / 8) / 2)
    assert m["along_share"] == pytest.approx(1.0) and not math.isnan(m["overlap"])


def test_swarm_pattern_from_a_trained_policy(tiny_run, tmp_path):
    """The learned flight beside the planner's, with the metrics table (the tiny run's
    policy stands in for a swarm's)."""
    import shutil

    from runway_rl.reporting.swarm import SWEEP_COLUMNS, swarm_pattern

    shutil.copytree(tiny_run.parent / "results" / "outdoor2q", tmp_path / "results" / "swarm3")
    paths = swarm_pattern(tmp_path / "results", tmp_path / "fig", n_worlds=2)
    assert {p.name for p in paths} == {"swarm_sweep.md", "swarm_sweep.csv",
                                       "swarm_pattern.png", "swarm_pattern.pdf"}
    with open(tmp_path / "fig" / "swarm_sweep.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == SWEEP_COLUMNS
    assert [(r["result"], r["guidance"], r["quads"]) for r in rows] == [
        ("swarm3", "learned", "2"), ("swarm3", "planner", "2")]
    assert all(0.0 <= float(r["column share"]) <= 1.0 for r in rows)


def test_training_success_starts_after_pretraining(tmp_path):
    """The grid figure's 'end of training' point: the smoothed curve from the evaluation
    after DAgger (the untrained actor's row before it is not part of a 4-point curve);
    a curve without pre-training is smoothed from its first row."""
    from runway_rl.reporting.grid_size import training_success

    def run(name, rows):
        d = tmp_path / name
        d.mkdir()
        lines = ["updates,wall_s,success_rate"] + [f"{u},{w},{s}" for u, w, s in rows]
        (d / "learning_curve.csv").write_text("\n".join(lines) + "\n")
        return d

    dagger = run("dagger", [(0, 0.0, 0.0), (0, 400.0, 0.98), (2000, 480.0, 0.98),
                            (4000, 540.0, 0.98)])
    plain = run("plain", [(0, 0.0, 0.0), (2000, 100.0, 0.5)])
    assert training_success([dagger]) == pytest.approx(0.98, abs=1e-9)
    assert training_success([plain]) == pytest.approx(0.05, abs=1e-9)  # 0.9·0 + 0.1·0.5
