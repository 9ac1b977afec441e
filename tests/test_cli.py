"""Configuration errors of every CLI: one line naming the key and what it accepts, exit 2;
a traceback only with HYDRA_FULL_ERROR=1."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from conftest import ROOT

from runway_rl.cli import ArgumentParser, config_error_message, run_argparse, run_hydra
from runway_rl.experiments import compose_config
from runway_rl.training.validate import ConfigError


@pytest.mark.parametrize("override, line", [
    ("algo.learning_rate=0.1", "algo.learning_rate: unknown key (known: name, hidden, "),
    ("algo.n_atoms=many",
     "algo.n_atoms: Value 'many' of type 'str' could not be converted to Integer"),
    ("+experiment=outdoor7q", "experiment=outdoor7q: unknown option (known: delay, grid4x, "),
    ("algo=d5pg", "algo=d5pg: unknown option (known: d4pg, d4pg_fast, d4pg_finetune)"),
    ("trainer.max_updates=[1", "bad override syntax: "),
])
def test_composition_errors_become_one_line(override, line):
    with pytest.raises(Exception) as err:
        compose_config([override])
    msg = config_error_message(err.value)
    assert msg is not None and msg.startswith(line) and "\n" not in msg, msg


def test_run_hydra_reports_config_errors_only(monkeypatch, capsys):
    def bad_value():
        raise ConfigError("trainer.max_updates must be >= 1 (got -5)")

    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    with pytest.raises(SystemExit) as stop:
        run_hydra(bad_value)
    assert stop.value.code == 2
    assert capsys.readouterr().err == "error: trainer.max_updates must be >= 1 (got -5)\n"
    assert "HYDRA_FULL_ERROR" not in os.environ  # put back as it was
    monkeypatch.setenv("HYDRA_FULL_ERROR", "1")  # the traceback on request
    with pytest.raises(ConfigError):
        run_hydra(bad_value)
    assert os.environ["HYDRA_FULL_ERROR"] == "1"
    monkeypatch.delenv("HYDRA_FULL_ERROR")

    def bug():
        raise ZeroDivisionError("not a configuration error")

    with pytest.raises(ZeroDivisionError):  # everything else keeps its traceback
        run_hydra(bug)


def test_argparse_clis_report_one_line(capsys):
    ap = ArgumentParser(prog="figures")
    ap.add_argument("--out")
    with pytest.raises(SystemExit) as stop:
        ap.parse_args(["--bogus"])
    assert stop.value.code == 2
    assert capsys.readouterr().err == "error: figures: unrecognized arguments: --bogus\n"

    def missing_run():
        raise FileNotFoundError("no such run, policy file or checkpoint: /nope")

    with pytest.raises(SystemExit) as stop:
        run_argparse(missing_run)
    assert stop.value.code == 2 and capsys.readouterr().err.count("\n") == 1


@pytest.mark.parametrize("module, args, line", [
    ("runway_rl.train", ["algo.learning_rate=0.1"], "error: algo.learning_rate: unknown key "),
    ("runway_rl.evaluate", ["guidance=spiral"], "error: guidance must be one of ['learned', "),
    ("runway_rl.guide", ["bogus=1"], "error: bogus: unknown key (known: env, "),
    ("runway_rl.sitl", ["vehicles=two"], "error: vehicles: "),
    ("runway_rl.export", ["format=7", "bogus=1"], "error: bogus: unknown key "),
    ("runway_rl.ensemble", ["runs=[]", "out=x"], "error: runs must list the member run "),
])
def test_cli_prints_one_line_and_exits_2(tmp_path, module, args, line):
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    env.pop("HYDRA_FULL_ERROR", None)
    res = subprocess.run([sys.executable, "-m", module, *args, f"hydra.run.dir={tmp_path}"],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=120,
                         check=False)
    assert res.returncode == 2, res.stderr[-2000:]
    assert res.stderr.startswith(line) and res.stderr.count("\n") == 1, res.stderr[-2000:]


def test_project_errors_are_classified_without_importing_their_modules():
    """``config_error_message`` looks the project's error classes up in ``sys.modules``: each
    entry names a real exception class, and an instance of each becomes its one line."""
    import importlib

    from runway_rl.cli import _PROJECT_ERRORS

    for module, name in _PROJECT_ERRORS:
        cls = getattr(importlib.import_module(module), name)
        assert issubclass(cls, Exception)
        assert config_error_message(cls("bad thing\n  here")) == "bad thing here"
    assert config_error_message(ValueError("not a config error")) is None


@pytest.mark.parametrize("module, args, line", [
    ("runway_rl.train", ["algo.learning_rate=0.1"], "error: algo.learning_rate: unknown key "),
    ("runway_rl.evaluate", ["guidance=spiral"], "error: guidance must be one of "),
    ("runway_rl.evaluate", ["guidance=planner", "modes=[fast]"],
     "error: modes must be a list of "),
    ("runway_rl.evaluate", ["guidance=learned"], "error: guidance=learned needs run="),
    ("runway_rl.train", ["algo.gamma=2"], "error: algo.gamma must lie in (0, 1] (got 2.0)"),
    ("runway_rl.train", ["demos.margin=0.7"], "error: demos.margin must lie in [0, 0.5)"),
    ("runway_rl.train", ["demos.guidance=spiral"], "error: demos.guidance must be null or "),
    ("runway_rl.train", ["algo.activation=foo"], "error: algo.activation must be one of "),
    ("runway_rl.train", ["replay.storage=disk"], "error: replay.storage must be one of "),
    ("runway_rl.train", ["eval.failure=[5,1]"], "error: eval.failure must be null, "),
    ("runway_rl.train", ["algo.v_min=1000"], "error: algo.v_max: v_min must be < v_max"),
    ("runway_rl.train", ["collector.envs_per_worker=0"],
     "error: collector.envs_per_worker must be >= 1"),
    ("runway_rl.train", ["env.dt=-1"], "error: env.dt must be "),
    ("runway_rl.train", ["resume=/nonexistent"], "error: resume=/nonexistent: not a run "),
])
def test_a_bad_key_is_reported_before_torch_is_imported(tmp_path, module, args, line):
    """Composition errors (unknown key, wrong type, unknown option), values out of range,
    a resume= that is no run, and evaluate's own key checks need neither torch nor TorchRL:
    the CLI reports them without importing either (~1 s instead of ~8 s)."""
    code = ("import runpy, sys\n"
            f"sys.argv = [{module!r}, *{args!r}, 'hydra.run.dir={tmp_path}']\n"
            "try:\n    runpy.run_module(sys.argv[0], run_name='__main__')\n"
            "except SystemExit as e:\n    code = e.code\n"
            "print(code, 'torch' in sys.modules, 'torchrl' in sys.modules)\n")
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    env.pop("HYDRA_FULL_ERROR", None)
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=120, check=False)
    assert res.stdout.split() == ["2", "False", "False"], res.stderr[-2000:]
    assert res.stderr.startswith(line), res.stderr[-2000:]


def test_output_dirs_are_named_after_the_runs_task(tmp_path, monkeypatch):
    """``run=results/outdoor2q`` writes under outputs/eval/outdoor2q/ and outputs/guide/outdoor2q/
    (the run's task, from its config.yaml), not under the default ``name`` (indoor1q)."""
    from hydra import compose, initialize_config_dir

    monkeypatch.chdir(tmp_path)  # resolving a run dir creates it (runway_rl/output_dirs.py)

    import runway_rl.evaluation.cli_config  # the schemas the two configs extend
    import runway_rl.runtime.cli_config  # noqa: F401
    from runway_rl.cli import task_name

    run = ROOT / "results" / "outdoor2q"
    assert task_name("indoor1q", str(run)) == "outdoor2q"
    assert task_name("indoor1q", None, str(run / "policy.pt")) == "outdoor2q"
    assert task_name("indoor1q", str(run), guidance="planner") == "indoor1q"  # flies name's task
    assert task_name("indoor1q", str(tmp_path / "missing")) == "indoor1q"  # the CLI reports it
    (tmp_path / "config.yaml").write_text("name: [unclosed\n")
    assert task_name("indoor1q", str(tmp_path)) == "indoor1q"
    with initialize_config_dir(str(ROOT / "conf"), version_base=None):
        for conf, prefix in (("evaluate", "outputs/eval/outdoor2q/learned/"),
                             ("guide", "outputs/guide/outdoor2q/")):
            cfg = compose(conf, overrides=[f"run={run}"], return_hydra_config=True)
            assert str(cfg.hydra.run.dir).startswith(prefix), cfg.hydra.run.dir
            assert (tmp_path / cfg.hydra.run.dir).is_dir()
        cfg = compose("evaluate", overrides=["+experiment=outdoor1q", "guidance=planner"],
                      return_hydra_config=True)
        assert str(cfg.hydra.run.dir).startswith("outputs/eval/outdoor1q/planner/")


@pytest.mark.parametrize("package", ["runway_rl.envs", "runway_rl.evaluation", "runway_rl.d4pg"])
def test_lazy_package_names_resolve(package):
    """Every name a lazy package exports loads its module on first read; another name is an
    AttributeError naming the package."""
    import importlib

    mod = importlib.import_module(package)
    for name in mod.__all__:
        assert getattr(mod, name) is not None, name
    with pytest.raises(AttributeError, match=f"module '{package}' has no attribute 'nope'"):
        mod.nope  # noqa: B018
