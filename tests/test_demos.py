"""Demonstrations: their transitions follow the env's semantics, the batch holds the
configured share of them, the Q-filter keeps exactly the demonstrations the critic
prefers, and the behaviour-cloning gradient reaches the actor only."""

import itertools
import warnings

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded

from runway_rl.d4pg import D4PGLearner, D4PGLoss, TransitionBuilder, make_actor, make_critic
from runway_rl.demos import demonstration_transitions, make_demo_buffer
from runway_rl.envs import RunwayInspectionEnv, preset
from runway_rl.guidance import make_guidance
from runway_rl.training.artifacts import read_curve


def _two_quads_failing():
    return preset("outdoor", n_agents=2, failure_prob=1.0, failure_window=4.0, max_steps=40)


def test_failed_quads_are_excluded_and_windows_are_the_trainings():
    cfg, builder = _two_quads_failing(), TransitionBuilder(gamma=0.9, n_steps=3)
    trans = demonstration_transitions(cfg, "greedy", worlds=6, steps=60, seed=3,
                                      builder=builder)
    # the same flight by hand: the env's rollout of the same seeded worlds, every agent-step
    env = RunwayInspectionEnv(cfg, batch_size=6, seed=3)
    with torch.no_grad():
        ro = env.rollout(60, make_guidance("greedy", cfg), break_when_any_done=False,
                         break_when_all_done=False)
    alive = ro["next", "agents", "alive"]
    assert (~alive).any() and ro["next", "done"].any()  # failures and restarts happened
    assert trans.numel() == int(alive.sum())  # one transition per agent-step alive after it
    parked = (env.park / env.p_scale).float()
    for key in [("agents", "observation"), ("next", "agents", "observation")]:
        assert not torch.isclose(trans[key][:, :2], parked, atol=1e-6).all(-1).any()
    k = trans["steps_to_next_obs"].squeeze(-1)
    assert ((k >= 1) & (k <= 3)).all() and (k == 3).float().mean() > 0.5
    torch.testing.assert_close(trans["gamma"].squeeze(-1), 0.9 ** k.float())
    # the demonstrator's commands are what the transitions store
    a = trans["agents", "action"]
    assert a.abs().max() <= cfg.accel_max and a.abs().max() > 0.5 * cfg.accel_max


def test_noise_changes_the_commands_within_bounds():
    cfg, builder = preset("indoor", max_steps=30), TransitionBuilder(0.9, 3)
    clean = demonstration_transitions(cfg, "planner", worlds=4, steps=30, seed=1,
                                      builder=builder, replan="step")
    noisy = demonstration_transitions(cfg, "planner", worlds=4, steps=30, seed=1,
                                      builder=builder, replan="step", noise=0.3)
    assert clean.numel() == noisy.numel()
    a, b = clean["agents", "action"], noisy["agents", "action"]
    assert not torch.allclose(a, b) and b.abs().max() <= cfg.accel_max


def _loss(obs=3):
    torch.manual_seed(0)
    spec = Bounded(-2.0, 2.0, (2,))
    actor, critic = make_actor(obs, spec, hidden=(8,)), make_critic(obs, 2, n_atoms=5,
                                                                     hidden=(8, 8))
    return actor, critic, D4PGLoss(actor, critic, v_min=0.0, v_max=4.0, n_atoms=5)


def _q_rises_with_ax(actor, critic):
    """Actor mu(s) = 0 everywhere; critic logits = (0, 0, 0, 0, a_x) whatever the state,
    so the expected return increases with the action's x component."""
    with torch.no_grad():
        for p in list(actor.parameters()) + list(critic.parameters()):
            p.zero_()
        critic.module.join_action.weight[:, 0] = 1.0  # h = relu(a_x) on every unit
        critic.module.head.weight[-1, :] = 1.0 / critic.module.head.weight.shape[1]
        critic.module.join_state.bias.fill_(3.0)  # keeps the relu open for a_x > -3
        critic.module.head.bias[-1] = -3.0


def _batch(actions, demo):
    n = len(actions)
    return TensorDict({
        "agents": {"observation": torch.randn(n, 3), "action": torch.tensor(actions)},
        "next": {"agents": {"observation": torch.randn(n, 3), "reward": torch.zeros(n, 1)},
                 "terminated": torch.ones(n, 1, dtype=torch.bool)},
        "gamma": torch.ones(n, 1), "demo": torch.tensor(demo)}, [n])


