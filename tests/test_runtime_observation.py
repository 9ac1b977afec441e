"""The runtime's observation and tile map are the env's, from positions alone."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from runway_rl.envs import RunwayInspectionEnv, preset
from runway_rl.runtime.observation import ObservationBuilder
from runway_rl.runtime.tiles import TileMap


@pytest.mark.parametrize("name, q, changes", [
    ("outdoor", 2, {}),
    ("indoor", 3, {}),
    ("indoor", 3, {"action_history": False}),
    ("indoor", 3, {"others_history": True}),
    ("indoor", 2, {"delay_steps": 0, "shape": "L"}),
])
def test_rebuilt_from_positions_equals_the_env_output(name, q, changes):
    """Random commands in the dynamics env, quad 1 failing at step 6: tiles marked from
    consecutive positions and the observation built with the runtime's own command history
    equal the env's at every step, bit for bit."""
    cfg = preset(name, n_agents=q, dynamics="dynamics", **changes)
    env = RunwayInspectionEnv(cfg, batch_size=1, seed=1)
    fail = torch.full((1, q), -1, dtype=torch.int64)
    fail[0, 1] = 6
    td = env.reset(TensorDict({"failure_step": fail}, batch_size=[1]))
    builder, tiles = ObservationBuilder(cfg), TileMap(env)
    history = torch.zeros(q, cfg.delay_steps, 2)
    g = torch.Generator().manual_seed(0)
    prev_pos, prev_alive = None, None
    for step in range(40):
        pos = td.get(("agents", "position"))[0]
        alive = td.get(("agents", "alive"))[0, :, 0]
        if step:
            tiles.mark(prev_pos, pos, (alive & prev_alive).tolist())
        fstep = torch.where(alive, -1, 6).tolist()
        ours = builder.build(pos, td.get(("agents", "velocity"))[0], alive, history,
                             tiles.tiles, step, fstep)
        for key in [("agents", "observation"), ("agents", "position"), ("agents", "velocity"),
                    ("agents", "alive"), "inspected", "step_count", "terminated", "done"]:
            assert torch.equal(ours.get(key), td.get(key)), (step, key)
        cmd = (torch.rand(q, 2, generator=g) * 2.4 - 1.2) * cfg.accel_max  # some clipped
        clipped = cmd.clamp(-cfg.accel_max, cfg.accel_max)
        if cfg.delay_steps:
            history = torch.cat([history[:, 1:], clipped.unsqueeze(1)], dim=1)
        prev_pos, prev_alive = pos.clone(), alive.clone()
        td.set(("agents", "action"), cmd.unsqueeze(0))
        td = env.step(td).get("next")
    assert tiles.n_left < env.n_tiles  # something was inspected along the way


@pytest.mark.parametrize("name, shape", [("outdoor", "rect"), ("indoor", "C")])
def test_the_bounding_box_check_never_changes_what_is_marked(name, shape):
    """Random segments (up to 1.5 tiles long, some of length 0) whose ends often sit
    exactly on tile edges and corners (the closed rule's boundary), some outside the
    grid, one quad failing: the map that skips the env's test where no tile still to
    inspect meets a segment's bounding box marks the same tiles at every step as the
    env's test run every time; and it does skip, and does not always."""
    from runway_rl.envs.inspection import inspect_tiles
    from runway_rl.envs.state import transposed

    cfg = preset(name, n_agents=3, shape=shape)
    env = RunwayInspectionEnv(cfg, batch_size=1)
    ex, ey = env.edges_x, env.edges_y
    size = torch.tensor([float(ex[1] - ex[0]), float(ey[1] - ey[0])])
    lo = torch.tensor([float(ex[0]), float(ey[0])]) - size  # one tile outside the grid
    span = (torch.tensor(env.mask.shape, dtype=torch.float32) + 2) * size
    g = torch.Generator().manual_seed(3)

    def on_edges(p):  # each coordinate snapped to the edge lattice with probability 1/2
        snap = torch.rand(p.shape, generator=g) < 0.5
        return torch.where(snap, lo + torch.round((p - lo) / size) * size, p)

    skipped = tested = 0
    for episode in range(40):
        tiles, plain = TileMap(env), TileMap(env).tiles
        for step in range(12):
            p0 = on_edges(lo + torch.rand(3, 2, generator=g) * span)
            move = (torch.rand(3, 2, generator=g) - 0.5) * size * 3 * (step % 4 != 0)
            p1 = on_edges(p0 + move)
            working = [True, episode % 2 == 0 or step < 6, True]
            new = tiles.mark(p0, p1, working)
            w = torch.tensor(working).view(-1, 1)
            old = plain.clone()
            inspect_tiles(plain, transposed(torch.where(w, p0, env.park).unsqueeze(0)),
                          transposed(torch.where(w, p1, env.park).unsqueeze(0)), ex, ey)
            assert torch.equal(tiles.tiles, plain), (episode, step)
            assert new == (plain[0] > old[0]).nonzero().flatten().tolist(), (episode, step)
        skipped += tiles.skipped
        tested += 12 - tiles.skipped
    assert skipped > 40 and tested > 100, (skipped, tested)


