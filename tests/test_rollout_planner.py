"""The rollout planner: its copies fly the receding planner exactly as the env would, so
the planner's own command costs what the planner's own flight takes; its flights are
never slower than the receding planner's from the same start; DAgger's scoring round
does not ask the teacher."""

import pytest
import torch
from runtime_support import TickingClock
from tensordict import TensorDict

from runway_rl.envs import RunwayInspectionEnv, preset
from runway_rl.evaluation.harness import run_episodes
from runway_rl.evaluation.initial_conditions import failure_steps, initial_positions
from runway_rl.guidance import make_guidance
from runway_rl.guidance.rollout import RolloutPlanner, bang_bang_directions

ACTION = ("agents", "action")


def _cfg(**kw):
    return preset("indoor", tiles_long=3, tiles_wide=2, max_steps=80, **kw)


def _flights(cfg, guidance, n=6, seed=11):
    env = RunwayInspectionEnv(cfg, batch_size=n, seed=seed)
    return run_episodes(env, guidance, initial_positions(cfg, n, seed),
                        failure_steps(cfg, n, None, seed))


def test_directions_are_the_eight_bang_bang_commands():
    d = bang_bang_directions(2.0)
    want = {(x, y) for x in (-2.0, 0.0, 2.0) for y in (-2.0, 0.0, 2.0) if (x, y) != (0, 0)}
    assert d.shape == (8, 2) and {tuple(r) for r in d.tolist()} == want


@pytest.mark.parametrize("dynamics", ["kinematics", "dynamics"])
def test_the_planners_own_command_costs_the_planners_flight(dynamics):
    cfg = _cfg(dynamics=dynamics)
    base = _flights(cfg, make_guidance("planner", cfg, margin=0.3, replan="step"))
    assert bool(base["success"].all())
    env = RunwayInspectionEnv(cfg, batch_size=6, seed=11)
    td = env.reset(TensorDict({"agents": TensorDict(
        {"position": initial_positions(cfg, 6, 11)}, batch_size=(6, 1))}, batch_size=(6,)))
    planner = make_guidance("planner", cfg, margin=0.3, replan="step")
    first = planner(td.clone()).get(ACTION)
    ro = RolloutPlanner(cfg, margin=0.3, compact_every=2)  # drops finished copies often
    ro._alloc(6, 1, td.get(("agents", "position")))
    # each world twice: the planner's command, and the same again (a second candidate)
    steps = ro.finish_steps(td, torch.stack([first, first], dim=1))
    want = torch.round(base["solve_time"] / cfg.dt).long()
    assert torch.equal(steps[:, 0], want) and torch.equal(steps[:, 1], want)


@pytest.mark.parametrize("dynamics", ["kinematics", "dynamics"])
def test_rollout_flights_are_never_slower_than_the_receding_planners(dynamics):
    cfg = _cfg(dynamics=dynamics)
    base = _flights(cfg, make_guidance("planner", cfg, margin=0.3, replan="step"))
    ro = RolloutPlanner(cfg, margin=0.3)
    mine = _flights(cfg, ro)
    assert bool(mine["success"].all()) and ro.rollout_steps > 0
    # a one-step lookahead over a planner that keeps no state (deterministic worlds)
    assert bool((mine["solve_time"] <= base["solve_time"] + 1e-9).all()), (
        mine["solve_time"], base["solve_time"])
    assert float(mine["solve_time"].mean()) < float(base["solve_time"].mean())


def test_rollout_planner_checks_its_arguments():
    cfg = _cfg()
    with pytest.raises(ValueError, match="margin"):
        RolloutPlanner(cfg, margin=0.7)
    with pytest.raises(ValueError, match="compact_every"):
        RolloutPlanner(cfg, compact_every=0)


def test_the_scoring_round_flies_the_actor_without_the_teacher():
    from runway_rl.d4pg import make_actor
    from runway_rl.demos.dagger import fly_round

    cfg = preset("indoor", tiles_long=2, tiles_wide=2, max_steps=30)
    env = RunwayInspectionEnv(cfg, batch_size=4, seed=0)
    torch.manual_seed(0)
    actor = make_actor(env.obs_dim, env.agent_action_spec, hidden=(16, 16))

    class Refuses(RolloutPlanner):
        def control(self, *args):
            raise AssertionError("the teacher was asked")

    gen = torch.Generator().manual_seed(0)
    obs, labels, success, _, gains = fly_round(actor, Refuses(cfg), env, 0.0, gen, labelled=False)
    assert obs.shape[0] == labels.shape[0] == gains.shape[0] > 0 and 0.0 <= success <= 1.0
    assert bool((gains == 0).all())  # nobody was asked, so no label gained anything
    with pytest.raises(AssertionError, match="asked"):
        fly_round(actor, Refuses(cfg), env, 0.0, gen)
    with pytest.raises(ValueError, match="beta"):
        fly_round(actor, Refuses(cfg), env, 0.5, gen, labelled=False)


