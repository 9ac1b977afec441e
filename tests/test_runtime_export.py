"""ONNX export of the trained actor: onnxruntime agrees with torch, and flies the mission."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import torch
from runtime_support import POLICY, fly, learned_world, reference, start_of

pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")

from runway_rl.envs import RunwayInspectionEnv
from runway_rl.runtime.guidances import load_guidance
from runway_rl.runtime.onnx_actor import (
    OnnxActor,
    export_onnx,
    max_action_gap,
    sample_observations,
)
from runway_rl.training.artifacts import load_policy


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    actor, cfg = load_policy(POLICY)
    path = tmp_path_factory.mktemp("onnx") / "actor.onnx"
    export_onnx(actor, cfg, RunwayInspectionEnv(cfg, batch_size=1).obs_dim, path)
    return actor, cfg, path


def test_onnx_and_torch_actions_agree_on_10k_observations(exported):
    """Within 1e-5 of the action bound (tanh output units): float32 rounding, both engines
    are ~1.3e-5 m/s² from a float64 evaluation of the same network."""
    actor, cfg, path = exported
    obs = sample_observations(cfg, 10_000, seed=0)
    assert obs.shape == (10_000, 46)
    assert bool((obs[:, :4].abs() > 0.5).any())  # spread over the area, parked quads too
    gap = max_action_gap(actor, OnnxActor(path), obs)
    assert gap / cfg.accel_max <= 1e-5
    other = copy.deepcopy(actor)  # the check would see a different network
    with torch.no_grad():
        next(other.parameters()).add_(1e-3)
    assert max_action_gap(other, OnnxActor(path), obs) / cfg.accel_max > 1e-4


def test_onnx_model_carries_its_task(exported):
    _, cfg, path = exported
    guidance, env_cfg, label = load_guidance("learned", policy="onnx", onnx_file=str(path))
    assert env_cfg == cfg and isinstance(guidance, OnnxActor) and label.startswith("learned:onnx")


def test_onnx_policy_flies_the_inspection(exported, tmp_path):
    """A world the torch policy finishes in-process: onnxruntime flies the same flight up to
    the 1e-5 command differences, which the closed loop grows slowly."""
    actor, cfg, path = exported
    cfg = cfg.replace(dynamics="dynamics")
    start = start_of(cfg, learned_world())
    summary, flight, _, _ = fly(OnnxActor(path), cfg, start, tmp_path)
    ref = reference(actor, cfg, start)
    assert summary["reason"] == "inspected"
    assert summary["solve_time"] == pytest.approx(float(ref.done_time[0]), abs=2.0)
    assert (flight.positions[:50] - ref.positions[:50]).abs().max() < 0.01  # m, first 10 s


def test_onnx_from_a_run_without_a_file_is_exported_in_memory():
    guidance, env_cfg, _ = load_guidance("learned", run=POLICY, policy="onnx")
    assert isinstance(guidance, OnnxActor) and env_cfg.n_agents == 2


def test_export_cli_writes_and_checks(tmp_path):
    from hydra import compose, initialize_config_dir

    import runway_rl.export as export_cli

    out = tmp_path / "a.onnx"
    with initialize_config_dir(str((Path(__file__).parents[1] / "conf").resolve()),
                               version_base=None):
        cfg = compose("export", overrides=[f"run={POLICY}", f"out={out}", "check=500"])
        assert export_cli.run(cfg) == 0
        assert OnnxActor(out).obs_dim == 46
        bad = compose("export", overrides=[f"run={POLICY}", "format=tflite"])
        with pytest.raises(ValueError, match="format must be one of"):
            export_cli.run(bad)


def test_export_command_line_writes_a_checked_model(tmp_path):
    """``python -m runway_rl.export run=... out=...``: the command itself, as the README gives it."""
    import os
    import subprocess
    import sys

    out = tmp_path / "actor.onnx"
    res = subprocess.run([sys.executable, "-m", "runway_rl.export", f"run={POLICY}", f"out={out}",
                          "check=200", f"hydra.run.dir={tmp_path}"],
                         cwd=Path(__file__).parents[1], capture_output=True, text=True,
                         env={**os.environ, "OMP_NUM_THREADS": "1"}, timeout=300, check=False)
    assert res.returncode == 0, res.stderr[-2000:]
    assert f"wrote {out}" in res.stdout and "check on 200 observations" in res.stdout
    assert res.stdout.rstrip().endswith(": ok") and OnnxActor(out).obs_dim == 46


def test_onnx_policy_function_is_the_onnx_actor(exported):
    from tensordict import TensorDict

    from runway_rl.runtime.observation_policy import observation_policy

    _, cfg, path = exported
    onnx_actor = OnnxActor(path)
    fn = observation_policy(onnx_actor)
    assert fn == onnx_actor.act  # the session itself, no wrapper
    obs = sample_observations(cfg, 6, seed=1).view(3, 2, -1)
    td = TensorDict({"agents": TensorDict({"observation": obs}, batch_size=[3, 2])},
                    batch_size=[3])
    assert torch.equal(fn(obs), onnx_actor(td).get(("agents", "action")))


def test_onnx_actor_bound_rows_match_session_run(exported):
    """Small batches (the ground station's quads) go through the IO binding: the same
    actions as ``session.run``, for row counts that change between calls, in new tensors
    that a later call does not overwrite; a float64 input is converted as before."""
    from runway_rl.runtime.onnx_actor import BOUND_ROWS

    _, cfg, path = exported
    onnx_actor = OnnxActor(path)
    obs = sample_observations(cfg, 200, seed=2)

    def run(x):
        return torch.from_numpy(onnx_actor.session.run(None, {"observation": x.numpy()})[0])

    first = onnx_actor.act(obs[:2].view(1, 2, -1))
    kept = first.clone()
    for n in (2, 3, 1, 2, BOUND_ROWS, BOUND_ROWS + 1):
        x = obs[n: 2 * n]
        got = onnx_actor.act(x)
        assert got.shape == (n, 2) and torch.equal(got, run(x))
    assert onnx_actor._bound[1].shape[0] == BOUND_ROWS  # the last bound count
    assert torch.equal(first, kept) and torch.equal(first.view(2, 2), run(obs[:2]))
    assert torch.equal(onnx_actor.act(obs[:2].double()), run(obs[:2]))
    for rows in (2, BOUND_ROWS + 1):
        with pytest.raises(ValueError, match="observation has 45 features, the ONNX actor "
                                             "expects 46"):
            onnx_actor.act(obs[:rows, :45])
