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


def test_a_trained_policy_runs_as_a_tensor_function_of_the_observation():
    """The loop's fast path: the actor's MLP and bounds called on the observation give the
    actor module's actions (same float32 ops); a classical guidance keeps the TensorDict."""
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
    assert (fast - slow).abs().max() <= 1e-6 * cfg.accel_max
    assert bool((slow.abs() > 0.05 * cfg.accel_max).any())  # not a trivial zero output
    assert observation_policy(make_guidance("planner", cfg)) is None