def test_demos_rollout_builds_the_rollout_teacher():
    from runway_rl.experiments import compose_config
    from runway_rl.training.build import demonstrator_kwargs, warm_teacher_kwargs
    from runway_rl.training.validate import ConfigError, validate_config

    cfg = compose_config(["demos=planner_dagger", "demos.guidance=rollout",
                          "demos.margin=0.2", "demos.orders=position"])
    env_cfg = validate_config(cfg)
    kw = demonstrator_kwargs(cfg.demos)
    assert kw == {"margin": 0.2, "orders": "position", "axis_hold": 0.0}
    g = make_guidance("rollout", env_cfg, **kw)
    assert isinstance(g, RolloutPlanner) and g.base_kwargs["replan"] == "step"
    assert g.base_kwargs["margin"] == 0.2 and g.base_kwargs["orders"] == "position"
    group = compose_config(["demos=rollout_dagger"]).demos  # the recipe's group
    validate_config(compose_config(["demos=rollout_dagger"]))
    assert (group.guidance, group.dagger_rounds, group.dagger_warm_rounds) == ("rollout", 18, 12)
    assert warm_teacher_kwargs(group)["replan"] == "step"
    with pytest.raises(ConfigError, match=r"demos.dagger_warm_rounds must lie in \[0, "):
        validate_config(compose_config(["demos=rollout_dagger", "demos.dagger_warm_rounds=19"]))



def _warm_dagger(state_dir=None, after_fit=None, seed=0):
    from runway_rl.d4pg import make_actor
    from runway_rl.demos.dagger import dagger_pretrain

    cfg = preset("indoor", tiles_long=2, tiles_wide=2, max_steps=30)
    env = RunwayInspectionEnv(cfg, batch_size=1)
    torch.manual_seed(seed)
    actor = make_actor(env.obs_dim, env.agent_action_spec, hidden=(32, 32))
    hist = dagger_pretrain(actor, cfg, "planner", rounds=4, worlds=8, fit_steps=5,
                           batch_size=32, seed=0, replan="step", warm_rounds=2,
                           warm_guidance="greedy", state_dir=state_dir, after_fit=after_fit)
    return [p.detach().clone() for p in actor.parameters()], hist


def test_warm_rounds_teach_first_and_the_dataset_starts_anew_with_the_teacher(tmp_path):
    weights, hist = _warm_dagger()
    assert [h["beta"] for h in hist] == pytest.approx([1.0, 0.4, 1.0, 0.4, 0.0])
    data = [h.get("data") for h in hist]
    assert data[1] > data[0] and data[2] < data[1] and data[3] > data[2]  # anew at round 2

    class Killed(Exception):
        pass

    def kill_after_round_2(r):
        if r == 2:
            raise Killed

    with pytest.raises(Killed):  # stopped after the teacher's first round was saved
        _warm_dagger(state_dir=tmp_path, after_fit=kill_after_round_2)
    resumed, hist2 = _warm_dagger(state_dir=tmp_path, seed=7)  # only its pairs come back
    assert [h.get("data") for h in hist2] == data
    assert all(torch.equal(a, b) for a, b in zip(weights, resumed, strict=True))


def test_warm_rounds_need_a_teacher_and_fit_in_the_rounds():
    from runway_rl.demos.dagger import dagger_pretrain

    cfg = preset("indoor", tiles_long=2, tiles_wide=2, max_steps=30)
    with pytest.raises(ValueError, match="warm_rounds"):
        dagger_pretrain(None, cfg, "planner", rounds=2, worlds=1, fit_steps=1, warm_rounds=3,
                        warm_guidance="greedy")
    with pytest.raises(ValueError, match="warm_guidance"):
        dagger_pretrain(None, cfg, "planner", rounds=2, worlds=1, fit_steps=1, warm_rounds=1)


def test_label_gain_is_positive_exactly_where_the_rollout_overrides_the_planner():
    """Over whole flights: where the sent command is the planner's own (candidate 0) the
    gain is 0, elsewhere it is the finish steps that candidate saves (> 0); some do."""
    cfg = _cfg()
    ro = RolloutPlanner(cfg, margin=0.3)
    seen, real = [], ro.finish_steps

    def spy(td, first):
        cost = real(td, first)
        seen.append((first[:, 0].clone(), cost.clone()))
        return cost

    ro.finish_steps = spy
    env = RunwayInspectionEnv(cfg, batch_size=6, seed=11)
    td = env.reset(TensorDict({"agents": TensorDict(
        {"position": initial_positions(cfg, 6, 11)}, batch_size=(6, 1))}, batch_size=(6,)))
    decisive = 0
    for _ in range(40):
        td = ro(td)
        own, cost = seen[-1]
        sent, gain = td.get(ACTION), ro.label_gain
        overridden = (sent != own).any(-1).any(-1)
        assert torch.equal(gain > 0, overridden)
        fastest = cost.min(1).values  # (a copy pruned 5 steps behind its world's first reads 6)
        saved = (cost[:, 0].clamp_max(fastest + ro.prune_slack + 1) - fastest).float()
        assert torch.equal(gain[overridden], saved[overridden])
        decisive += int(overridden.sum())
        td = env.step(td).get("next")
    assert decisive > 0


