"""The evaluate CLI's ``run``: baselines and a saved policy, JSON + Markdown outputs, errors
(the command line itself: test_figures.py, test_cli.py)."""

import json

import pytest

from runway_rl.envs import preset
from runway_rl.evaluate import run
from runway_rl.experiments import compose_config


def _cfg(*overrides):
    return compose_config(overrides, config_name="evaluate")


def test_baseline_writes_json_and_markdown(tmp_path):
    out = tmp_path / "ev"
    run(_cfg("+experiment=outdoor2q", "guidance=planner", "n_worlds=4", "failure=[0,20.0]",
             f"out={out}"))
    doc = json.loads((out / "eval.json").read_text())
    assert doc["guidance"] == "planner" and doc["name"] == "outdoor2q"
    assert set(doc["results"]) == {"kinematics_failure_20s", "dynamics_failure_20s"}
    r = doc["results"]["dynamics_failure_20s"]
    assert r["n_worlds"] == 4 and r["failure"] == [0, 20.0] and r["dynamics"] == "dynamics"
    assert doc["env"]["n_agents"] == 2 and doc["env"]["length"] == 124.0
    md = (out / "eval.md").read_text().splitlines()
    assert md[0].startswith("| case | guidance | mode | failure | success %")
    assert len(md) == 4 and "| outdoor2q | planner | kinematics | quad 0 at 20 s |" in md[2]
    assert "44.7" in md[2]  # the paper's simulated time beside ours


def test_learned_policy_from_a_run_dir_leaves_the_run_as_it_is(tmp_path):
    from runway_rl.training.artifacts import PolicyArtefact

    art = PolicyArtefact(preset("indoor", max_steps=30), (16,), "relu")
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    art.save(run_dir / "policy.pt", art.build())
    (run_dir / "eval.json").write_text(json.dumps({"name": "x", "counters": {"updates": 7}}))
    before = {p.name: p.read_bytes() for p in run_dir.iterdir()}
    out = tmp_path / "hydra_out"
    doc = run(_cfg(f"run={run_dir}", "n_worlds=3", "modes=[dynamics]"), out_dir=out)
    assert {p.name: p.read_bytes() for p in run_dir.iterdir()} == before  # untouched
    written = json.loads((out / "eval.json").read_text())
    assert written["counters"] == {"updates": 7}  # a copy of the run's own entries
    assert written["results"]["dynamics"]["n_worlds"] == 3 == doc["results"]["dynamics"]["n_worlds"]
    assert doc["env"]["max_steps"] == 30  # the policy's own task, not conf/env
    assert (out / "eval.md").is_file()
    # out= asks for the run's own eval.json to be updated: its entries are kept
    run(_cfg(f"run={run_dir}", "n_worlds=2", "modes=[kinematics]", f"out={run_dir}"))
    updated = json.loads((run_dir / "eval.json").read_text())
    assert updated["counters"] == {"updates": 7} and set(updated["results"]) == {"kinematics"}
    with pytest.raises(ValueError, match="out=<directory>"):
        run(_cfg(f"run={run_dir}", "n_worlds=2"))  # outside the CLI: no default directory


def test_rollout_over_a_run_flies_its_task_and_leaves_the_run_as_it_is(tmp_path):
    """guidance=rollout run=RUN: the lookahead over the run's policy, on the policy's own task
    (the run's name in the output), the base named in eval.json, the run untouched."""
    from runway_rl.training.artifacts import PolicyArtefact

    art = PolicyArtefact(preset("indoor", tiles_long=2, tiles_wide=2, max_steps=20), (16,), "relu")
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    art.save(run_dir / "policy.pt", art.build())
    (run_dir / "config.yaml").write_text("name: tiny2x2\n")
    before = {p.name: p.read_bytes() for p in run_dir.iterdir()}
    doc = run(_cfg("guidance=rollout", f"run={run_dir}", "n_worlds=2", "modes=[dynamics]"),
              out_dir=tmp_path / "out")
    assert {p.name: p.read_bytes() for p in run_dir.iterdir()} == before
    assert doc["guidance"] == "rollout" and doc["rollout_base"] == str(run_dir)
    assert doc["name"] == "tiny2x2" and doc["env"]["max_steps"] == 20
    assert doc["results"]["dynamics"]["n_worlds"] == 2 and "counters" not in doc
    with pytest.raises(ValueError, match="run=.*no such run"):
        run(_cfg("guidance=rollout", f"run={tmp_path / 'nope'}", f"out={tmp_path}"))


@pytest.mark.parametrize("overrides, msg", [
    (["guidance=learned"], "run=<run directory>"),
    (["guidance=spiral"], "guidance must be one of"),
    (["guidance=greedy", "modes=[]"], "modes"),
    (["guidance=greedy", "failure=[0,5.0]"], "n_agents >= 2"),
])
def test_cli_errors(overrides, msg, tmp_path):
    with pytest.raises(ValueError, match=msg):
        run(_cfg(*overrides, f"out={tmp_path}"))
