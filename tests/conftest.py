"""Test-wide settings and the pieces the training tests share.

* one intra-op thread per process (2-core machines: oversubscription makes small tensor
  ops 10-50x slower), wandb never touches the network;
* ``compose(*overrides)``: ``conf/config.yaml`` composed as the train CLI does;
* ``TINY``: the overrides of every tiny training run (a few seconds on 2 cores);
* ``train_cli`` / ``tiny_train``: a tiny run through the CLI (subprocess) or in-process;
* ``tiny_run`` (session): ONE tiny fault-tolerant outdoor2q run, trained once through the
  CLI with wandb (offline) and prioritised replay and exported to ``results/outdoor2q``
  beside it, that the training, best-policy and figure tests read. Never write into it:
  copy it first (``copy_run``).
* ``final_run`` (session): the same config trained again in-process with
  ``eval.select=final`` (same seed: same evaluations; the last weights exported).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

os.environ.setdefault("WANDB_MODE", "offline")
os.environ.setdefault("WANDB_SILENT", "true")

import torch

torch.set_num_threads(1)

ROOT = Path(__file__).resolve().parents[1]

TINY = [
    "collector.workers=1", "collector.envs_per_worker=8", "collector.frames_per_batch=64",
    "replay.warmup=64", "replay.capacity=5000", "algo.batch_size=32", "algo.hidden=[32,32]",
    "algo.n_atoms=11", "trainer.max_updates=20", "trainer.checkpoint_every=10",
    "trainer.updates_per_frame=0.25", "eval.every_updates=10", "eval.n_worlds=4",
    "eval.final_n_worlds=4", "logger.wandb.enabled=false", "logger.log_every=5",
    "trainer.progress=false", "env.max_steps=20",
    # the default recipe, shrunk: one DAgger round on 4 worlds, a small actor, its flights
    "algo.actor_hidden=[32,32]", "algo.actor_warmup=5", "demos.dagger_rounds=1",
    "demos.dagger_worlds=4", "demos.dagger_fit_steps=5", "demos.dagger_batch=32",
    "demos.worlds=4", "demos.steps=20", "demos.dagger_threads=1",
]
# the shared run: two quads, random failures (every final-evaluation mode), PER, wandb
TINY_RUN = ["+experiment=outdoor2q", "replay=prioritized", "logger.wandb.enabled=true"]


def compose(*overrides: str):
    """``conf/config.yaml`` with ``overrides`` (the train CLI's composition)."""
    from runway_rl.experiments import compose_config

    return compose_config(overrides)


def cli_env() -> dict:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "WANDB_MODE": "offline"}
    env.pop("HYDRA_FULL_ERROR", None)
    return env


def train_cli(run_dir: Path, *overrides: str, timeout: float = 300
              ) -> subprocess.CompletedProcess:
    """``python -m runway_rl.train`` with ``TINY`` + ``overrides`` into ``run_dir``."""
    cmd = [sys.executable, "-m", "runway_rl.train", *TINY, f"hydra.run.dir={run_dir}",
           *overrides]
    return subprocess.run(cmd, cwd=ROOT, env=cli_env(), capture_output=True, text=True,
                          timeout=timeout, check=False)


def tiny_train(run_dir: Path, *overrides: str):
    """An in-process tiny training: (config, run dir, result of ``train``)."""
    from runway_rl.training.loop import train
    from runway_rl.training.resume import prepare_run

    cfg, run, _ = prepare_run(compose(*TINY, *overrides), run_dir=run_dir)
    return cfg, run, train(cfg, run)


def run_config(run: Path):
    """The config a run trained with (its ``config.yaml``)."""
    from omegaconf import OmegaConf

    return OmegaConf.load(run / "config.yaml")


def copy_run(run: Path, dest: Path) -> Path:
    """A copy of a run directory to change (resume, corrupt) without touching the original."""
    shutil.copytree(run, dest)
    return dest


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> Path:
    """The shared tiny run's directory (read only; its export is ``../results/outdoor2q``)."""
    root = tmp_path_factory.mktemp("tiny_run")
    run = root / "run"
    res = train_cli(run, *TINY_RUN, f"export={root / 'results' / 'outdoor2q'}")
    assert res.returncode == 0, res.stderr[-3000:]
    return run


@pytest.fixture(scope="session")
def final_run(tmp_path_factory, tiny_run) -> tuple:
    """(config, run dir, result): ``tiny_run``'s config again, in-process, with
    ``eval.select=final`` and wandb off (neither changes what is trained)."""
    return tiny_train(tmp_path_factory.mktemp("final_run") / "run", *TINY_RUN,
                      "logger.wandb.enabled=false", "eval.select=final")


@pytest.fixture
def collector_procs(monkeypatch) -> dict:
    """Records the worker processes of every collector ``train`` builds: {"procs": [...]}."""
    import runway_rl.training.loop as train_mod

    seen: dict = {}
    real = train_mod.make_collector

    def spy(*args, **kwargs):
        col = real(*args, **kwargs)
        seen["procs"] = list(col.procs)
        return col

    monkeypatch.setattr(train_mod, "make_collector", spy)
    return seen
