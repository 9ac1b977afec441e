"""A run stops cleanly and never hangs: Ctrl-C / SIGTERM, SIGKILL, a dead worker (also one
that dies between the liveness check and the weight push), a learner exception."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from conftest import ROOT, TINY, cli_env, compose, run_config, train_cli

from runway_rl.training.checkpoint import load_checkpoint
from runway_rl.training.collector import WeightPushTimeout, push_weights
from runway_rl.training.interrupt import GracefulStop, workers_ignore_sigint
from runway_rl.training.resume import prepare_run


def _start_cli(run: Path, *overrides: str) -> subprocess.Popen:
    """A tiny training CLI in its own process group (a terminal's group), stderr piped."""
    cmd = [sys.executable, "-m", "runway_rl.train", *TINY, f"hydra.run.dir={run}",
           "trainer.max_updates=100000", *overrides]
    return subprocess.Popen(cmd, cwd=ROOT, env=cli_env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def _wait_for(cond, what: str, timeout: float = 180.0) -> None:
    deadline = time.time() + timeout
    while not cond():
        if time.time() > deadline:
            pytest.fail(f"{what} within {timeout:.0f} s")
        time.sleep(0.3)


def _group_alive(pgid: int) -> list[int]:
    out = subprocess.run(["pgrep", "-g", str(pgid)], capture_output=True, text=True,
                         check=False).stdout
    return [int(p) for p in out.split()]


def test_sigkill_then_resume_loses_at_most_one_interval(tmp_path):
    run = tmp_path / "k"
    proc = _start_cli(run, "trainer.checkpoint_every=10", "eval.every_updates=50")
    try:
        def checkpointed() -> bool:
            if not (run / "checkpoints" / "latest" / "COMPLETE").exists():
                return False
            try:
                return load_checkpoint(run)["counters"]["updates"] >= 20
            except Exception:  # noqa: BLE001 - caught mid-swap: look again
                return False

        _wait_for(checkpointed, "no checkpoint at 20 updates")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
    killed_at = load_checkpoint(run)["counters"]["updates"]
    assert killed_at >= 20
    res = train_cli(run / "ignored", f"resume={run}", f"trainer.max_updates={killed_at + 10}")
    assert res.returncode == 0, res.stderr[-3000:]
    assert load_checkpoint(run)["counters"]["updates"] == killed_at + 10


@pytest.mark.parametrize("sig, code, to_group", [(signal.SIGINT, 130, True),
                                                 (signal.SIGINT, 130, False),
                                                 (signal.SIGTERM, 143, False)],
                         ids=["ctrl-c", "sigint-learner", "sigterm-learner"])
def test_signal_checkpoints_stops_workers_and_leaves_a_resumable_run(tmp_path, sig, code,
                                                                     to_group):
    """A terminal's Ctrl-C reaches the whole process group; ``kill -INT`` or a scheduler's
    SIGTERM the learner alone. Either way: exit code, checkpoint, no process left."""
    from runway_rl.training.build import build_run

    run = tmp_path / "i"
    proc = _start_cli(run, "trainer.checkpoint_every=100000", "eval.every_updates=100000")
    try:
        rows = run / "csv" / "indoor1q" / "scalars" / "train" / "frames.csv"
        _wait_for(lambda: rows.exists() and len(rows.read_text().splitlines()) >= 3,
                  "training did not start")  # logged every 5 updates: under way
        (os.killpg if to_group else os.kill)(proc.pid, sig)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == code, err[-3000:]
    log = (run / "train.log").read_text()  # Hydra's job log
    assert f"stopped by {sig.name}" in log and f"resume={run}" in log, log[-2000:]
    assert not (run / "eval.json").exists()  # no final evaluation of an interrupted run
    _wait_for(lambda: not _group_alive(proc.pid), "processes outlived the interrupt", 15)
    # what a resume reads: counters, learner and replay of the checkpoint
    restored = build_run(run_config(run), run, resume=True)
    assert restored.counters["updates"] >= 10
    assert len(restored.replay) == restored.counters["replay_size"] > 0


def test_sigint_while_workers_start_is_delivered_after(tmp_path):
    """Workers started inside ``workers_ignore_sigint`` never see SIGINT, and a SIGINT to
    the learner meanwhile is not lost (it once was: SIGINT used to be ignored there)."""
    with GracefulStop() as stop:
        with workers_ignore_sigint():
            child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
            os.kill(os.getpid(), signal.SIGINT)  # blocked in this thread, not ignored
            time.sleep(0.2)
        time.sleep(0.2)  # the handler runs at the next bytecode
        assert stop.requested == signal.SIGINT
    try:
        time.sleep(0.5)  # the interpreter is up: a SIGINT would now be a KeyboardInterrupt
        child.send_signal(signal.SIGINT)
        with pytest.raises(subprocess.TimeoutExpired):
            child.wait(timeout=1.0)  # SIGINT stays blocked in the child
    finally:
        child.kill()
        child.wait()


class _StuckCollector:
    """A collector whose weight push waits for an acknowledgement that never comes."""

    def __init__(self, procs=()):
        self.procs, self.release = list(procs), threading.Event()

    def update_policy_weights_(self):
        self.release.wait()


class _DeadProc:
    name, pid, exitcode = "worker-0", 4242, -9

    def is_alive(self) -> bool:
        return False


def test_weight_push_is_bounded():
    stuck = _StuckCollector()
    t0 = time.monotonic()
    with pytest.raises(WeightPushTimeout, match=r"within 0.3 s"):
        push_weights(stuck, timeout_s=0.3)
    assert time.monotonic() - t0 < 5.0
    stuck.release.set()
    dead = _StuckCollector([_DeadProc()])
    with pytest.raises(WeightPushTimeout, match=r"worker-0 \(pid 4242, exit code -9\)'\] died"):
        push_weights(dead, timeout_s=60.0)  # the dead worker is seen long before the timeout
    dead.release.set()

    class Broken:
        def update_policy_weights_(self):
            raise ValueError("weights of the wrong shape")

    with pytest.raises(ValueError, match="wrong shape"):
        push_weights(Broken())


def test_collector_is_shut_down_on_exception(tmp_path, monkeypatch, collector_procs):
    import runway_rl.training.loop as train_mod

    def boom(*args, **kwargs):
        raise RuntimeError("learner exploded")

    cfg, run, _ = prepare_run(compose(*TINY), run_dir=tmp_path / "e")
    parts = train_mod.build_run(cfg, run, resume=False)
    monkeypatch.setattr(parts.learner, "update", boom)
    with pytest.raises(RuntimeError, match="learner exploded"):
        train_mod.train(cfg, run, parts=parts)
    assert collector_procs["procs"], "collector never started"
    for p in collector_procs["procs"]:
        p.join(timeout=10)
        assert not p.is_alive(), "a collector worker outlived the exception"


@pytest.mark.parametrize("race", [False, True], ids=["seen-before-push", "dies-during-push"])
def test_dead_worker_stops_cleanly_with_a_checkpoint(tmp_path, monkeypatch, collector_procs,
                                                     race):
    """A killed worker stops the run with a checkpoint, whether the learner's liveness check
    sees it or it dies after the check (then the bounded weight push notices)."""
    import runway_rl.training.loop as train_mod

    seen = collector_procs
    cfg, run, _ = prepare_run(compose(*TINY, "trainer.max_updates=1000"), run_dir=tmp_path / "w")
    parts = train_mod.build_run(cfg, run, resume=False)
    real_update = parts.learner.update
    if race:  # the liveness check before the push misses the death
        monkeypatch.setattr(train_mod, "dead_workers", lambda collector: [])

    def update(sample):
        if parts.counters["updates"] == 12 and seen["procs"][0].is_alive():
            os.kill(seen["procs"][0].pid, signal.SIGKILL)
            seen["procs"][0].join(timeout=10)  # dead before the next weight push
        return real_update(sample)

    monkeypatch.setattr(parts.learner, "update", update)
    with pytest.raises(train_mod.CollectorFailure, match=f"resume={run}") as err:
        train_mod.train(cfg, run, parts=parts)
    assert ("WeightPushTimeout" in str(err.value)) == race
    state = load_checkpoint(run, replay=parts.replay)
    assert state["counters"]["updates"] >= 12
    assert state["counters"]["replay_size"] == len(parts.replay) > 0
    for p in seen["procs"]:
        p.join(timeout=10)
        assert not p.is_alive()
