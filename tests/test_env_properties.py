"""Property-based checks of whole episodes (hypothesis): invariants that must hold every step."""

import math

import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from tensordict import TensorDict

from runway_rl.envs import RunwayInspectionEnv, preset
from runway_rl.envs.coverage import segment_hits

B, STEPS = 3, 12


def reference_penalty(pos, alive, c1, c2):
    """c1·exp(-d/c2) to the nearest other working quad, by explicit loops. [B, Q]."""
    b, q, _ = pos.shape
    out = torch.zeros(b, q)
    for w in range(b):
        for i in range(q):
            d = [math.dist(pos[w, i].tolist(), pos[w, j].tolist())
                 for j in range(q) if j != i and alive[w, j]]
            out[w, i] = c1 * math.exp(-min(d) / c2) if d else 0.0
    return out


@settings(max_examples=30, deadline=None, derandomize=True)
@given(q=st.sampled_from([1, 2, 3]), dynamics=st.sampled_from(["kinematics", "dynamics"]),
       delay=st.sampled_from([0, 3]), shape=st.sampled_from(["rect", "C", "L"]),
       name=st.sampled_from(["indoor", "outdoor", "grid9x"]), seed=st.integers(0, 2**16),
       scale=st.floats(0.1, 3.0), off_penalty=st.sampled_from([0.0, 0.05]),
       fail=st.lists(st.integers(-1, STEPS), min_size=3, max_size=3))
def test_episode_invariants(q, dynamics, delay, shape, name, seed, scale, off_penalty, fail):
    cfg = preset(name, n_agents=q, dynamics=dynamics, delay_steps=delay, shape=shape,
                 offrunway_penalty=off_penalty)
    env = RunwayInspectionEnv(cfg, batch_size=B, seed=seed)
    fail_step = torch.full((B, q), -1)
    if q > 1:
        fail_step[:, 0] = torch.tensor(fail)  # quad 0 of each world fails at a scripted step
    td = env.reset(TensorDict({"failure_step": fail_step}, [B]))
    g = torch.Generator().manual_seed(seed)
    a_max, c1, c2 = cfg.accel_max, cfg.proximity_c1, cfg.proximity_c2
    mask = env.mask
    for t in range(STEPS):
        prev_pos = td["agents", "position"].clone()
        prev_insp = td["inspected"].clone()
        # commands beyond the bound are clipped by the env
        td["agents", "action"] = (torch.rand(B, q, 2, generator=g) * 2 - 1) * a_max * scale
        td = env.step(td)["next"]
        pos, vel = td["agents", "position"], td["agents", "velocity"]
        alive = td["agents", "alive"][..., 0]
        insp, reward = td["inspected"], td["agents", "reward"][..., 0]
        # failures happen exactly at the scripted step and are permanent
        assert torch.equal(alive, ~((fail_step >= 0) & (fail_step <= t)))
        assert torch.equal(pos[~alive], env.park.expand(int((~alive).sum()), 2))
        assert (vel[~alive] == 0).all() and (reward[~alive] == 0).all()
        # tile state is monotone; masked-out tiles always read as done
        assert (insp | ~prev_insp).all() and insp[:, ~mask].all()
        # exactly the tiles touched by working quads' segments become inspected
        seg = segment_hits(prev_pos, pos, env.edges_x, env.edges_y) & alive[..., None, None]
        assert torch.equal(insp, prev_insp | (seg.any(1) & mask))
        # reward: shared new tiles - proximity penalty - off-area penalty, 0 when failed
        new = (insp & ~prev_insp).sum((1, 2)).float()
        on = (segment_hits(pos, pos, env.edges_x, env.edges_y) & mask).flatten(2).any(-1)
        expected = new[:, None] - reference_penalty(pos, alive, c1, c2) - off_penalty * ~on
        assert torch.allclose(reward[alive], expected[alive], atol=1e-5)
        # everything stays finite; kinematics keeps every velocity component within the bound
        assert torch.isfinite(td["agents", "observation"]).all() and torch.isfinite(pos).all()
        if dynamics == "kinematics":
            assert vel.abs().max() <= cfg.vel_max
        assert td["terminated"][:, 0].tolist() == insp.flatten(1).all(1).tolist()
        assert (td["step_count"][:, 0] == t + 1).all()
