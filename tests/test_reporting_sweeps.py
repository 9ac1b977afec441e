"""The study sweeps (``sweeps/sweep/*.yaml``) make exactly the runs the figures read:
each multirun job is composed as ``python -m runway_rl.train -m +sweep=NAME`` would
(Hydra's basic sweeper splits the params), nothing is trained."""

from __future__ import annotations

import pytest

from runway_rl.reporting.studies import DELAY_STEPS, GRID_SIZES, SHAPES, SWARMS, delay_result


def sweep_jobs(sweep: str) -> list:
    """The composed config of every job of ``-m +sweep=SWEEP``, in launch order."""
    from hydra import compose, initialize_config_dir
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser

    import runway_rl.training.schema  # noqa: F401  (registers base_train)
    from runway_rl.experiments import CONF_DIR

    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        top = compose("config", overrides=[f"+sweep={sweep}"], return_hydra_config=True)
        assert top.hydra.mode.name == "MULTIRUN"
        params = [f"{k}={v}" for k, v in top.hydra.sweeper.params.items()]
        batches = BasicSweeper.split_arguments(OverridesParser.create().parse_overrides(params),
                                               None)
        return [compose("config", overrides=[f"+sweep={sweep}", *job])
                for batch in batches for job in batch]


def summary(cfg) -> tuple:
    return cfg.name, cfg.export, cfg.env.n_agents, cfg.env.delay_steps, cfg.env.action_history


@pytest.mark.parametrize(("sweep", "names"), [
    ("grid_size", [n for n in GRID_SIZES if n != "outdoor2q"]),  # 8x4 is trained on its own
    ("swarm_size", [n for q, (n, *_) in SWARMS.items() if q > 2]),
    ("shapes", list(SHAPES)),
])
def test_study_sweeps_export_each_experiment_to_results(sweep, names):
    from runway_rl.experiments import load_experiment

    jobs = sweep_jobs(sweep)
    assert [(c.name, c.export) for c in jobs] == [(n, f"results/{n}") for n in names]
    for c, n in zip(jobs, names):  # the experiment's own task and training, one seed
        ref = load_experiment(n)
        assert c.env == ref.env and c.trainer == ref.trainer and c.seed == ref.seed == 0


def test_delay_sweep_is_eight_runs_named_as_the_figures_read_them():
    jobs = sweep_jobs("delay")
    got = sorted(summary(c) for c in jobs)
    want = sorted((delay_result(d, h), f"results/{delay_result(d, h)}", 1, d, h)
                  for d in DELAY_STEPS for h in (True, False))
    assert got == want
    assert len({c.export for c in jobs}) == 8


@pytest.mark.parametrize("sweep", ["grid_size", "swarm_size", "shapes", "delay",
                                   "fault_tolerance", "seeds"])
def test_every_sweep_job_has_only_schema_keys_from_any_directory(sweep, tmp_path, monkeypatch):
    """sweeps/ is on the search path by its absolute path: ``-m +sweep=NAME`` composes the same
    jobs from any working directory (before, from outside the repository, ``+sweep=delay``
    found no group and added a key ``sweep: delay``, and the default task trained). Every
    job passes the check that rejects keys the schema lacks."""
    from runway_rl.training.validate import check_known_keys

    monkeypatch.chdir(tmp_path)
    jobs = sweep_jobs(sweep)
    assert jobs
    for c in jobs:
        check_known_keys(c)
        assert "sweep" not in c