def test_q_filter_keeps_exactly_the_demonstrations_the_critic_prefers():
    actor, critic, loss = _loss()
    _q_rises_with_ax(actor, critic)
    actions = [[1.0, 0.5], [-1.0, 1.0], [0.5, -2.0], [-0.2, 0.0], [2.0, 2.0]]
    demo = [True, True, True, True, False]  # the last one is collected data
    out = loss.losses(**loss.tensors(_batch(actions, demo)), bc_weight=1.0)
    # mu = (0, 0): Q(s, a) > Q(s, mu) exactly where a_x > 0 -> demonstrations 0 and 2
    kept = [0, 2]
    half = 2.0
    expected = sum((actions[i][0] / half) ** 2 + (actions[i][1] / half) ** 2 for i in kept) / 4
    assert float(out["bc_accepted"]) == pytest.approx(2 / 4)
    assert float(out["loss_bc"]) == pytest.approx(expected, rel=1e-5)
    loss.q_filter = False  # every demonstration is cloned
    out = loss.losses(**loss.tensors(_batch(actions, demo)), bc_weight=1.0)
    every = sum((a / half) ** 2 + (b / half) ** 2 for a, b in actions[:4]) / 4
    assert float(out["bc_accepted"]) == 1.0
    assert float(out["loss_bc"]) == pytest.approx(every, rel=1e-5)


def test_bc_gradient_reaches_only_the_actor_and_pulls_it_to_the_demonstration():
    actor, _critic, loss = _loss()
    loss.q_filter = False
    td = _batch([[1.5, -1.5]] * 8, [True] * 8)
    out = loss.losses(**loss.tensors(td), bc_weight=1.0)
    out["loss_bc"].requires_grad_(False)  # the reported value is detached
    total = out["loss_actor"] - loss.losses(**loss.tensors(td), bc_weight=0.0)["loss_actor"]
    total.backward()  # the BC term alone
    assert all(p.grad is None or not p.grad.abs().any()
               for p in loss.critic_network_params.values(True, True))
    mlp = actor[0].module
    before = loss.act(td["agents", "observation"]).detach()
    with torch.no_grad():
        for p in mlp.parameters():
            p -= 0.5 * p.grad
    after = loss.act(td["agents", "observation"]).detach()
    target = torch.tensor([1.5, -1.5])
    assert ((after - target).abs() < (before - target).abs()).all()


def test_each_batch_holds_the_configured_share_of_demonstrations():
    obs = 3
    torch.manual_seed(0)
    actor = make_actor(obs, Bounded(-2.0, 2.0, (2,)), hidden=(8,))
    learner = D4PGLearner(actor, make_critic(obs, 2, n_atoms=5, hidden=(8, 8)), v_min=0.0,
                          v_max=4.0, n_atoms=5, bc_weight=1.0)

    def items(n, mark):
        td = _batch([[0.0, 0.0]] * n, [False] * n).exclude("demo")
        td["agents", "observation"][:, 0] = mark
        return td

    from runway_rl.d4pg import make_replay_buffer

    replay = make_replay_buffer(capacity=500, batch_size=64, prioritized=True)
    replay.extend(items(500, 1.0))
    demos = make_demo_buffer(items(100, -1.0), batch_size=64)
    seen, priorities = [], []
    real = learner.update
    learner.update = lambda s: (seen.append(s.clone()), real(s))[1]
    real_prio = replay.update_tensordict_priority
    replay.update_tensordict_priority = lambda s: (priorities.append(s), real_prio(s))[1]
    for share, n_demo in ((0.25, 16), (0.5, 32), (1.0, 64), (0.0, 0)):
        with warnings.catch_warnings():  # no warning escapes a step (TorchRL warns of the split)
            warnings.simplefilter("error")
            metrics = learner.step(replay, demos, share)
        s = seen[-1]
        assert s.numel() == 64
        marked = s["agents", "observation"][:, 0] == -1.0
        assert int(marked.sum()) == n_demo
        if n_demo:
            assert torch.equal(s["demo"], marked) and "loss_bc" in metrics
        if n_demo < 64:  # the main items' priorities (and only theirs) are written back
            back = priorities.pop()
            assert back.numel() == 64 - n_demo and "td_error" in back
            assert (back["agents", "observation"][:, 0] == 1.0).all()
            assert s["priority_weight"].shape == (64,)
    assert not priorities


