"""Expert iteration after DAgger (``demos.improve_rounds``): the teacher is the lookahead over
the actor being fitted, and the weights kept are the best-scoring of the start and the rounds
on the selection worlds."""

import pytest
import torch

from runway_rl.d4pg import make_actor
from runway_rl.envs import RunwayInspectionEnv, preset


def _tiny_actor(cfg, seed=0):
    env = RunwayInspectionEnv(cfg, batch_size=1)
    torch.manual_seed(seed)
    return make_actor(env.obs_dim, env.agent_action_spec, hidden=(16,)), env


def _params(actor):
    from runway_rl.d4pg.networks import policy_parts

    return [p.detach().clone() for p in policy_parts(actor)[0].parameters()]


def _same(a, b):
    return all(torch.equal(x, y) for x, y in zip(a, b, strict=True))


@pytest.mark.parametrize("best_at", [None, 1, 2])
def test_select_keeps_the_best_scoring_weights_the_start_included(monkeypatch, best_at):
    """Scores given by ``select``: the start (None) or round 1 or 2 scores best, and those
    weights are the ones left in the actor, whatever the rounds' own flights scored."""
    from runway_rl.demos import dagger

    cfg = preset("indoor", tiles_long=2, tiles_wide=2, max_steps=30)
    actor, env = _tiny_actor(cfg)
    weights, calls = {}, []

    def fake_round(actor_, pilot, env_, beta, gen, score_failed=True, should_stop=None,
                   labelled=True, repeat_prob=0.0):
        # the flights always say the last round is best: select must overrule them
        return torch.randn(4, env.obs_dim), torch.randn(4, 2), 1.0, 1.0, torch.zeros(4)

    def select(r):
        calls.append(r)
        weights[r] = _params(actor)
        return (1.0, -5.0) if r == best_at else (0.9, -9.0 + (r or 0))

    monkeypatch.setattr(dagger, "fly_round", fake_round)
    hist = dagger.dagger_pretrain(actor, cfg, "greedy", rounds=3, worlds=2, fit_steps=3,
                                  batch_size=4, lr=1e-2, seed=0, select=select)
    assert calls == [None, 0, 1, 2]
    assert not _same(weights[None], weights[2])  # the fits moved the weights
    assert _same(_params(actor), weights[best_at])
    assert [h.get("selection_score") for h in hist[:3]] == [
        [1.0, -5.0] if r == best_at else [0.9, -9.0 + r] for r in range(3)]


def test_improve_rounds_are_taught_by_the_lookahead_over_the_live_actor(monkeypatch, tmp_path):
    """The rounds' teacher is the rollout planner whose base is the run's actor itself (the
    same object, so it moves with every fit), with the improve_* settings."""
    from runway_rl.demos import dagger
    from runway_rl.guidance.rollout import RolloutPlanner

    seen = {}
    real = dagger.dagger_pretrain

    def spy(actor, env_cfg, guidance, **kw):
        if guidance == "rollout":
            seen.update(kw, actor=actor)
        return real(actor, env_cfg, guidance, **kw)

    monkeypatch.setattr(dagger, "dagger_pretrain", spy)
    teachers = []
    real_make = dagger.make_guidance

    def make(name, cfg, **kw):
        g = real_make(name, cfg, **kw)
        teachers.append(g)
        return g

    monkeypatch.setattr(dagger, "make_guidance", make)
    from conftest import TINY, compose

    from runway_rl.training.loop import train
    from runway_rl.training.resume import prepare_run

    cfg, run, _ = prepare_run(compose(*TINY, "demos.improve_rounds=2", "demos.improve_worlds=3",
                                      "demos.improve_fit_steps=4", "demos.improve_lr=1e-4"),
                              run_dir=tmp_path / "run")
    result = train(cfg, run)
    assert seen["rounds"] == 2 and seen["worlds"] == 3 and seen["fit_steps"] == 4
    assert seen["lr"] == 1e-4 and seen["policy"] is seen["actor"]
    rollout = [t for t in teachers if isinstance(t, RolloutPlanner)]
    assert len(rollout) == 1 and rollout[0].policy is seen["actor"]
    rows = result["pretraining"]
    assert [r["round"] for r in rows if r.get("improve")] == [1, 2, 3]  # after DAgger's 0, 1
    assert [r["round"] for r in rows if not r.get("improve")] == [0, 1]
    from runway_rl.training.artifacts import read_curve

    rounds = [r["dagger_round"] for r in read_curve(run / "learning_curve.csv")]
    # DAgger's round 0, then the two improvement rounds, numbered after it
    assert [r for r in rounds if r is not None] == [0, 1, 2], rounds


def test_improve_rounds_need_dagger_first():
    from conftest import TINY, compose

    from runway_rl.training.validate import ConfigError, validate_config

    with pytest.raises(ConfigError, match=r"demos.improve_rounds needs DAgger first"):
        validate_config(compose(*TINY, "demos.dagger_rounds=0", "demos.improve_rounds=2"))
    with pytest.raises(ConfigError, match=r"demos.improve_lr must be > 0 \(got 0.0\)"):
        validate_config(compose(*TINY, "demos.improve_rounds=1", "demos.improve_lr=0.0"))
    with pytest.raises(ConfigError, match=r"demos.improve_worlds must be >= 1"):
        validate_config(compose(*TINY, "demos.improve_rounds=1", "demos.improve_worlds=0"))


def test_a_run_stopped_in_the_improvement_rounds_resumes_them(tmp_path, monkeypatch, caplog):
    """Ctrl-C once the first improvement round is saved: ``resume=`` continues the improvement
    after that round (DAgger's own rounds are not redone), and the run ends as usual."""
    import os
    import signal

    from conftest import TINY, compose

    from runway_rl.demos import dagger
    from runway_rl.training.interrupt import StopRequested
    from runway_rl.training.loop import dagger_dir, train
    from runway_rl.training.resume import prepare_run

    real = dagger.dagger_pretrain

    def interrupted(*args, **kwargs):
        if args[2] != "rollout":
            return real(*args, **kwargs)
        ask, calls = kwargs["should_stop"], []

        def should_stop():  # Ctrl-C in improvement round 1, once round 0 is saved
            if not calls and (kwargs["state_dir"] / "state.pt").exists():
                calls.append(1)
                os.kill(os.getpid(), signal.SIGINT)
            return ask()

        return real(*args, **{**kwargs, "should_stop": should_stop})

    monkeypatch.setattr(dagger, "dagger_pretrain", interrupted)
    run_dir = tmp_path / "run"
    over = [*TINY, "demos.improve_rounds=2", "demos.improve_worlds=2", "demos.improve_fit_steps=3"]
    cfg, run, _ = prepare_run(compose(*over), run_dir=run_dir)
    with pytest.raises(StopRequested):
        train(cfg, run)
    state = dagger_dir(run) / "improve" / "state.pt"
    assert state.exists() and torch.load(state, weights_only=False)["round"] == 0
    monkeypatch.setattr(dagger, "dagger_pretrain", real)
    cfg, run, resume = prepare_run(compose(*over, f"resume={run}"), overrides=[])
    with caplog.at_level("INFO", logger="runway_rl.demos"):
        result = train(cfg, run, resume=resume)
    assert "DAgger resumes after round 0 of 2" in caplog.text  # the improvement's
    assert "DAgger resumes after round 0 of 1" in caplog.text  # DAgger's: only its last score
    assert [r["round"] for r in result["pretraining"] if r.get("improve")] == [1, 2, 3]
    assert not dagger_dir(run).exists() and (run / "eval.json").exists()
