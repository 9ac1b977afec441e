"""Initial conditions, scripted starts and failures, partial resets, episode end, bad inputs."""

import pytest
import torch
from tensordict import TensorDict

from runway_rl.envs import RunwayInspectionEnv, preset


def scripted(b, q, pos=None, failure_step=None, reset=None):
    data = {}
    if pos is not None:
        data["agents"] = TensorDict({"position": torch.as_tensor(pos, dtype=torch.float32)}, [b, q])
    if failure_step is not None:
        data["failure_step"] = torch.as_tensor(failure_step)
    if reset is not None:
        data["_reset"] = torch.as_tensor(reset).view(b, 1)
    return TensorDict(data, [b])


def act(env, td, a=None):
    td["agents", "action"] = torch.zeros(env.n_worlds, env.n_agents, 2) if a is None else a
    return env.step(td)["next"]


def test_random_starts_fill_the_extended_area_at_rest():
    env = RunwayInspectionEnv(preset("outdoor", n_agents=2), batch_size=2000, seed=3)
    td = env.reset()
    p = td["agents", "position"].reshape(-1, 2)
    bound = torch.tensor([124.0, 12.5]) * 2 / 3  # ±2/3 of length and width
    assert (p.abs() <= bound).all()
    assert torch.allclose(p.abs().amax(0), bound, rtol=2e-3)
    assert p.mean(0).abs().max() < 0.05 * bound.max()
    assert torch.equal(td["agents", "velocity"], torch.zeros(2000, 2, 2))
    # a quarter of the outdoor starts lie off the runway along x alone (docs/paper.md)
    frac_off_x = (p[:, 0].abs() > 62.0).float().mean()
    assert 0.22 < frac_off_x < 0.28  # uniform: (82.67 - 62) / 82.67 = 0.25
    assert td["agents", "alive"].all() and td["step_count"].eq(0).all()


def test_seeding_is_reproducible():
    cfg = preset("indoor", n_agents=2, failure_prob=0.5)
    a = RunwayInspectionEnv(cfg, batch_size=16, seed=7).reset()
    b = RunwayInspectionEnv(cfg, batch_size=16, seed=7).reset()
    c = RunwayInspectionEnv(cfg, batch_size=16, seed=8).reset()
    assert torch.equal(a["agents", "position"], b["agents", "position"])
    assert torch.equal(a["failure_step"], b["failure_step"])
    assert not torch.equal(a["agents", "position"], c["agents", "position"])
    env = RunwayInspectionEnv(cfg, batch_size=16, seed=0)
    env.set_seed(7)
    assert torch.equal(env.reset()["agents", "position"], a["agents", "position"])


def test_failure_sampling_statistics():
    cfg = preset("outdoor", n_agents=2, failure_prob=0.5)
    f = RunwayInspectionEnv(cfg, batch_size=4000, seed=0).reset()["failure_step"]
    n_fail = (f >= 0).sum(1)
    assert n_fail.max() == 1  # at most one quad fails
    assert 0.46 < (n_fail == 1).float().mean() < 0.54
    steps = f[f >= 0]
    assert steps.min() >= 0 and steps.max() == 149  # uniform in the first 30 s = 150 steps
    assert 70 < steps.float().mean() < 79
    assert 0.45 < (f[:, 0] >= 0).sum() / (f >= 0).sum() < 0.55  # either quad
    always = RunwayInspectionEnv(preset("outdoor", n_agents=3, failure_prob=1.0), batch_size=64)
    assert ((always.reset()["failure_step"] >= 0).sum(1) == 1).all()
    single = RunwayInspectionEnv(preset("outdoor", failure_prob=1.0), batch_size=64)
    assert (single.reset()["failure_step"] == -1).all()  # Q = 1 never fails