def test_dagger_labels_read_the_commands_actually_sent():
    """After the actor flew, the label is the guidance's command for the env's real delay
    line: a guidance whose own record of its commands is the env's gives the same label,
    one that remembers its own (unsent) commands gives another."""
    from runway_rl.demos.dagger import label_with

    cfg = preset("indoor", max_steps=30)  # D = 3
    env = RunwayInspectionEnv(cfg, batch_size=8, seed=0)
    g = make_guidance("planner", cfg, replan="step")
    td = env.reset()
    label_with(g, env, td)  # allocates the guidance's state at step 0
    for _ in range(4):  # the "actor" flies: constant commands the guidance did not choose
        td.set(("agents", "action"), torch.full((8, 1, 2), 1.5))
        td = env.step(td)["next"]
    label = label_with(g, env, td)
    reference = make_guidance("planner", cfg, replan="step")
    reference(td.clone())  # allocate, then give it the real delay line
    reference.history = env.history.clone()
    torch.testing.assert_close(label, reference(td.clone())["agents", "action"])
    stale = make_guidance("planner", cfg, replan="step")
    stale(td.clone())
    stale.history = torch.full_like(env.history, -1.5)  # what it would have sent instead
    assert not torch.allclose(label, stale(td.clone())["agents", "action"])


@pytest.mark.slow
def test_dagger_teaches_the_actor_the_two_by_two_task():
    from runway_rl.demos.dagger import dagger_pretrain
    from runway_rl.evaluation.harness import evaluate

    cfg = preset("indoor", tiles_long=2, tiles_wide=2, max_steps=30)
    env = RunwayInspectionEnv(cfg, batch_size=1)
    torch.manual_seed(0)
    actor = make_actor(env.obs_dim, env.agent_action_spec, hidden=(64, 64))
    before = evaluate(cfg, actor, n_worlds=64, seed=5)["success_rate"]
    fits = []  # after_fit: (round, the actor's weights then)

    def after_fit(r):
        fits.append((r, [p.detach().clone() for p in actor.parameters()]))

    hist = dagger_pretrain(actor, cfg, "greedy", rounds=4, worlds=64, fit_steps=300,
                           batch_size=256, seed=0, after_fit=after_fit)
    after = evaluate(cfg, actor, n_worlds=64, seed=5)["success_rate"]
    assert before < 0.1 and after >= 0.8, (before, after, hist)
    assert [h["beta"] for h in hist] == pytest.approx([1.0, 0.4, 0.3, 0.2, 0.0])  # + scoring
    # one call per fit, each with that fit's weights; the actor kept is one of them
    assert [r for r, _ in fits] == [0, 1, 2, 3]
    assert all(any(not torch.equal(a, b) for a, b in zip(w0, w1))
               for (_, w0), (_, w1) in itertools.pairwise(fits))
    final = [p.detach() for p in actor.parameters()]
    assert any(all(torch.equal(a, b) for a, b in zip(w, final)) for _, w in fits)


def _stop_at_call(k):
    """A ``should_stop`` that answers True from its k-th call on (1-based)."""
    calls = []

    def should_stop():
        calls.append(1)
        return len(calls) >= k

    return should_stop, calls


def _tiny_dagger(seed=0, **kw):
    from runway_rl.demos.dagger import dagger_pretrain

    cfg = preset("indoor", tiles_long=2, tiles_wide=2, max_steps=30)
    env = RunwayInspectionEnv(cfg, batch_size=1)
    torch.manual_seed(seed)
    actor = make_actor(env.obs_dim, env.agent_action_spec, hidden=(32, 32))
    args = {"rounds": 3, "worlds": 8, "fit_steps": 5, "batch_size": 32, "seed": 0, **kw}
    hist = dagger_pretrain(actor, cfg, "greedy", **args)
    return actor, hist


def _weights(actor):
    return [p.detach().clone() for p in actor.parameters()]