def test_the_map_marks_as_the_env_on_lines_through_corners_and_falls_back_when_unsure():
    """Segments on lines through tile corners at random slopes (their ends rounded to
    float32, so the rounding of the test's products decides the corner's side): the map
    marks what the env's ``inspect_tiles`` marks. A segment from 1e10 m away (beyond the
    scalar rule's range) goes to the env's own test, with the same result."""
    from runway_rl.envs.inspection import inspect_tiles
    from runway_rl.envs.state import transposed

    cfg = preset("outdoor", n_agents=2)
    env = RunwayInspectionEnv(cfg, batch_size=1)
    ex, ey = env.edges_x, env.edges_y
    g = torch.Generator().manual_seed(11)
    for episode in range(30):
        tiles, plain = TileMap(env), TileMap(env).tiles
        for _ in range(10):
            j = torch.randint(0, ex.numel(), (2,), generator=g)
            k = torch.randint(0, ey.numel(), (2,), generator=g)
            corner = torch.stack([ex[j], ey[k]], dim=1).double()  # [2 quads, 2]
            d = torch.rand(2, 2, generator=g, dtype=torch.float64) - 0.5
            p0, p1 = (corner - d * 4.7).float(), (corner + d * 6.1).float()
            tiles.mark(p0, p1, [True, True])
            inspect_tiles(plain, transposed(p0.unsqueeze(0)), transposed(p1.unsqueeze(0)), ex, ey)
            assert torch.equal(tiles.tiles, plain), episode
        assert tiles.fallbacks == 0
    tiles, plain = TileMap(env), TileMap(env).tiles
    p0, p1 = torch.tensor([[-1e10, 1.0], [0.0, 0.0]]), torch.tensor([[1e10, 1.0], [0.0, 0.0]])
    new = tiles.mark(p0, p1, [True, False])
    inspect_tiles(plain, transposed(torch.where(torch.tensor([[True], [False]]), p0,
                                                env.park).unsqueeze(0)),
                  transposed(torch.where(torch.tensor([[True], [False]]), p1,
                                         env.park).unsqueeze(0)), ex, ey)
    assert tiles.fallbacks == 1 and torch.equal(tiles.tiles, plain)
    assert len(new) == cfg.tiles_long  # the whole row at y = 1 m


def test_a_trained_policy_runs_as_a_tensor_function_of_the_observation():
    """The loop's fast path: the actor's linear layers (as ``F.linear``), activations and
    bounds called on the observation give the actor module's actions to the bit (the same
    float32 ops); a classical guidance keeps the TensorDict."""
    from runtime_support import POLICY

    from runway_rl.guidance import make_guidance
    from runway_rl.runtime.observation_policy import TorchPolicyFunction, observation_policy
    from runway_rl.training.artifacts import load_policy

    actor, cfg = load_policy(POLICY)
    fn = observation_policy(actor)
    assert isinstance(fn, TorchPolicyFunction)
    env = RunwayInspectionEnv(cfg, batch_size=1, seed=3)
    obs = torch.rand(1, cfg.n_agents, env.obs_dim, generator=torch.Generator().manual_seed(0),
                     dtype=torch.float64).float() * 2 - 1
    td = TensorDict({"agents": TensorDict({"observation": obs}, batch_size=[1, cfg.n_agents])},
                    batch_size=[1])
    with torch.inference_mode():
        fast, slow = fn(obs), actor(td).get(("agents", "action"))
    assert fast.shape == (1, cfg.n_agents, 2)
    assert torch.equal(fast, slow)  # the same float32 ops
    assert bool((slow.abs() > 0.05 * cfg.accel_max).any())  # not a trivial zero output
    assert observation_policy(make_guidance("planner", cfg)) is None
