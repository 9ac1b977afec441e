"""collector.backend=ray: a run joins an existing two-node cluster, loses a node mid-run,
and resumes on a local cluster of its own."""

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


def _ray_processes() -> list[str]:
    out = subprocess.run(["pgrep", "-af", "raylet|gcs_server"], capture_output=True, text=True,
                         check=False)
    return [line for line in out.stdout.splitlines() if "pgrep" not in line]


def test_node_loss_on_a_joined_cluster_then_resume_on_a_local_one(tmp_path):
    """``collector.ray.address=`` joins a cluster of two nodes (``ray.cluster_utils``), one
    worker on each; removing a node mid-run stops the run with a checkpoint; ``resume=``
    with ``collector.ray.address=null`` continues on a local cluster the run starts and
    stops. Sync batches stack both workers' 64 world-steps. In a fresh process (a second
    Ray runtime in one process can hang), with a deadline: a hang fails, never blocks."""
    res = subprocess.run([sys.executable, __file__, str(tmp_path)], capture_output=True,
                         text=True, timeout=420, env=cli_env(), cwd=ROOT, check=False)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-4000:]
    assert "NODE-LOSS-SCENARIO-OK" in res.stdout
    assert not _ray_processes(), "a Ray cluster outlived the test"


def _node_loss_scenario(tmp: Path) -> None:
    from ray.cluster_utils import Cluster

    import runway_rl.training.loop as train_mod

    # one CPU per node and per worker: the two workers must land on different nodes;
    # a fast health check: a removed node is declared dead within ~2 s
    cluster = Cluster(initialize_head=True, head_node_args={
        "num_cpus": 1, "_system_config": {"health_check_initial_delay_ms": 0,
                                          "health_check_period_ms": 500,
                                          "health_check_failure_threshold": 3}})
    try:
        second = cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        join = [*TINY, "collector=ray", "collector.workers=2", "trainer.updates_per_frame=0.1",
                f"collector.ray.address={cluster.address}", "collector.ray.num_cpus_per_worker=1",
                "trainer.max_updates=1000"]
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
        assert stopped["frames"] == 2 * 64 * stopped["batches"], stopped  # sync: K·64 each
    finally:
        if ray.is_initialized():
            ray.shutdown()
        cluster.shutdown()
    target = stopped["updates"] + 10
    res = subprocess.run([sys.executable, "-m", "runway_rl.train", f"resume={run}",
                          "collector.ray.address=null", "collector.ray.num_cpus_per_worker=0.5",
                          f"trainer.max_updates={target}", f"hydra.run.dir={tmp / 'h'}"],
                         capture_output=True, text=True, timeout=240, cwd=ROOT,
                         env={**os.environ, "OMP_NUM_THREADS": "1"}, check=False)
    assert res.returncode == 0, res.stderr[-3000:]
    resumed = load_checkpoint(run)["counters"]
    assert resumed["updates"] == target
    assert resumed["frames"] - stopped["frames"] == 2 * 64 * (resumed["batches"]
                                                              - stopped["batches"]) > 0
    print("NODE-LOSS-SCENARIO-OK")


if __name__ == "__main__":
    _node_loss_scenario(Path(sys.argv[1]))
