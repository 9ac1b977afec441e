"""Median ensembles of trained actors: the median per action component, the ensemble
directory (``ensemble.json``), its errors, ONNX, the ground station's fast path, the CLI."""

from __future__ import annotations

import json
import shutil

import pytest
import torch
from torch import nn

from runway_rl.d4pg.median_ensemble import MedianEnsembleActor
from runway_rl.d4pg.networks import ACTION_KEY, OBS_KEY, policy_parts, squash
from runway_rl.envs import RunwayInspectionEnv, preset
from runway_rl.training.artifacts import (
    PolicyArtefact,
    ensemble_members,
    load_policy,
    write_ensemble,
)
from runway_rl.training.config_error import ConfigError

TASK = preset("indoor", tiles_long=2, tiles_wide=2, max_steps=20)
ART = PolicyArtefact(TASK, (8,), "relu")


def constant_actor(raw: tuple[float, float], art=ART):
    """An actor whose MLP outputs ``raw`` [A] for every observation (last layer: zero
    weights, bias = raw)."""
    actor = art.build()
    last = [m for m in policy_parts(actor)[0].modules() if isinstance(m, nn.Linear)][-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.copy_(torch.tensor(raw))
    return actor


def save_run(path, actor, art=ART):
    path.mkdir(parents=True)
    art.save(path / "policy.pt", actor)
    return path


def test_median_is_taken_per_component():
    """Raw outputs (x, y): (-1, 3), (0.5, -2), (2, 0). The median action takes x from the
    second member and y from the third: a mix that is no single member's action."""
    ens = MedianEnsembleActor([constant_actor(r) for r in ((-1, 3), (0.5, -2), (2, 0))])
    _, low, high = policy_parts(ens.members[0])
    obs = torch.randn(5, 3, RunwayInspectionEnv(TASK, batch_size=1).obs_dim)
    want = squash(torch.tensor([0.5, 0.0]), low, high).expand(5, 3, 2)
    assert torch.allclose(ens.act(obs), want, atol=1e-6)
    # the TensorDict path writes the same action
    from tensordict import TensorDict

    td = TensorDict({OBS_KEY: obs}, batch_size=(5, 3))
    assert torch.equal(ens(td).get(ACTION_KEY), ens.act(obs))
    # x is 0.5 -> mid-range of the bounds' upper half: the value itself, hand-computed
    x = low[0] + (high[0] - low[0]) * (torch.tanh(torch.tensor(0.5)) + 1) / 2
    assert abs(float(ens.act(obs)[0, 0, 0].detach()) - float(x)) < 1e-5


def test_even_count_takes_the_lower_median_and_one_member_is_itself():
    actors = [constant_actor(r) for r in ((1, 1), (-1, 2), (0, -3), (3, 0))]
    obs = torch.randn(7, RunwayInspectionEnv(TASK, batch_size=1).obs_dim)
    acts = torch.stack([squash(policy_parts(a)[0](obs), *policy_parts(a)[1:]) for a in actors])
    assert torch.equal(MedianEnsembleActor(actors).act(obs), acts.median(0).values)
    single = PolicyArtefact(TASK, (8,), "relu").build()  # random weights
    got = MedianEnsembleActor([single]).act(obs)
    assert torch.equal(got, squash(policy_parts(single)[0](obs), *policy_parts(single)[1:]))


def test_members_of_another_shape_or_bounds_are_refused():
    other = PolicyArtefact(preset("indoor", max_steps=20), (8,), "relu").build()  # more tiles
    with pytest.raises(ValueError, match="member 1 has another observation size"):
        MedianEnsembleActor([constant_actor((0, 0)), other])
    with pytest.raises(ValueError, match="at least one actor"):
        MedianEnsembleActor([])
    with pytest.raises(ValueError, match="make_actor"):
        MedianEnsembleActor([nn.Linear(3, 2)])


def test_ensemble_directory_loads_anywhere_it_is_moved(tmp_path):
    runs = [save_run(tmp_path / "results" / f"m{i}", constant_actor(r))
            for i, r in enumerate(((-1, 3), (0.5, -2), (2, 0)))]
    out = tmp_path / "results" / "ens"
    write_ensemble(out, runs)
    doc = json.loads((out / "ensemble.json").read_text())
    assert doc == {"combine": "median", "members": ["../m0", "../m1", "../m2"]}
    ens, cfg = load_policy(out)
    assert isinstance(ens, MedianEnsembleActor) and len(ens) == 3 and cfg == TASK
    obs = torch.randn(4, RunwayInspectionEnv(TASK, batch_size=1).obs_dim)
    moved = tmp_path / "elsewhere"
    shutil.copytree(tmp_path / "results", moved)
    shutil.rmtree(tmp_path / "results")
    again, _ = load_policy(moved / "ens")
    assert ensemble_members(moved / "ens")[0] == moved / "ens" / "../m0"
    assert torch.equal(again.act(obs), ens.act(obs))


def test_bad_members_are_named(tmp_path):
    good = save_run(tmp_path / "a", constant_actor((0, 0)))
    other_task = PolicyArtefact(TASK.replace(max_steps=30), (8,), "relu")
    other = save_run(tmp_path / "b", other_task.build(), other_task)
    with pytest.raises(ValueError, match=r"member .*b was trained on another task .*max_steps: 30"):
        write_ensemble(tmp_path / "e1", [good, other])
    assert not (tmp_path / "e1").exists()  # nothing written
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match=r"member .*empty is not a trained run \(no policy.pt\)"):
        write_ensemble(tmp_path / "e2", [good, tmp_path / "empty"])
    write_ensemble(tmp_path / "e3", [good])
    with pytest.raises(ValueError, match=r"member .*e3 is not a trained run \(an ensemble\)"):
        write_ensemble(tmp_path / "e4", [good, tmp_path / "e3"])
    with pytest.raises(ValueError, match="combine must be one of"):
        write_ensemble(tmp_path / "e5", [good], combine="mean")
    (tmp_path / "e6").mkdir()
    (tmp_path / "e6" / "ensemble.json").write_text("{\"combine\": \"median\"}")
    with pytest.raises(ValueError, match="not an ensemble file"):
        load_policy(tmp_path / "e6")