@pytest.fixture(scope="module")
def stop_calls():
    """Where the stop checks of the tiny DAgger fall: for each round, the number of checks
    made when its flights start and when they end (its 5 fit steps check after those)."""
    from runway_rl.demos import dagger

    calls, marks, real = [], [], dagger.fly_round

    def fly(*args, **kwargs):
        start = len(calls)
        out = real(*args, **kwargs)
        marks.append((start, len(calls)))
        return out

    dagger.fly_round = fly
    try:
        _tiny_dagger(should_stop=lambda: calls.append(1) and False)
    finally:
        dagger.fly_round = real
    return marks


def _stop_point(marks, where):
    """(k, the rounds that complete) for a stop at the k-th check: before round 2, in round
    1's flights, or in round 1's fit."""
    return {"before-round-2": (marks[2][0], [0, 1]), "in-flights": (marks[1][0] + 2, [0]),
            "in-fit": (marks[1][1] + 3, [0])}[where]


@pytest.mark.parametrize("where", ["before-round-2", "in-flights", "in-fit"])
def test_dagger_stops_when_asked(stop_calls, where, caplog):
    """A stop request (the train loop's Ctrl-C / SIGTERM flag) is read before each round,
    at each flight step and each fit step; a round stopped in its flights or its fit is
    dropped."""
    k, done = _stop_point(stop_calls, where)
    should_stop, calls = _stop_at_call(k)
    with caplog.at_level("WARNING", logger="runway_rl.demos"):
        _, hist = _tiny_dagger(rounds=3, should_stop=should_stop)
    assert [h["round"] for h in hist] == done and len(calls) == k
    said = {"before-round-2": "stopped before round 2 of 3",
            "in-flights": "stopped during round 1 of 3 (its flights are dropped)",
            "in-fit": "stopped during round 1 of 3 (its fit is dropped)"}[where]
    assert said in caplog.text


@pytest.mark.parametrize("where", ["before-round-2", "in-flights", "in-fit"])
def test_dagger_resumes_after_its_last_saved_round_to_the_same_actor(tmp_path, stop_calls,
                                                                     where):
    """Stopped and called again with the same state_dir (and a freshly initialised actor),
    DAgger continues after its last completed round and ends with the very actor, history
    and dataset an uninterrupted run gets; saving changes nothing."""
    ref, ref_hist = _tiny_dagger()
    saved, _ = _tiny_dagger(state_dir=tmp_path / "d")
    assert all(torch.equal(a, b) for a, b in zip(_weights(ref), _weights(saved), strict=True))
    state = tmp_path / "s"
    k, done = _stop_point(stop_calls, where)
    should_stop, _ = _stop_at_call(k)
    _tiny_dagger(state_dir=state, should_stop=should_stop)
    assert torch.load(state / "state.pt", weights_only=False)["round"] == done[-1]
    resumed, hist = _tiny_dagger(seed=99, state_dir=state)
    assert all(torch.equal(a, b) for a, b in zip(_weights(ref), _weights(resumed), strict=True))
    strip = lambda h: [{k2: v for k2, v in r.items() if k2 != "seconds"} for r in h]
    assert strip(hist) == strip(ref_hist)


def test_dagger_state_of_other_settings_is_not_mixed_in(tmp_path, caplog, stop_calls):
    """Rounds saved with other settings (here fit_steps) are dropped, with a warning that
    names the setting: the run is the fresh run of the new settings."""
    should_stop, _ = _stop_at_call(_stop_point(stop_calls, "before-round-2")[0])
    _tiny_dagger(state_dir=tmp_path, should_stop=should_stop)
    fresh, _ = _tiny_dagger(fit_steps=6)
    with caplog.at_level("WARNING", logger="runway_rl.demos"):
        other, _ = _tiny_dagger(fit_steps=6, state_dir=tmp_path)
    assert "other settings (fit_steps)" in caplog.text
    assert all(torch.equal(a, b) for a, b in zip(_weights(fresh), _weights(other), strict=True))


