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
])
def test_cli_prints_one_line_and_exits_2(tmp_path, module, args, line):
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    env.pop("HYDRA_FULL_ERROR", None)
    res = subprocess.run([sys.executable, "-m", module, *args, f"hydra.run.dir={tmp_path}"],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=120,
                         check=False)
    assert res.returncode == 2, res.stderr[-2000:]
    assert res.stderr.startswith(line) and res.stderr.count("\n") == 1, res.stderr[-2000:]