def test_onnx_export_of_an_ensemble_agrees_with_torch():
    pytest.importorskip("onnx")
    pytest.importorskip("onnxruntime")
    from runway_rl.runtime.onnx_actor import (
        OnnxActor,
        export_onnx,
        max_action_gap,
        sample_observations,
    )

    torch.manual_seed(0)
    art = PolicyArtefact(TASK, (16, 16), "relu")
    ens = MedianEnsembleActor([art.build(final_init=None) for _ in range(3)]).eval()
    dim = RunwayInspectionEnv(TASK, batch_size=1).obs_dim
    onnx_actor = OnnxActor(export_onnx(ens, TASK, dim))
    obs = sample_observations(TASK, 2000, seed=0)
    assert max_action_gap(ens, onnx_actor, obs) / TASK.accel_max < 1e-5


def test_ground_station_and_lookahead_fly_an_ensemble_as_its_member():
    """The guide's fast path calls the ensemble's ``act``; the lookahead over an ensemble of
    one member flies exactly as the lookahead over the member."""
    from runway_rl.evaluation.harness import evaluate
    from runway_rl.guidance.rollout import RolloutPlanner
    from runway_rl.runtime.observation_policy import observation_policy

    torch.manual_seed(1)
    member = PolicyArtefact(TASK, (16,), "relu").build(final_init=None).eval()
    ens = MedianEnsembleActor([member])
    assert observation_policy(ens) == ens.act
    stats = [evaluate(TASK, RolloutPlanner(TASK, policy=p), n_worlds=3, seed=5, dynamics="dynamics")
             for p in (member, ens)]
    assert stats[0] == stats[1]