def test_scripted_positions_are_honoured():
    env = RunwayInspectionEnv(preset("indoor", n_agents=2), batch_size=2, seed=0)
    pos = torch.tensor([[[0.3, 0.4], [-5.0, 1.0]], [[1.0, -1.0], [2.0, 2.0]]])
    td = env.reset(scripted(2, 2, pos=pos))
    assert torch.equal(td["agents", "position"], pos)
    assert torch.allclose(td["agents", "observation"][:, 0, :2], pos[:, 0] / env.p_scale)
    td = act(env, td)
    assert torch.equal(td["agents", "position"], pos)  # at rest, zero command: stays put


def test_scripted_failure_parks_the_quad_and_stops_its_inspection():
    cfg = preset("indoor", n_agents=2, delay_steps=0)
    env = RunwayInspectionEnv(cfg, batch_size=1, seed=0)
    # quad 0 flies along +x over the top row, quad 1 waits off the area; quad 0 fails at step 2
    td = env.reset(scripted(1, 2, pos=[[[-1.55, 1.5], [-3.0, 3.0]]], failure_step=[[2, -1]]))
    a = torch.tensor([[[2.0, 0.0], [0.0, 0.0]]])
    alive, inspected = [], []
    for _ in range(5):
        td = act(env, td, a.clone())
        alive.append(td["agents", "alive"][0, :, 0].tolist())
        inspected.append(td["inspected"][0].clone())
    assert alive == [[True, True], [True, True], [False, True], [False, True], [False, True]]
    # failing during the third step: parked at the lower corner, at rest, inspects nothing
    assert torch.equal(td["agents", "position"][0, 0], env.park)
    assert env.park.tolist() == [-3.0, -3.0]
    assert torch.equal(td["agents", "velocity"][0, 0], torch.zeros(2))
    assert torch.equal(inspected[2], inspected[1]) and torch.equal(inspected[4], inspected[1])
    assert inspected[1].sum() > inspected[0].sum() > 0
    assert td["agents", "reward"][0, 0].item() == 0.0
    assert td["failure_step"].tolist() == [[2, -1]]


def test_partial_reset_resets_only_the_chosen_worlds():
    env = RunwayInspectionEnv(preset("indoor", n_agents=2, failure_prob=1.0), batch_size=4,
                              seed=0)
    td = env.reset()
    g = torch.Generator().manual_seed(0)
    for _ in range(3):
        td = act(env, td, torch.rand(4, 2, 2, generator=g) * 4 - 2)
    before = td.clone()
    hist_before, pos_before = env.history.clone(), env.pos.clone()
    keep = torch.tensor([False, True, False, True])
    # TorchRL's contract for a partial reset: the input holds the current data of the worlds
    # that are not reset; scripted starts are written for the reset worlds only
    reset_in = before.exclude(("agents", "action"))
    reset_in["_reset"] = (~keep).view(4, 1)
    reset_in["agents", "position"][~keep] = 0.25
    reset_in["failure_step"][~keep] = torch.tensor([5, -1])
    out = env.reset(reset_in)
    for key in (("agents", "position"), ("agents", "velocity"), ("agents", "observation"),
                "inspected", "step_count", "failure_step"):
        assert torch.equal(out[key][keep], before[key][keep]), key
    assert torch.equal(env.history[keep], hist_before[keep])
    assert torch.equal(env.pos[keep], pos_before[keep])
    assert (out["agents", "position"][~keep] == 0.25).all()
    assert (out["step_count"][~keep] == 0).all()
    assert (out["agents", "velocity"][~keep] == 0).all() and (env.history[~keep] == 0).all()
    assert torch.equal(out["inspected"][~keep], ~env.mask.expand(2, 8, 4))
    assert out["failure_step"][~keep].tolist() == [[5, -1], [5, -1]]
    # the env's own state agrees with what reset returned
    assert torch.equal(env.pos, out["agents", "position"])
    # a random partial reset (what collectors do: only "_reset" reaches the env)
    reset_in = out.clone()
    reset_in["_reset"] = (~keep).view(4, 1)
    out2 = env.reset(reset_in, select_reset_only=True)
    assert torch.equal(out2["agents", "position"][keep], before["agents", "position"][keep])
    assert not (out2["agents", "position"][~keep] == 0.25).any()
    assert torch.equal(env.pos, out2["agents", "position"])
    assert torch.equal(out2["failure_step"][keep], before["failure_step"][keep])


