"""End-to-end training: the CLI runs, checkpoints, resumes exactly, and cleans up."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
import yaml
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

import runway_rl.training.schema  # noqa: F401
from runway_rl.training.checkpoint import CheckpointError, load_checkpoint
from runway_rl.training.resume import prepare_run

ROOT = Path(__file__).resolve().parents[1]
CONF = str(ROOT / "conf")

TINY = [
    "collector.workers=1", "collector.envs_per_worker=8", "collector.frames_per_batch=64",
    "replay.warmup=64", "replay.capacity=5000", "algo.batch_size=32", "algo.hidden=[32,32]",
    "algo.n_atoms=11", "trainer.max_updates=20", "trainer.checkpoint_every=10",
    "trainer.updates_per_frame=0.25", "eval.every_updates=10", "eval.n_worlds=4",
    "eval.final_n_worlds=4", "logger.wandb.enabled=false", "logger.log_every=5",
    "trainer.progress=false", "env.max_steps=20",
]


def _compose(*overrides):
    with initialize_config_dir(config_dir=CONF, version_base=None):
        return compose(config_name="config", overrides=[*TINY, *overrides])


def _cli(run_dir: Path, *overrides, timeout=300) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "WANDB_MODE": "offline"}
    cmd = [sys.executable, "-m", "runway_rl.train", *TINY, f"hydra.run.dir={run_dir}", *overrides]
    return subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture
def collector_procs(monkeypatch) -> dict:
    """Records the worker processes of every collector ``train`` builds: {"procs": [...]}."""
    import runway_rl.train as train_mod

    seen: dict = {}
    real = train_mod.make_collector

    def spy(*args, **kwargs):
        col = real(*args, **kwargs)
        seen["procs"] = list(col.procs)
        return col

    monkeypatch.setattr(train_mod, "make_collector", spy)
    return seen


def _children_of(pid: int) -> list[int]:
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


def test_cli_trains_checkpoints_and_resumes(tmp_path):
    run = tmp_path / "run"
    res = _cli(run, "logger.wandb.enabled=true", "replay=prioritized")
    assert res.returncode == 0, res.stderr[-3000:]
    for name in ("config.yaml", "policy.pt", "eval.json", "learning_curve.csv",
                 "checkpoints/latest/COMPLETE", "checkpoints/latest/state.pt"):
        assert (run / name).exists(), name
    assert list(run.glob("wandb/offline-run-*")), "wandb offline run missing"
    scalars = run / "csv" / "indoor1q" / "scalars"
    assert (scalars / "eval" / "success_rate.csv").exists() or (scalars / "eval/success_rate.csv").exists()
    ev = json.loads((run / "eval.json").read_text())
    assert ev["counters"]["updates"] == 20
    assert set(ev["results"]) >= {"dynamics", "kinematics"}
    assert ev["results"]["dynamics"]["n_worlds"] == 4

    first = load_checkpoint(run)
    assert first["counters"]["updates"] == 20
    # resume with a larger budget: counters, buffer and weights continue
    res = _cli(run / "ignored", f"resume={run}", "trainer.max_updates=30")
    assert res.returncode == 0, res.stderr[-3000:]
    second = load_checkpoint(run)
    c1, c2 = first["counters"], second["counters"]
    assert c2["updates"] == 30
    assert c2["frames"] > c1["frames"] and c2["transitions"] > c1["transitions"]
    assert c2["replay_size"] == min(5000, c1["replay_size"] + (c2["transitions"] - c1["transitions"]))
    updates = [row["updates"] for row in _curve(run)]
    assert updates == [0, 10, 20, 30]
    # the run dir's config says what it trained with; the change is logged
    saved = OmegaConf.load(run / "config.yaml")
    assert saved.trainer.max_updates == 30 and saved.resume is None
    (entry,) = yaml.safe_load((run / "resumes.yaml").read_text())
    assert entry["updates"] == 20 and entry["changed"]["trainer.max_updates"] == [20, 30]
    # a bad override on resume fails naming the key and leaves config.yaml as it was
    before = (run / "config.yaml").read_text()
    res = _cli(run / "ignored", f"resume={run}", "trainer.max_updates=-5")
    assert res.returncode != 0 and "trainer.max_updates" in res.stderr
    assert (run / "config.yaml").read_text() == before
    assert len(yaml.safe_load((run / "resumes.yaml").read_text())) == 1


def _curve(run: Path):
    import csv

    with open(run / "learning_curve.csv") as fh:
        return [{k: float(v) for k, v in r.items() if v} for r in csv.DictReader(fh)]


def test_resume_restores_state_exactly(tmp_path):
    from runway_rl.train import build_components, train

    cfg = _compose()
    cfg, run, _ = prepare_run(cfg, run_dir=tmp_path / "a")
    train(cfg, run)
    state = load_checkpoint(run)
    # rebuilding from the checkpoint gives exactly the saved learner and replay
    parts = build_components(cfg, run, resume=True)
    restored = parts.learner.state_dict()
    assert restored["n_updates"] == state["learner"]["n_updates"] == 20
    for k, v in restored["loss"].items():  # networks and target networks
        assert torch.equal(v, state["learner"]["loss"][k]), k
    opt = restored["critic_optim"]["state"]
    for i, s in opt.items():
        assert torch.equal(s["exp_avg"], state["learner"]["critic_optim"]["state"][i]["exp_avg"])
    assert len(parts.replay) == state["counters"]["replay_size"]
    assert parts.counters == state["counters"]


def test_same_seed_same_first_evaluation(tmp_path):
    from runway_rl.train import train

    rows = []
    for name in ("a", "b"):
        cfg = _compose("trainer.max_updates=10", "collector.sync=true")
        cfg, run, _ = prepare_run(cfg, run_dir=tmp_path / name)
        train(cfg, run)
        rows.append(_curve(run)[1])  # the first evaluation after training updates
    for key in ("success_rate", "mean_return", "tiles_left_mean"):
        assert rows[0][key] == rows[1][key], key


def test_missing_and_corrupt_checkpoints_are_clear(tmp_path):
    cfg = _compose(f"resume={tmp_path / 'nope'}")
    with pytest.raises(CheckpointError, match="not a run directory"):
        prepare_run(cfg, overrides=[])
    run = tmp_path / "r"
    (run / "checkpoints" / "latest").mkdir(parents=True)
    (run / "config.yaml").write_text("name: x\n")
    cfg = _compose(f"resume={run}")
    with pytest.raises(CheckpointError, match="no complete checkpoint"):
        prepare_run(cfg, overrides=[])
    (run / "checkpoints" / "latest" / "COMPLETE").write_text("")
    (run / "checkpoints" / "latest" / "state.pt").write_bytes(b"not a checkpoint")
    before = (run / "checkpoints" / "latest" / "state.pt").read_bytes()
    with pytest.raises(CheckpointError, match="unreadable"):
        load_checkpoint(run)
    assert (run / "checkpoints" / "latest" / "state.pt").read_bytes() == before


def test_sigkill_then_resume_loses_at_most_one_interval(tmp_path):
    run = tmp_path / "k"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "WANDB_MODE": "offline"}
    cmd = [sys.executable, "-m", "runway_rl.train", *TINY, f"hydra.run.dir={run}",
           "trainer.max_updates=100000", "trainer.checkpoint_every=10", "eval.every_updates=50"]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.time() + 180
        while time.time() < deadline:
            if (run / "checkpoints" / "latest" / "COMPLETE").exists():
                st = load_checkpoint(run)
                if st["counters"]["updates"] >= 20:
                    break
            time.sleep(0.5)
        else:
            pytest.fail("no checkpoint within 180 s")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    killed_at = load_checkpoint(run)["counters"]["updates"]
    assert killed_at >= 20
    res = _cli(run / "ignored", f"resume={run}", f"trainer.max_updates={killed_at + 10}")
    assert res.returncode == 0, res.stderr[-3000:]
    assert load_checkpoint(run)["counters"]["updates"] == killed_at + 10


def test_collector_is_shut_down_on_exception(tmp_path, monkeypatch, collector_procs):
    import runway_rl.train as train_mod

    seen = collector_procs
    def boom(*args, **kwargs):
        raise RuntimeError("learner exploded")

    cfg = _compose()
    cfg, run, _ = prepare_run(cfg, run_dir=tmp_path / "e")
    parts = train_mod.build_components(cfg, run, resume=False)
    monkeypatch.setattr(parts.learner, "update", boom)
    with pytest.raises(RuntimeError, match="learner exploded"):
        train_mod.train(cfg, run, parts=parts)
    assert seen["procs"], "collector never started"
    for p in seen["procs"]:
        p.join(timeout=10)
        assert not p.is_alive(), "a collector worker outlived the exception"
    assert not _children_of(os.getpid()) or all(
        not Path(f"/proc/{c}").exists() for c in _children_of(os.getpid())
        if c in {p.pid for p in seen["procs"]})


def test_cuda_request_without_cuda_is_an_error(tmp_path):
    if torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    from runway_rl.train import train

    cfg = _compose("device=cuda")
    cfg, run, _ = prepare_run(cfg, run_dir=tmp_path / "c")
    with pytest.raises(RuntimeError, match="CUDA is not available"):
        train(cfg, run)


def test_dead_worker_stops_cleanly_with_a_checkpoint(tmp_path, monkeypatch, collector_procs):
    import runway_rl.train as train_mod

    seen = collector_procs
    cfg = _compose("trainer.max_updates=1000")
    cfg, run, _ = prepare_run(cfg, run_dir=tmp_path / "w")
    parts = train_mod.build_components(cfg, run, resume=False)
    real_update = parts.learner.update

    def update(sample):
        if parts.counters["updates"] == 12 and seen["procs"][0].is_alive():
            os.kill(seen["procs"][0].pid, signal.SIGKILL)
            seen["procs"][0].join(timeout=10)  # the death is seen before the next weight push
        return real_update(sample)

    monkeypatch.setattr(parts.learner, "update", update)
    with pytest.raises(train_mod.CollectorFailure, match=f"resume={run}"):
        train_mod.train(cfg, run, parts=parts)
    state = load_checkpoint(run, replay=parts.replay)
    assert state["counters"]["updates"] >= 12
    assert state["counters"]["replay_size"] == len(parts.replay) > 0
    for p in seen["procs"]:
        p.join(timeout=10)
        assert not p.is_alive()


def _group_alive(pgid: int) -> list[int]:
    out = subprocess.run(["pgrep", "-g", str(pgid)], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


@pytest.mark.parametrize("sig, code, to_group", [(signal.SIGINT, 130, True),
                                                 (signal.SIGTERM, 143, False)])
def test_ctrl_c_and_sigterm_checkpoint_stop_workers_and_resume(tmp_path, sig, code, to_group):
    """A terminal's Ctrl-C reaches the whole process group; SIGTERM (SLURM) the learner."""
    run = tmp_path / "i"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "WANDB_MODE": "offline"}
    cmd = [sys.executable, "-m", "runway_rl.train", *TINY, f"hydra.run.dir={run}",
           "trainer.max_updates=100000", "trainer.checkpoint_every=100000",
           "eval.every_updates=100000"]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        deadline = time.time() + 180
        rows = run / "csv" / "indoor1q" / "scalars" / "train" / "frames.csv"
        while time.time() < deadline:  # logged every 5 updates: training is under way
            if rows.exists() and len(rows.read_text().splitlines()) >= 3:
                break
            time.sleep(0.3)
        else:
            pytest.fail("training did not start within 180 s")
        (os.killpg if to_group else os.kill)(proc.pid, sig)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == code, err[-3000:]
    log = (run / "train.log").read_text()  # Hydra's job log
    assert f"stopped by {sig.name}" in log and f"resume={run}" in log, log[-2000:]
    assert not (run / "eval.json").exists()  # no final evaluation of an interrupted run
    deadline = time.time() + 15
    while _group_alive(proc.pid) and time.time() < deadline:
        time.sleep(0.2)
    left = {p: Path(f"/proc/{p}/cmdline").read_bytes().replace(b"\0", b" ")[:200]
            for p in _group_alive(proc.pid) if Path(f"/proc/{p}/cmdline").exists()}
    assert not left, f"processes outlived the interrupt: {left}"
    stopped_at = load_checkpoint(run)["counters"]["updates"]
    assert stopped_at >= 10
    res = _cli(run / "ignored", f"resume={run}", f"trainer.max_updates={stopped_at + 10}")
    assert res.returncode == 0, res.stderr[-3000:]
    assert load_checkpoint(run)["counters"]["updates"] == stopped_at + 10
