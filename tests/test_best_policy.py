"""eval.select=best: the exported policy is the best periodic evaluation's, reported on
the disjoint worlds of eval.seed, and the last weights' results are kept beside it."""

from __future__ import annotations

import json

import torch
from conftest import run_config

from runway_rl.envs.config import preset
from runway_rl.training.artifacts import PolicyArtefact
from runway_rl.training.best_policy import BEST_JSON, BEST_POLICY, BestPolicy
from runway_rl.training.checkpoint import load_checkpoint


def _actor(value: float):
    from runway_rl.d4pg import make_actor
    from runway_rl.envs import RunwayInspectionEnv

    env_cfg = preset("indoor", n_agents=1)
    env = RunwayInspectionEnv(env_cfg, batch_size=1)
    actor = make_actor(env.obs_dim, env.agent_action_spec, hidden=(8,))
    with torch.no_grad():
        for p in actor.parameters():
            p.fill_(value)
    return actor, env_cfg


def test_only_a_better_score_replaces_the_best_and_it_survives_a_restart(tmp_path):
    art = PolicyArtefact(preset("indoor", n_agents=1), (8,), "relu")
    best = BestPolicy(tmp_path, art)
    assert best.info is None and not best.load_into(_actor(0.0)[0])
    a1, _ = _actor(1.0)
    assert best.offer(a1, {"success_rate": 0.5, "mean_return": 10.0}, 100, "online")
    a2, _ = _actor(2.0)
    # lower success loses even with a higher return; equal score does not replace
    assert not best.offer(a2, {"success_rate": 0.4, "mean_return": 99.0}, 200, "online")
    assert not best.offer(a2, {"success_rate": 0.5, "mean_return": 10.0}, 200, "online")
    again = BestPolicy(tmp_path, art)  # e.g. after a resume
    assert again.info["updates"] == 100 and again.best_score == (0.5, 10.0)
    loaded, _ = _actor(0.0)
    assert again.load_into(loaded)
    assert all(torch.all(p == 1.0) for p in loaded.parameters())
    # same success, higher return wins
    assert again.offer(a2, {"success_rate": 0.5, "mean_return": 11.0}, 300, "target")
    assert json.loads((tmp_path / BEST_JSON).read_text())["actor"] == "target"
    assert not list(tmp_path.glob("*.tmp"))


def test_select_best_exports_the_best_and_reports_on_other_worlds(tiny_run):
    from runway_rl.training.artifacts import load_policy
    from runway_rl.training.loop import run_evaluation

    cfg, doc = run_config(tiny_run), json.loads((tiny_run / "eval.json").read_text())
    info = json.loads((tiny_run / BEST_JSON).read_text())
    assert doc["selected"]["policy"] == "best" and doc["selected"]["updates"] == info["updates"]
    assert info["updates"] in (0, 10, 20) and info["actor"] in ("online", "target")
    assert set(doc["final_weights_results"]) == set(doc["results"])
    best_blob = torch.load(tiny_run / BEST_POLICY, weights_only=False)
    policy_blob = torch.load(tiny_run / "policy.pt", weights_only=False)
    for k, v in best_blob["actor"].items():
        assert torch.equal(v, policy_blob["actor"][k]), k
    # the curve's rows are on the curve_seed worlds, the reported ones on eval.seed worlds
    actor, env_cfg = load_policy(tiny_run)
    rep = run_evaluation(actor, env_cfg, cfg, cfg.eval.final_n_worlds, "dynamics", None)
    assert rep["mean_return"] == doc["results"]["dynamics"]["mean_return"]
    sel = run_evaluation(actor, env_cfg, cfg, cfg.eval.n_worlds, seed=cfg.eval.curve_seed)
    assert sel["success_rate"] == info["success_rate"]
    assert sel["mean_return"] == info["mean_return"]


def test_select_final_keeps_the_last_weights(final_run):
    _, run, doc = final_run
    assert doc["selected"] == {"policy": "final", "updates": 20}
    assert "final_weights_results" not in doc
    last = load_checkpoint(run)["actor"]  # the weights the run ended with
    exported = torch.load(run / "policy.pt", weights_only=False)["actor"]
    assert all(torch.equal(v, last[k]) for k, v in exported.items())