def test_a_run_stopped_in_dagger_resumes_it_and_then_drops_its_rounds(tmp_path, monkeypatch,
                                                                     caplog):
    """Ctrl-C during pre-training: the run stops with a checkpoint, ``resume=`` continues
    DAgger after its saved rounds (not from round 0), and once pre-training is done the
    rounds' files are gone."""
    import os
    import signal

    from conftest import TINY, compose

    from runway_rl.demos import dagger
    from runway_rl.training.interrupt import StopRequested
    from runway_rl.training.loop import dagger_dir, train
    from runway_rl.training.resume import prepare_run

    real, seen = dagger.dagger_pretrain, []

    def interrupted(*args, **kwargs):
        ask = kwargs["should_stop"]
        calls = []

        def should_stop():  # Ctrl-C in round 1's flights, once round 0 is saved
            if not calls and (kwargs["state_dir"] / "state.pt").exists():
                calls.append(1)
                os.kill(os.getpid(), signal.SIGINT)
            return ask()

        seen.append(kwargs["state_dir"])
        return real(*args, **{**kwargs, "should_stop": should_stop})

    monkeypatch.setattr(dagger, "dagger_pretrain", interrupted)
    run_dir = tmp_path / "run"
    over = [*TINY, "demos.dagger_rounds=3"]
    cfg, run, _ = prepare_run(compose(*over), run_dir=run_dir)
    with pytest.raises(StopRequested):
        train(cfg, run)
    state = dagger_dir(run)
    assert (state / "state.pt").exists() and not (run / "eval.json").exists()
    assert torch.load(state / "state.pt", weights_only=False)["round"] == 0
    monkeypatch.setattr(dagger, "dagger_pretrain", real)
    cfg, run, resume = prepare_run(compose(*over, f"resume={run}"), overrides=[])
    with caplog.at_level("INFO", logger="runway_rl.demos"):
        result = train(cfg, run, resume=resume)
    assert "DAgger resumes after round 0 of 3" in caplog.text
    assert [h["round"] for h in result["pretraining"]] == [0, 1, 2, 3]
    assert seen == [state] and not state.exists() and (run / "eval.json").exists()
    # the curve keeps the round evaluated before the stop and goes on after it
    rounds = [r["dagger_round"] for r in read_curve(run / "learning_curve.csv")]
    assert rounds[:5] == [None, 0, 1, 2, None], rounds


def test_dagger_round_pairs_sample_as_one_concatenated_dataset():
    from runway_rl.demos.dagger import RoundPairs

    g = torch.Generator().manual_seed(0)
    chunks = [(torch.randn(n, 5, generator=g, dtype=torch.float64).float(),
               torch.randn(n, 2, generator=g)) for n in (3, 1, 7)]
    idx = torch.tensor([10, 0, 3, 2, 4, 10, 9, 3])
    for limit in (1 << 20, 0):  # joined once per round, and the chunk-by-chunk reads
        data = RoundPairs(concat_bytes=limit)
        for o, a in chunks:
            data.add(o, a)
        assert len(data) == 11 and (data._joined is None) == (limit == 0)
        obs, lab = data.take(idx)
        assert torch.equal(obs, torch.cat([c[0] for c in chunks])[idx])
        assert torch.equal(lab, torch.cat([c[1] for c in chunks])[idx])
    small = RoundPairs(concat_bytes=3 * 5 * 4)  # the first chunk fits, the second does not
    small.add(*chunks[0])
    assert small._joined is not None
    small.add(*chunks[1])
    assert small._joined is None
    assert torch.equal(small.take(torch.tensor([3, 0]))[0], torch.cat([chunks[1][0], chunks[0][0][:1]]))
    # bf16 storage keeps exactly what bf16 autocast's first layer would see
    half = RoundPairs(torch.bfloat16)
    for o, a in chunks:
        half.add(o, a)
    obs16, lab16 = half.take(idx)
    assert half._joined is not None and half._joined[0].dtype == torch.bfloat16
    assert obs16.dtype == torch.float32 and torch.equal(lab16, lab)
    assert torch.equal(obs16, obs.to(torch.bfloat16).float())
    assert not torch.equal(obs16, obs)  # it did round
    with pytest.raises(ValueError, match="3 observations but 2 labels"):
        data.add(torch.zeros(3, 5), torch.zeros(2, 2))


