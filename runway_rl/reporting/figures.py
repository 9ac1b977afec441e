"""Build every figure from run directories / ``results/`` (no retraining).

    python -m runway_rl.reporting.figures [--results results] [--out figures]   (make figures)

Writes under ``--out``: ``learning_curves.{png,pdf}`` (all trained results, one line
per seed: ``results/NAME`` or ``results/NAME/seed*``), ``trajectory_<NAME>.{png,pdf}``
for each trained policy (and ``_failure<T>s``, quad 0 failing mid-flight, for multi-quad ones), and
``trajectory_baseline_<guidance>_<case>`` for the planner and the zigzag; the ablation
studies' ``grid_size``, ``delay_curves``, ``delay_final``, ``swarm_size``, ``swarm_pattern``
(+ ``swarm_sweep.md``), each skipped with a one-line note while its results are missing
(``studies``, ``study_figures``). Baseline numbers a result's eval.json lacks are computed
on its worlds and cached under ``--cache`` (``baselines``), never written into results/.
"""

from __future__ import annotations

import math
from pathlib import Path

import torch

from runway_rl.cli import ArgumentParser, run_argparse
from runway_rl.envs import RunwayConfig
from runway_rl.envs.worlds import scripted_failures
from runway_rl.evaluation.initial_conditions import initial_positions
from runway_rl.experiments import compose_config, experiment_env
from runway_rl.reporting.baselines import DEFAULT_CACHE, Baselines
from runway_rl.reporting.delay import delay_curves_figure, delay_final_figure
from runway_rl.reporting.grid_size import grid_size_figure
from runway_rl.reporting.learning_curves import plot_learning_curves
from runway_rl.reporting.record import record_flight
from runway_rl.reporting.studies import SHAPES, note
from runway_rl.reporting.swarm import swarm_pattern, swarm_size_figure
from runway_rl.reporting.trajectories import plot_trajectory
from runway_rl.training.artifacts import load_policy

TABLE1_TASKS = ("indoor1q", "indoor2q", "outdoor1q", "outdoor2q", "outdoor2qf")


def curve_figures(curves: dict) -> dict[str, dict]:
    """{figure stem: {result name: curve files}}: Table 1's tasks in "learning_curves", the
    other studies in "learning_curves_studies", the delay runs in neither (``delay_curves``
    draws them); empty groups left out. One figure for all 22 results was unreadable."""
    groups = {"learning_curves": {k: v for k, v in curves.items() if k in TABLE1_TASKS},
              "learning_curves_studies": {k: v for k, v in curves.items()
                                          if k not in TABLE1_TASKS
                                          and not k.startswith("delay_")}}
    return {stem: g for stem, g in groups.items() if g}


def eval_seed() -> int:
    """The seed of the evaluation worlds (``eval.seed`` of conf/): the figures fly world 0."""
    return int(compose_config().eval.seed)


def find_results(root: Path) -> dict[str, list[Path]]:
    """NAME → run dirs holding a policy (``root/NAME`` or ``root/NAME/<seed dirs>``)."""
    found: dict[str, list[Path]] = {}
    for d in sorted(p for p in root.glob("*") if p.is_dir()):
        runs = [d] if (d / "policy.pt").exists() else sorted(
            s for s in d.glob("*") if (s / "policy.pt").exists())
        if runs:
            found[d.name] = runs
    return found


def failure_at(env_cfg: RunwayConfig, time_s: float, agent: int = 0) -> torch.Tensor:
    """Failure steps [1, Q] of one world where quad ``agent`` fails at ``time_s`` s."""
    return scripted_failures(env_cfg, 1, agent, time_s)