def _gain_dagger(state_dir=None, after_fit=None, gain_weight=20.0, keep=True):
    from runway_rl.d4pg import make_actor
    from runway_rl.demos.dagger import dagger_pretrain

    # 3 x 2 tiles: on 2 x 2 the receding planner, credited with the lane it is in, leaves
    # its lookahead nothing to override on these worlds (no decisive label)
    cfg = preset("indoor", tiles_long=3, tiles_wide=2, max_steps=40)
    env = RunwayInspectionEnv(cfg, batch_size=1)
    torch.manual_seed(0)
    actor = make_actor(env.obs_dim, env.agent_action_spec, hidden=(32, 32))
    hist = dagger_pretrain(actor, cfg, "rollout", rounds=3, worlds=3, fit_steps=5,
                           batch_size=32, seed=0, margin=0.3, warm_rounds=1,
                           warm_guidance="planner", warm_kwargs={"replan": "step", "margin": 0.3},
                           keep_warm_pairs=keep, gain_weight=gain_weight, state_dir=state_dir,
                           after_fit=after_fit)
    return [p.detach().clone() for p in actor.parameters()], hist


def test_kept_warm_pairs_and_weighted_decisive_labels_resume_to_the_same_actor(tmp_path):
    weights, hist = _gain_dagger()
    data = [h.get("data") for h in hist]
    assert data[2] > data[1] > data[0]  # the planner's pairs stay after the switch
    assert hist[0]["decisive"] == 0 and hist[1]["decisive"] > 0  # the rollout's labels

    class Killed(Exception):
        pass

    def kill_after_round_1(r):
        if r == 1:
            raise Killed

    with pytest.raises(Killed):
        _gain_dagger(state_dir=tmp_path, after_fit=kill_after_round_1)
    resumed, hist2 = _gain_dagger(state_dir=tmp_path)  # the gains come back from disk
    assert [h.get("data") for h in hist2] == data
    assert all(torch.equal(a, b) for a, b in zip(weights, resumed, strict=True))
    with pytest.raises(ValueError, match="gain_weight"):
        _gain_dagger(gain_weight=-1.0)


def test_rollout_over_a_trained_policy_costs_its_flight_and_is_never_slower():
    """With policy= the base is the actor (results/indoor1q): its own command costs what
    its own flight takes (within a step: its MLP may round differently at the copies'
    batch size), and the lookahead's flights are no slower per world."""
    from runway_rl.training.artifacts import load_policy

    actor, cfg = load_policy("results/indoor1q")
    cfg = cfg.replace(dynamics="dynamics")
    n, seed = 2, 5
    own = _flights(cfg, actor, n=n, seed=seed)
    assert bool(own["success"].all())
    ro = RolloutPlanner(cfg, policy=actor)
    env = RunwayInspectionEnv(cfg, batch_size=n, seed=seed)
    td = env.reset(TensorDict({"agents": TensorDict(
        {"position": initial_positions(cfg, n, seed)}, batch_size=(n, 1))}, batch_size=(n,)))
    ro._alloc(n, 1, td.get(("agents", "position")))
    with torch.no_grad():
        first = actor(td.clone()).get(ACTION)
        steps = ro.finish_steps(td, first.unsqueeze(1))[:, 0]
    want = torch.round(own["solve_time"] / cfg.dt).long()
    assert int((steps - want).abs().max()) <= 1, (steps, want)
    mine = _flights(cfg, ro, n=n, seed=seed)
    assert bool(mine["success"].all())
    assert bool((mine["solve_time"] <= own["solve_time"] + cfg.dt + 1e-6).all())
    assert float(mine["solve_time"].mean()) < float(own["solve_time"].mean())