def test_dagger_round_pairs_draw_in_proportion_to_their_weights():
    from runway_rl.demos.dagger import RoundPairs

    plain = RoundPairs()
    plain.add(torch.zeros(6, 3), torch.zeros(6, 2), torch.ones(6))  # weights of 1: uniform
    g1, g2 = torch.Generator().manual_seed(3), torch.Generator().manual_seed(3)
    assert torch.equal(plain.sample(64, g1), torch.randint(0, 6, (64,), generator=g2))
    data = RoundPairs()
    data.add(torch.zeros(6, 3), torch.zeros(6, 2))
    data.add(torch.zeros(4, 3), torch.zeros(4, 2), torch.tensor([1.0, 1.0, 41.0, 1.0]))
    idx = data.sample(100_000, torch.Generator().manual_seed(0))
    counts = torch.bincount(idx, minlength=10).double() / idx.numel()
    want = torch.tensor([1.0] * 8 + [41.0, 1.0]).double() / 50  # row 8 weighs 41
    assert (counts - want).abs().max() < 0.01  # 100 k draws: ~0.0015 standard deviation
    with pytest.raises(ValueError, match="weights must be"):
        data.add(torch.zeros(2, 3), torch.zeros(2, 2), torch.tensor([1.0, 0.0]))


def test_dagger_keeps_the_fastest_of_the_most_successful_actors(monkeypatch):
    """Rounds 5-7 fly the actor alone (beta 0) and score the fit before them: round 6's
    flights are the fastest but solve fewer, so the weights round 7 flew (as successful
    as round 5's, and faster) are the ones kept."""
    from runway_rl.d4pg.networks import policy_parts
    from runway_rl.demos import dagger

    cfg = preset("indoor", tiles_long=2, tiles_wide=2, max_steps=30)
    env = RunwayInspectionEnv(cfg, batch_size=1)
    torch.manual_seed(0)
    actor = make_actor(env.obs_dim, env.agent_action_spec, hidden=(16,))
    first = next(policy_parts(actor)[0].parameters())
    scores = iter([(1.0, 9.0)] * 5 + [(1.0, 4.0), (0.99, 3.0), (1.0, 3.5)])
    seen = []

    def fake_round(actor_, pilot, env_, beta, gen, score_failed=True, should_stop=None,
                   labelled=True, repeat_prob=0.0):
        seen.append(first.detach().clone())  # the weights this round's flights score
        success, solve_s = next(scores)
        return torch.randn(4, env.obs_dim), torch.zeros(4, 2), success, solve_s, torch.zeros(4)

    monkeypatch.setattr(dagger, "fly_round", fake_round)
    hist = dagger.dagger_pretrain(actor, cfg, "greedy", rounds=7, worlds=2, fit_steps=3,
                                  batch_size=4, seed=0)
    assert [h["beta"] for h in hist][5:] == [0.0, 0.0, 0.0]
    assert [h["flight_solve_s"] for h in hist][5:] == [4.0, 3.0, 3.5]
    assert not torch.equal(seen[5], seen[7])  # the fits moved the weights
    assert torch.equal(first.detach(), seen[7])


def test_intolerant_scoring_leaves_out_the_flights_with_a_failure():
    """Every world loses a quad at step 0: greedy (fault-tolerant) still finishes the 2x2
    area with the other, so scored on every flight it solves all of them; scored only on
    flights in which every quad worked, there is none to solve."""
    from runway_rl.demos.dagger import fly_round

    cfg = preset("indoor", tiles_long=2, tiles_wide=2, n_agents=2, failure_prob=1.0,
                 failure_window=0.2, max_steps=80)
    torch.manual_seed(0)
    probe = RunwayInspectionEnv(cfg, batch_size=1)
    actor = make_actor(probe.obs_dim, probe.agent_action_spec, hidden=(16,))
    scores = []
    for score_failed in (True, False):
        env = RunwayInspectionEnv(cfg, batch_size=8, seed=0)
        _, _, success, solve_s, _ = fly_round(actor, make_guidance("greedy", cfg), env, 1.0,
                                           torch.Generator().manual_seed(0),
                                           score_failed=score_failed)
        scores.append((success, solve_s))
    assert scores[0][0] == 1.0 and 0 < scores[0][1] < 80 * cfg.dt
    assert scores[1] == (0.0, float("inf"))


