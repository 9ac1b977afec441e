"""collector.backend=ray: TorchRL's RayCollector on a local 2-worker Ray cluster."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

import runway_rl.training.schema  # noqa: F401
from runway_rl.training.checkpoint import load_checkpoint
from runway_rl.training.resume import prepare_run

ray = pytest.importorskip("ray", reason="Ray is an optional extra: pip install -e '.[distributed]'")

CONF = str(Path(__file__).resolve().parents[1] / "conf")
TINY = [
    "collector=ray", "collector.workers=2", "collector.envs_per_worker=8",
    "collector.frames_per_batch=64", "collector.ray.num_cpus_per_worker=0.5",
    "replay.warmup=64", "replay.capacity=5000", "algo.batch_size=32", "algo.hidden=[32,32]",
    "algo.n_atoms=11", "trainer.checkpoint_every=10", "trainer.updates_per_frame=0.1",
    "eval.every_updates=10", "eval.n_worlds=4", "eval.final_n_worlds=4",
    "logger.wandb.enabled=false", "trainer.progress=false", "env.max_steps=20",
]


def _cfg(tmp_path, name, *overrides):
    with initialize_config_dir(config_dir=CONF, version_base=None):
        cfg = compose(config_name="config", overrides=[*TINY, *overrides])
    return prepare_run(cfg, run_dir=tmp_path / name)[:2]


def _ray_processes() -> list[str]:
    out = subprocess.run(["pgrep", "-af", "raylet|gcs_server"], capture_output=True, text=True)
    return [line for line in out.stdout.splitlines() if "pgrep" not in line]


def test_two_ray_workers_train_indoor1q(tmp_path, monkeypatch):
    import runway_rl.train as train_mod

    sizes = []
    real = train_mod.TransitionBuilder.__call__

    def spy(self, batch):
        sizes.append(batch.numel())
        return real(self, batch)

    monkeypatch.setattr(train_mod.TransitionBuilder, "__call__", spy)
    cfg, run = _cfg(tmp_path, "r", "trainer.max_updates=20")
    result = train_mod.train(cfg, run)
    assert result["counters"]["updates"] == 20
    # sync: every batch stacks both workers' 64 world-steps
    assert sizes and all(s == 2 * 64 for s in sizes)
    assert result["counters"]["frames"] == 128 * len(sizes)
    assert load_checkpoint(run)["counters"]["updates"] == 20
    assert not _ray_processes(), "the local Ray cluster outlived the run"


def test_killed_ray_worker_stops_with_a_checkpoint(tmp_path):
    """Run in a fresh process (a second Ray cluster in one process can hang in TorchRL's
    weight-sync setup), with a deadline so that a hang fails instead of blocking CI."""
    import os
    import sys

    res = subprocess.run([sys.executable, __file__, str(tmp_path)], capture_output=True,
                         text=True, timeout=300, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-3000:]
    assert "KILL-SCENARIO-OK" in res.stdout
    assert not _ray_processes(), "the local Ray cluster outlived the failure"


def _kill_scenario(tmp_path: Path) -> None:
    import ray as ray_mod

    import runway_rl.train as train_mod

    seen = {}
    real = train_mod.make_collector

    def spy(*args, **kwargs):
        seen["collector"] = col = real(*args, **kwargs)
        return col

    train_mod.make_collector = spy
    cfg, run = _cfg(tmp_path, "k", "trainer.max_updates=1000")
    parts = train_mod.build_components(cfg, run)
    real_update = parts.learner.update

    def update(sample):
        if parts.counters["updates"] == 12 and not seen.get("killed"):
            ray_mod.kill(seen["collector"].remote_collectors[0], no_restart=True)
            seen["killed"] = True
        return real_update(sample)

    parts.learner.update = update
    try:
        train_mod.train(cfg, run, parts=parts)
    except train_mod.CollectorFailure as err:
        assert f"resume={run}" in str(err)
    else:
        raise AssertionError("the run went on after its Ray worker was killed")
    state = load_checkpoint(run, replay=parts.replay)
    assert state["counters"]["updates"] >= 12 and state["counters"]["replay_size"] > 0
    print("KILL-SCENARIO-OK")


if __name__ == "__main__":
    import sys

    _kill_scenario(Path(sys.argv[1]))