def _members(tiny_run, tmp_path, k=3):
    """k copies of the tiny run, each actor's weights moved by its own noise."""
    runs = []
    for i in range(k):
        run = shutil.copytree(tiny_run, tmp_path / "results" / f"m{i}",
                              ignore=shutil.ignore_patterns("checkpoints", "wandb", "*.log"))
        blob = torch.load(run / "policy.pt", weights_only=False)
        g = torch.Generator().manual_seed(i)
        blob["actor"] = {k_: v + 0.05 * torch.randn(v.shape, generator=g) if v.is_floating_point()
                         else v for k_, v in blob["actor"].items()}
        torch.save(blob, run / "policy.pt")
        runs.append(run)
    return runs


def test_ensemble_cli_writes_evaluates_and_never_overwrites(tiny_run, tmp_path):
    import runway_rl.ensemble as cli
    from runway_rl.evaluate import run as evaluate_run
    from runway_rl.experiments import compose_config

    runs = _members(tiny_run, tmp_path)
    before = {r: {p.name: p.read_bytes() for p in r.iterdir() if p.is_file()} for r in runs}
    out = tmp_path / "results" / "ens"
    listed = ",".join(str(r) for r in runs)
    doc = cli.run(compose_config([f"runs=[{listed}]", f"out={out}"], config_name="ensemble"))
    assert {r: {p.name: p.read_bytes() for p in r.iterdir() if p.is_file()} for r in runs} == before
    assert sorted(p.name for p in out.iterdir()) == ["ensemble.json", "eval.json", "eval.md"]
    written = json.loads((out / "eval.json").read_text())
    assert written["name"] == "outdoor2q" and written["n_worlds"] == 4
    from runway_rl.cli import task_name

    assert task_name("indoor1q", run=str(out)) == "outdoor2q"  # names evaluate's output dir
    modes = set(json.loads((tiny_run / "eval.json").read_text())["results"])
    assert set(written["results"]) == modes and set(written["baselines"]["planner"]) == modes
    # evaluate run=out flies the same policy on the same worlds: the same numbers
    again = evaluate_run(compose_config([f"run={out}", "n_worlds=4", "modes=[dynamics]",
                                         f"out={tmp_path / 'again'}"], config_name="evaluate"))
    assert again["results"]["dynamics"] == doc["results"]["dynamics"]
    kept = (out / "eval.json").read_bytes()
    with pytest.raises(ConfigError, match="already exists and is not an empty directory"):
        cli.run(compose_config([f"runs=[{listed}]", f"out={out}"], config_name="ensemble"))
    assert (out / "eval.json").read_bytes() == kept


@pytest.mark.parametrize("overrides, msg", [
    (["runs=[]", "out=X"], "runs must list the member run directories"),
    (["runs=[/nope/a]", "out=X"], "runs: no such run directory: /nope/a"),
    (["runs=[RUN,RUN]", "out=X"], "runs lists a directory twice"),
    (["runs=[RUN]"], "out=<directory> is required"),
])
def test_ensemble_cli_errors_name_the_key(tiny_run, tmp_path, overrides, msg):
    import runway_rl.ensemble as cli
    from runway_rl.experiments import compose_config

    ov = [o.replace("RUN", str(tiny_run)).replace("out=X", f"out={tmp_path / 'e'}")
          for o in overrides]
    with pytest.raises(ConfigError, match=msg):
        cli.run(compose_config(ov, config_name="ensemble"))
    assert not (tmp_path / "e").exists()


def test_ensemble_cli_refuses_members_on_other_worlds(tiny_run, tmp_path):
    import runway_rl.ensemble as cli
    from runway_rl.experiments import compose_config

    a, b = _members(tiny_run, tmp_path, k=2)
    conf = (b / "config.yaml").read_text()
    assert "  seed: 12345\n" in conf
    (b / "config.yaml").write_text(conf.replace("  seed: 12345\n", "  seed: 99\n", 1))
    with pytest.raises(ConfigError, match=r"m1 evaluates on other worlds than .*m0 \(eval.seed: 99"):
        cli.run(compose_config([f"runs=[{a},{b}]", f"out={tmp_path / 'e'}"], config_name="ensemble"))
    assert not (tmp_path / "e").exists()