@pytest.mark.parametrize("repeat_prob", [0.0, 0.5])
def test_disturbed_flights_repeat_the_last_command_at_the_configured_rate(repeat_prob):
    """Greedy flies 8 worlds of the 2x2 task (beta 1): each step after the first, a quad flies
    its teacher's command or, with probability repeat_prob, its own previous one; the label
    stays the teacher's command in the state reached."""
    from runway_rl.demos.dagger import fly_round

    cfg = preset("indoor", tiles_long=2, tiles_wide=2, n_agents=2, max_steps=60)
    torch.manual_seed(0)
    env = RunwayInspectionEnv(cfg, batch_size=8, seed=0)
    actor = make_actor(env.obs_dim, env.agent_action_spec, hidden=(16,))
    taught, flown = [], []
    greedy = type(make_guidance("greedy", cfg))

    class Taught(greedy):
        def forward(self, td):
            out = super().forward(td)
            taught.append(out.get(("agents", "action")).clone())
            return out

    real_step = env.step

    def step(td):
        flown.append(td.get(("agents", "action")).clone())
        return real_step(td)

    env.step = step
    fly_round(actor, Taught(cfg), env, 1.0, torch.Generator().manual_seed(0),
              repeat_prob=repeat_prob)
    taught, flown = torch.stack(taught), torch.stack(flown)  # [T, B, Q, 2]
    assert torch.equal(flown[0], taught[0])
    other = (flown[1:] != taught[1:]).any(-1)  # [T-1, B, Q]
    assert torch.equal(flown[1:][other], flown[:-1][other])  # a repeat of the last command
    # where the teacher's command differs from the last one, a repeat shows: its rate
    seen = (taught[1:] != flown[:-1]).any(-1)
    rate = float(other[seen].float().mean())
    assert int(seen.sum()) > 100
    assert (rate == 0.0) if repeat_prob == 0 else 0.35 < rate < 0.65, rate


def test_demonstrator_task_takes_the_demos_failure_settings():
    from omegaconf import OmegaConf

    from runway_rl.training.build import demos_env_config

    cfg = preset("outdoor", n_agents=2)  # no failures in training
    same = demos_env_config(cfg, OmegaConf.create({"failure_prob": None, "failure_window": None}))
    assert same is cfg
    got = demos_env_config(cfg, OmegaConf.create({"failure_prob": 0.5, "failure_window": None}))
    assert got.failure_prob == 0.5 and got.failure_window == cfg.failure_window
    assert cfg.failure_prob == 0.0  # the training task is left as it was


def test_dagger_fits_on_fit_threads_and_flies_on_the_callers():
    """The fits run on ``fit_threads`` torch threads, the flights (small tensor ops, slower
    on more threads) on the caller's, which DAgger leaves as it found them."""
    from runway_rl.d4pg.networks import policy_parts
    from runway_rl.demos.dagger import dagger_pretrain

    cfg = preset("indoor", tiles_long=2, tiles_wide=2, max_steps=10)
    env = RunwayInspectionEnv(cfg, batch_size=1)
    torch.manual_seed(0)
    actor = make_actor(env.obs_dim, env.agent_action_spec, hidden=(16, 16))
    seen = {True: set(), False: set()}  # grad enabled (a fit) or not (a flight) -> threads
    policy_parts(actor)[0].register_forward_hook(
        lambda *_: seen[torch.is_grad_enabled()].add(torch.get_num_threads()))
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        dagger_pretrain(actor, cfg, "greedy", rounds=2, worlds=4, fit_steps=3, batch_size=8,
                        seed=0, fit_threads=2)
        assert seen == {True: {2}, False: {1}} and torch.get_num_threads() == 1
        with pytest.raises(ValueError, match="fit_threads must be >= 1"):
            dagger_pretrain(actor, cfg, "greedy", rounds=1, worlds=4, fit_steps=1, fit_threads=0)
    finally:
        torch.set_num_threads(before)


def test_the_train_loop_gives_dagger_the_configured_fit_threads(tmp_path, monkeypatch):
    from conftest import tiny_train

    from runway_rl.demos import dagger

    seen, real = [], dagger.dagger_pretrain

    def spy(*args, **kwargs):
        seen.append(kwargs["fit_threads"])
        return real(*args, **{**kwargs, "fit_threads": 1})  # the suite's one thread

    monkeypatch.setattr(dagger, "dagger_pretrain", spy)
    tiny_train(tmp_path / "run", "demos.dagger_threads=3")
    assert seen == [3]