def trajectory_figures(name: str, run: Path, out: Path) -> list[Path]:
    actor, env_cfg = load_policy(run)
    env_cfg = env_cfg.replace(dynamics="dynamics")
    start = initial_positions(env_cfg, 1, eval_seed())
    nominal = record_flight(env_cfg, actor, start)
    paths = plot_trajectory(nominal, out / f"trajectory_{name}", f"{name} (learned, dynamics)")
    if env_cfg.n_agents > 1:
        t_fail = failure_time(float(nominal.done_time[0]), env_cfg.dt)
        fl = record_flight(env_cfg, actor, start, failure_at(env_cfg, t_fail))
        paths += plot_trajectory(fl, out / f"trajectory_{name}_failure{t_fail:g}s",
                                 f"{name} (learned), quad 0 fails at {t_fail:g} s")
    return paths


def failure_time(nominal_solve_s: float, dt: float, paper_s: float = 20.0) -> float:
    """When quad 0 fails in a trajectory figure, s: the paper's 20 s, or — when the
    failure-free flight ends before ~1.5x that — 40 % of its solve time in whole seconds
    (at least one step), so the figure always shows a failure mid-flight."""
    if math.isnan(nominal_solve_s) or nominal_solve_s > 1.5 * paper_s:  # NaN: unsolved
        return paper_s
    return max(float(round(0.4 * nominal_solve_s)), dt)


def baseline_figures(out: Path) -> list[Path]:
    from runway_rl.guidance import GUIDANCES, make_guidance

    paths = []
    for case in ("outdoor1q", "outdoor2q"):
        cfg = experiment_env(case)
        start = initial_positions(cfg, 1, eval_seed())
        for g in ("zigzag", "planner"):
            if g not in GUIDANCES:
                continue
            fail = failure_at(cfg, 8.0) if cfg.n_agents > 1 else None  # before they finish
            fl = record_flight(cfg, make_guidance(g, cfg), start, fail)
            extra = ", quad 0 fails at 8 s" if fail is not None else ""
            paths += plot_trajectory(fl, out / f"trajectory_baseline_{g}_{case}",
                                     f"{case}: {g}{extra}")
    return paths


def study_figures(results: Path, out: Path, source: Baselines) -> list[Path]:
    """The ablation studies' figures (``studies``); each one missing its results is
    skipped with a one-line note. The C / L shapes' and the swarms' trajectories are
    ``trajectory_<NAME>`` (``build_all``); ``swarm_pattern`` sets the largest swarm beside
    the planner."""
    paths = grid_size_figure(results, out, source)
    paths += delay_curves_figure(results, out)
    paths += delay_final_figure(results, out, source)
    paths += swarm_size_figure(results, out, source)
    paths += swarm_pattern(results, out)
    for name in SHAPES:
        if name not in find_results(results):
            note(f"trajectory_{name}", f"no trained policy in {results}/{name}")
    return paths


def build_all(results: Path, out: Path, baselines: bool = True, studies: bool = True,
              source: Baselines | None = None) -> list[Path]:
    """Every figure; ``source``: where the studies' baseline numbers come from (default:
    computed where a result lacks them, cached under ``baselines.DEFAULT_CACHE``)."""
    found = find_results(results)
    paths = []
    if found:
        curves = {name: [r / "learning_curve.csv" for r in runs
                         if (r / "learning_curve.csv").exists()] for name, runs in found.items()}
        for stem, group in curve_figures(curves).items():
            paths += plot_learning_curves(group, out / stem)
        for name, runs in found.items():
            paths += trajectory_figures(name, runs[0], out)
    if baselines:
        paths += baseline_figures(out)
    if studies:
        paths += study_figures(results, out, source or Baselines())
    return paths


def main(argv=None) -> None:
    ap = ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, default=Path("results"))
    ap.add_argument("--out", type=Path, default=Path("figures"))
    ap.add_argument("--no-baselines", action="store_true", help="no baseline trajectories")
    ap.add_argument("--no-studies", action="store_true", help="no ablation-study figures")
    ap.add_argument("--cache", type=Path, default=DEFAULT_CACHE,
                    help="where baseline numbers missing from results are cached")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    for p in build_all(args.results, args.out, baselines=not args.no_baselines,
                       studies=not args.no_studies, source=Baselines(args.cache)):
        print(p)


if __name__ == "__main__":
    run_argparse(main)  # a bad argument or input: one line on stderr, exit status 2