def test_auto_reset_in_rollouts_is_continuous():
    # tiny grid: some worlds finish at once, others by truncation; collectors' path
    cfg = preset("indoor", n_agents=2, tiles_long=2, tiles_wide=1, max_steps=7)
    env = RunwayInspectionEnv(cfg, batch_size=6, seed=0)
    r = env.rollout(20, break_when_any_done=False)
    done = r["next", "done"][..., 0]
    assert done.any(1).all() and not done.all(0).any()  # worlds end at different times
    nxt, cur = r["next", "step_count"][..., 0], r["step_count"][..., 0]
    assert torch.equal(cur[:, 1:], torch.where(done[:, :-1], 0, nxt[:, :-1]))
    moved_on = r["next", "agents", "position"][:, :-1] == r["agents", "position"][:, 1:]
    same = moved_on.all(-1).all(-1)
    assert (same | done[:, :-1]).all()
    assert (nxt <= 7).all()
    # the data written out at the end of an episode is the terminal state, not the restart
    term, trunc = r["next", "terminated"][..., 0], r["next", "truncated"][..., 0]
    assert (nxt[done] > 0).all() and (nxt[trunc] == 7).all()
    assert r["next", "inspected"][term].flatten(1).all(1).all()


def test_episode_ends_on_full_inspection_or_at_max_steps():
    cfg = preset("indoor", tiles_long=2, tiles_wide=1, max_steps=4)
    env = RunwayInspectionEnv(cfg, batch_size=2, seed=0)
    # world 0 sits on the edge between the two tiles (done at once), world 1 off the area
    td = env.reset(scripted(2, 1, pos=[[[0.0, 0.0]], [[-3.0, 3.0]]]))
    flags = []
    for _ in range(4):
        td = act(env, td)
        flags.append((td["terminated"][:, 0].tolist(), td["truncated"][:, 0].tolist(),
                      td["done"][:, 0].tolist()))
    assert flags[0] == ([True, False], [False, False], [True, False])
    assert flags[2][2] == [True, False]  # world 1 still running before the limit
    assert flags[3] == ([True, False], [False, True], [True, True])


def test_wrong_actions_raise_clear_errors():
    env = RunwayInspectionEnv(preset("indoor", n_agents=2), batch_size=3, seed=0)
    td = env.reset()
    td["agents", "action"] = torch.zeros(3, 2, 3)
    with pytest.raises(ValueError, match=r"\('agents', 'action'\) must have shape \[B=3, Q=2, 2\]"):
        env.step(td)
    td = env.reset()
    td["agents", "action"] = torch.full((3, 2, 2), float("nan"))
    with pytest.raises(ValueError, match="contains NaN or inf"):
        env.step(td)


def test_wrong_reset_inputs_raise_clear_errors():
    env = RunwayInspectionEnv(preset("indoor", n_agents=2), batch_size=3, seed=0)
    bad = scripted(3, 2, pos=torch.zeros(3, 2, 2))
    bad["agents", "position"] = torch.zeros(3, 2, 3)
    with pytest.raises(ValueError, match=r"'position'\) must have shape \[3, 2, 2\]"):
        env.reset(bad)
    with pytest.raises(ValueError, match=r"'failure_step' must have shape \[3, 2\]"):
        env.reset(scripted(3, 2, failure_step=torch.zeros(3, 1, dtype=torch.int64)))
    with pytest.raises(ValueError, match="contains NaN or inf"):
        env.reset(scripted(3, 2, pos=torch.full((3, 2, 2), float("inf"))))


# the env's own partial-reset merge against TorchRL's: tests/test_torchrl_internals.py
