"""End-to-end training: the CLI writes a run's artefacts, resumes exactly, refuses bad input.

Most checks read the session's shared tiny run (``tiny_run`` in conftest.py); stopping
and failure behaviour is in test_stopping.py.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
import torch
import yaml
from conftest import TINY, compose, copy_run, run_config, train_cli
from omegaconf import OmegaConf

from runway_rl.training.checkpoint import CheckpointError, load_checkpoint
from runway_rl.training.resume import prepare_run
from runway_rl.training.validate import ConfigError


def _curve(run: Path) -> list[dict]:
    with open(run / "learning_curve.csv") as fh:
        return [{k: float(v) for k, v in r.items() if v} for r in csv.DictReader(fh)]


def test_cli_run_writes_its_artefacts(tiny_run):
    for name in ("config.yaml", "policy.pt", "best_policy.pt", "best.json", "eval.json",
                 "learning_curve.csv", "train.log", "checkpoints/latest/COMPLETE",
                 "checkpoints/latest/state.pt", "checkpoints/latest/replay"):
        assert (tiny_run / name).exists(), name
    assert list(tiny_run.glob("wandb/offline-run-*")), "wandb offline run missing"
    assert (tiny_run / "csv" / "outdoor2q" / "scalars" / "eval" / "success_rate.csv").is_file()
    ev = json.loads((tiny_run / "eval.json").read_text())
    assert ev["counters"]["updates"] == 20 and ev["name"] == "outdoor2q"
    # the fault-tolerant 2-quad task: without, with random and with a scripted failure
    assert set(ev["results"]) == {"kinematics", "dynamics", "kinematics_failure_random",
                                  "dynamics_failure_random", "dynamics_failure_any60s",
                                  "dynamics_failure_20s", "dynamics_failure_10s"}
    assert all(r["n_worlds"] == 4 for r in ev["results"].values())
    # before the pre-training, after its one DAgger round's fit, after it (DAgger's kept
    # actor), then every 10 updates; the clock runs through DAgger
    curve = _curve(tiny_run)
    assert [row["updates"] for row in curve] == [0, 0, 0, 10, 20]
    assert [row.get("dagger_round") for row in curve] == [None, 0.0, None, None, None]
    assert curve[0]["wall_s"] == 0 < curve[1]["wall_s"] <= curve[2]["wall_s"]
    assert [r["round"] for r in ev["pretraining"]] == [0, 1]  # the round + its scoring flight
    # the round's evaluation is also logged, against the round (the loggers' "dagger" group)
    scalars = tiny_run / "csv" / "outdoor2q" / "scalars" / "dagger"
    logged = (scalars / "success_rate.csv").read_text().split()
    assert [tuple(map(float, line.split(","))) for line in logged] == [(0.0,
                                                                          curve[1]["success_rate"])]
    assert (scalars / "wall_s.csv").is_file() and not (scalars / "updates.csv").exists()
    assert load_checkpoint(tiny_run)["counters"]["updates"] == 20


def test_resume_continues_and_records_the_change(tiny_run, tmp_path):
    run = copy_run(tiny_run, tmp_path / "run")
    first = load_checkpoint(run)
    res = train_cli(run / "ignored", f"resume={run}", "trainer.max_updates=30", "export=null",
                    "logger.wandb.enabled=false")
    assert res.returncode == 0, res.stderr[-3000:]
    second = load_checkpoint(run)
    c1, c2 = first["counters"], second["counters"]
    assert c2["updates"] == 30
    assert c2["frames"] > c1["frames"] and c2["transitions"] > c1["transitions"]
    assert c2["replay_size"] == min(5000, c1["replay_size"] + (c2["transitions"]
                                                               - c1["transitions"]))
    assert [row["updates"] for row in _curve(run)] == [0, 0, 0, 10, 20, 30]
    # the run dir's config says what it trained with; the change is logged
    saved = OmegaConf.load(run / "config.yaml")
    assert saved.trainer.max_updates == 30 and saved.resume is None and saved.export is None
    assert not saved.logger.wandb.enabled
    (entry,) = yaml.safe_load((run / "resumes.yaml").read_text())
    assert entry["updates"] == 20 and entry["changed"]["trainer.max_updates"] == [20, 30]
    # a bad override on resume fails naming the key and leaves config.yaml as it was (the
    # CLI's one-line report of it: test_cli.py)
    before = (run / "config.yaml").read_text()
    with pytest.raises(ConfigError, match=r"^trainer.max_updates must be >= 1 \(got -5\)$"):
        prepare_run(compose(f"resume={run}", "trainer.max_updates=-5"),
                    overrides=["trainer.max_updates=-5"])
    assert (run / "config.yaml").read_text() == before
    assert len(yaml.safe_load((run / "resumes.yaml").read_text())) == 1


def test_resume_restores_state_exactly(tiny_run):
    from runway_rl.training.build import build_run

    state = load_checkpoint(tiny_run)
    run = build_run(run_config(tiny_run), tiny_run, resume=True)  # reads, writes nothing
    restored = run.learner.state_dict()
    assert restored["n_updates"] == state["learner"]["n_updates"] == 20
    for k, v in restored["loss"].items():  # networks and target networks
        assert torch.equal(v, state["learner"]["loss"][k]), k
    for i, s in restored["critic_optim"]["state"].items():
        assert torch.equal(s["exp_avg"], state["learner"]["critic_optim"]["state"][i]["exp_avg"])
    assert len(run.replay) == state["counters"]["replay_size"] > 0
    assert run.counters == state["counters"]
    assert run.counters["demos"] == len(run.demos) > 0  # the demonstrations came back too
    assert run.state.credit == state["credit"] and run.state.curve == state["curve"]


def test_same_seed_same_evaluations(tiny_run, final_run):
    """The CLI run and an in-process run of its config (wandb off, another eval.select)
    make the same periodic evaluations."""
    a, b = _curve(tiny_run), _curve(final_run[1])
    assert [r["updates"] for r in a] == [r["updates"] for r in b] == [0, 0, 0, 10, 20]
    for ra, rb in zip(a, b):
        for key in ("success_rate", "mean_return", "tiles_left_mean", "target_mean_return"):
            assert ra.get(key) == rb.get(key), (ra["updates"], key)


def test_bad_value_stops_before_a_run_directory_is_written(tmp_path):
    with pytest.raises(ConfigError, match=r"^trainer.max_updates must be >= 1"):
        prepare_run(compose(*TINY, "trainer.max_updates=0"), run_dir=tmp_path / "new")
    assert not (tmp_path / "new").exists()


def test_missing_and_corrupt_checkpoints_are_clear(tmp_path):
    with pytest.raises(CheckpointError, match="not a run directory"):
        prepare_run(compose(f"resume={tmp_path / 'nope'}"), overrides=[])
    run = tmp_path / "r"
    (run / "checkpoints" / "latest").mkdir(parents=True)
    (run / "config.yaml").write_text("name: x\n")
    with pytest.raises(CheckpointError, match="no complete checkpoint"):
        prepare_run(compose(f"resume={run}"), overrides=[])
    (run / "checkpoints" / "latest" / "COMPLETE").write_text("")
    (run / "checkpoints" / "latest" / "state.pt").write_bytes(b"not a checkpoint")
    before = (run / "checkpoints" / "latest" / "state.pt").read_bytes()
    with pytest.raises(CheckpointError, match="unreadable"):
        load_checkpoint(run)
    assert (run / "checkpoints" / "latest" / "state.pt").read_bytes() == before


def test_cuda_request_without_cuda_is_an_error(tmp_path):
    if torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    from runway_rl.training.loop import train

    cfg, run, _ = prepare_run(compose(*TINY, "device=cuda"), run_dir=tmp_path / "c")
    with pytest.raises(RuntimeError, match="CUDA is not available"):
        train(cfg, run)