def test_the_copies_run_the_actor_as_a_tensor_function_with_the_modules_actions():
    """A make_actor policy is flown through its MLP (policy_parts) in the copies, to the bit
    the TensorDict actor's action; a policy that is not make_actor's is refused by name."""
    from tensordict.nn import TensorDictModule
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from runway_rl.training.artifacts import load_policy

    actor, cfg = load_policy("results/indoor1q")
    ro = RolloutPlanner(cfg, policy=actor)
    obs_dim = RunwayInspectionEnv(cfg, batch_size=1).obs_dim
    obs = torch.randn(37, 1, obs_dim, generator=torch.Generator().manual_seed(0))
    td = TensorDict({"agents": TensorDict({"observation": obs}, batch_size=(37, 1))},
                    batch_size=(37,))
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        want = actor(td.clone()).get(ACTION)
    assert torch.equal(ro._policy_step(td.clone()).get(ACTION), want)
    const = TensorDictModule(lambda o: torch.ones(*o.shape[:-1], 2),
                             in_keys=[("agents", "observation")], out_keys=[ACTION])
    with pytest.raises(ValueError, match="make_actor"):
        RolloutPlanner(cfg, policy=const)


@pytest.mark.parametrize("base", ["planner", "policy"])
def test_pruning_the_copies_behind_changes_no_command_and_saves_copy_steps(base):
    """prune_slack stops the copies that many steps behind their world's first finisher
    (default 5): every command sent over whole flights is the unpruned lookahead's, the
    gain is the unpruned one capped at slack + 1, and fewer copy-steps are flown. Over the
    receding planner (credited with the lane it is in) the copies of these small worlds
    finish within 5 steps of each other, so that base prunes at a slack of 1."""
    assert RolloutPlanner(_cfg()).prune_slack == 5
    if base == "policy":
        from runway_rl.training.artifacts import load_policy

        actor, cfg = load_policy("results/indoor1q")
        cfg, kw, n, slack = cfg.replace(dynamics="dynamics"), {"policy": actor}, 3, 5
    else:
        cfg, kw, n, slack = _cfg(), {"margin": 0.3}, 6, 1
    pruned = RolloutPlanner(cfg, prune_slack=slack, **kw)
    full = RolloutPlanner(cfg, prune_slack=None, **kw)
    env = RunwayInspectionEnv(cfg, batch_size=n, seed=11)
    td = env.reset(TensorDict({"agents": TensorDict(
        {"position": initial_positions(cfg, n, 11)}, batch_size=(n, 1))}, batch_size=(n,)))
    for _ in range(cfg.max_steps):
        sent = pruned(td.clone()).get(ACTION)
        assert torch.equal(sent, full(td.clone()).get(ACTION))
        assert torch.equal(pruned.label_gain, full.label_gain.clamp_max(slack + 1))
        td.set(ACTION, sent)
        td = env.step(td).get("next")
        if bool(td.get("done").all()):
            break
    assert bool(td.get("terminated").all())
    assert pruned.rollout_steps < full.rollout_steps


def test_prune_slack_must_be_a_whole_number_of_steps_or_none():
    for bad in (-1, 2.5, True):
        with pytest.raises(ValueError, match="prune_slack"):
            RolloutPlanner(_cfg(), prune_slack=bad)


def test_a_budget_cut_sends_the_base_command_where_no_copy_finished(monkeypatch):
    """A decision out of time before any copy of its world finished sends the base's own
    command (counted in fallbacks); over whole flights the budgeted lookahead is never
    slower than the receding planner; an ample budget decides as no budget does."""
    from runway_rl.guidance import rollout

    cfg, n = _cfg(), 4
    env = RunwayInspectionEnv(cfg, batch_size=n, seed=11)
    td = env.reset(TensorDict({"agents": TensorDict(
        {"position": initial_positions(cfg, n, 11)}, batch_size=(n, 1))}, batch_size=(n,)))
    ample = RolloutPlanner(cfg, margin=0.3, budget_s=1e6)
    unlimited = RolloutPlanner(cfg, margin=0.3)
    assert torch.equal(ample(td.clone()).get(ACTION), unlimited(td.clone()).get(ACTION))
    assert torch.equal(ample.label_gain, unlimited.label_gain) and ample.fallbacks == 0
    monkeypatch.setattr(rollout, "perf_counter", TickingClock())
    cut = RolloutPlanner(cfg, margin=0.3, budget_s=3.5)  # the copies fly 4 steps
    # at the start nothing finishes within 4 steps: the receding planner's own command
    receding = make_guidance("planner", cfg, replan="step", margin=0.3)
    assert torch.equal(cut(td.clone()).get(ACTION), receding(td.clone()).get(ACTION))
    assert cut.out_of_time and cut.fallbacks == cut.decisions == n
    base = _flights(cfg, receding, n=n)
    mine = _flights(cfg, cut, n=n)
    assert bool(mine["success"].all())
    assert bool((mine["solve_time"] <= base["solve_time"] + 1e-6).all())
    assert 0 < cut.fallbacks < cut.decisions  # the last steps' decisions are exact


def test_the_budget_must_be_a_positive_number_of_seconds_or_none():
    for bad in (0, -1.0, float("nan"), float("inf"), True, "0.1"):
        with pytest.raises(ValueError, match="budget_s"):
            RolloutPlanner(_cfg(), budget_s=bad)
