"""collector.backend=ray: a local cluster the run starts and stops, and an existing
two-node cluster the run joins, loses a node of mid-run, and resumes on."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT, TINY, cli_env, compose

from runway_rl.training.checkpoint import load_checkpoint
from runway_rl.training.resume import prepare_run

ray = pytest.importorskip("ray", reason="Ray is an optional extra: pip install -e '.[distributed]'")

RAY = ["collector=ray", "collector.workers=2", "collector.ray.num_cpus_per_worker=0.5",
       "trainer.updates_per_frame=0.1"]


def _ray_processes() -> list[str]:
    out = subprocess.run(["pgrep", "-af", "raylet|gcs_server"], capture_output=True, text=True,
                         check=False)
    return [line for line in out.stdout.splitlines() if "pgrep" not in line]


def test_two_ray_workers_train_indoor1q(tmp_path, monkeypatch):
    from runway_rl.d4pg.transitions import TransitionBuilder
    from runway_rl.train import train

    sizes = []
    real = TransitionBuilder.__call__

    def spy(self, batch):
        sizes.append(batch.numel())
        return real(self, batch)

    monkeypatch.setattr(TransitionBuilder, "__call__", spy)
    cfg, run, _ = prepare_run(compose(*TINY, *RAY), run_dir=tmp_path / "r")
    result = train(cfg, run)
    assert result["counters"]["updates"] == 20
    # sync: every batch stacks both workers' 64 world-steps
    assert sizes and all(s == 2 * 64 for s in sizes)
    assert result["counters"]["frames"] == 128 * len(sizes)
    assert load_checkpoint(run)["counters"]["updates"] == 20
    assert not _ray_processes(), "the local Ray cluster outlived the run"


def test_joined_two_node_cluster_loses_a_node_then_resumes(tmp_path):
    """``collector.ray.address=`` joins a cluster of two nodes (``ray.cluster_utils``), one
    worker on each; removing a node mid-run stops the run with a checkpoint, and
    ``resume=`` continues once a node has replaced it. In a fresh process (a second
    Ray runtime in one process can hang), with a deadline: a hang fails, never blocks."""
    res = subprocess.run([sys.executable, __file__, str(tmp_path)], capture_output=True,
                         text=True, timeout=420, env=cli_env(), cwd=ROOT, check=False)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-4000:]
    assert "NODE-LOSS-SCENARIO-OK" in res.stdout
    assert not _ray_processes(), "the test's Ray cluster outlived it"


def _node_loss_scenario(tmp: Path) -> None:
    from ray.cluster_utils import Cluster

    import runway_rl.train as train_mod

    # one CPU per node and per worker: the two workers must land on different nodes;
    # a fast health check: a removed node is declared dead within ~2 s
    cluster = Cluster(initialize_head=True, head_node_args={
        "num_cpus": 1, "_system_config": {"health_check_initial_delay_ms": 0,
                                          "health_check_period_ms": 500,
                                          "health_check_failure_threshold": 3}})
    try:
        second = cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        join = [*TINY, *RAY, f"collector.ray.address={cluster.address}",
                "collector.ray.num_cpus_per_worker=1", "trainer.max_updates=1000"]
        seen = {}
        real_make = train_mod.make_collector

        def spy(*args, **kwargs):
            seen["collector"] = col = real_make(*args, **kwargs)
            return col

        train_mod.make_collector = spy
        cfg, run, _ = prepare_run(compose(*join), run_dir=tmp / "run")
        parts = train_mod.build_run(cfg, run)
        real_update = parts.learner.update

        def update(sample):
            if parts.counters["updates"] == 12 and "nodes" not in seen:
                where = [actor.__ray_call__.remote(
                    lambda self: ray.get_runtime_context().get_node_id())
                    for actor in seen["collector"].remote_collectors]
                seen["nodes"] = set(ray.get(where, timeout=60))
                cluster.remove_node(second, allow_graceful=False)
            return real_update(sample)

        parts.learner.update = update
        try:
            train_mod.train(cfg, run, parts=parts)
        except train_mod.CollectorFailure as err:
            assert f"resume={run}" in str(err), err
        else:
            raise AssertionError("the run went on after losing a node")
        assert len(seen["nodes"]) == 2, f"workers not on both nodes: {seen['nodes']}"
        stopped = load_checkpoint(run)["counters"]
        assert stopped["updates"] >= 12 and stopped["replay_size"] > 0, stopped
        cluster.add_node(num_cpus=1)  # a machine replaces the lost one
        cluster.wait_for_nodes()
        target = stopped["updates"] + 10
        res = subprocess.run([sys.executable, "-m", "runway_rl.train", f"resume={run}",
                              f"trainer.max_updates={target}", f"hydra.run.dir={tmp / 'h'}"],
                             capture_output=True, text=True, timeout=240, cwd=ROOT,
                             env={**os.environ, "OMP_NUM_THREADS": "1"}, check=False)
        assert res.returncode == 0, res.stderr[-3000:]
        assert load_checkpoint(run)["counters"]["updates"] == target
    finally:
        if ray.is_initialized():
            ray.shutdown()
        cluster.shutdown()
    print("NODE-LOSS-SCENARIO-OK")


if __name__ == "__main__":
    _node_loss_scenario(Path(sys.argv[1]))
