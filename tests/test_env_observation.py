"""Observation layout (paper eq. 5): own state, others in cyclic order, history, tiles."""

import pytest
import torch
from tensordict import TensorDict

from runway_rl.envs import RunwayInspectionEnv, preset
from runway_rl.envs.observation import cyclic_others, observation_size


def test_cyclic_order():
    assert cyclic_others(3).tolist() == [[1, 2], [2, 0], [0, 1]]
    assert cyclic_others(1).shape == (1, 0)
    assert observation_size(2, 3, True, 32) == 46 and observation_size(2, 3, False, 32) == 40
    assert observation_size(3, 3, True, 32, others_history=True) == 12 + 18 + 32


def test_layout_for_three_quads():
    env = RunwayInspectionEnv(preset("indoor", n_agents=3, delay_steps=3), batch_size=1, seed=0)
    pos = torch.tensor([[[0.5, -1.0], [1.5, 0.25], [0.3, 0.4]]])
    td = env.reset(TensorDict({"agents": TensorDict({"position": pos}, [1, 3])}, [1]))
    acts = torch.tensor([[[1.0, -2.0], [0.5, 0.5], [-1.0, 0.0]]])
    td["agents", "action"] = acts
    td = env.step(td)["next"]
    obs = td["agents", "observation"][0]
    p, v = td["agents", "position"][0], td["agents", "velocity"][0]
    assert obs.shape == (3, 4 * 3 + 6 + 32)
    # positions are scaled by the larger of the start box half-extent (2/3 · 4 m · 2 / 2)
    # and the park point (2 m + 1 m): 3 m on both axes indoors
    assert env.p_scale.tolist() == [3.0, 3.0]
    kin = torch.cat([p / 3.0, v / 4.0], dim=-1)  # [Q, 4]
    for i, order in enumerate([[0, 1, 2], [1, 2, 0], [2, 0, 1]]):
        assert torch.allclose(obs[i, :12], kin[order].flatten()), i
    # own last D = 3 commands, oldest first, / a_max: two zeros then this step's command
    hist = obs[:, 12:18].reshape(3, 3, 2)
    assert torch.equal(hist[:, :2], torch.zeros(3, 2, 2))
    assert torch.allclose(hist[:, 2], acts[0] / 2.0)
    # tile state flattened row-major over [S_L, S_W]: -1 to inspect, +1 inspected
    tiles = obs[:, 18:]
    expected = td["inspected"][0].flatten().float() * 2 - 1
    assert torch.equal(tiles, expected.expand(3, 32))
    assert tiles[0, 4 * 4 + 2] == 1.0  # quad 2 sat over tile (4, 2) at (0.3, 0.4)
    # quad 0 sits on a tile corner (4 tiles), quad 1 on a tile edge (2 tiles)
    assert (tiles[0] == 1).sum() == 1 + 4 + 2


def test_reset_observation_is_normalised_to_unit_box():
    for name in ("indoor", "outdoor", "grid9x"):
        env = RunwayInspectionEnv(preset(name, n_agents=2), batch_size=512, seed=1)
        obs = env.reset()["agents", "observation"]
        assert obs.abs().max() <= 1.0
        # starts fill the start box (the scale is the box or the park point, not looser)
        box = env.init_half_extent / env.p_scale
        assert torch.allclose(obs[..., :2].abs().amax(dim=(0, 1)), box, atol=0.02)
        park = env.park / env.p_scale
        assert park.abs().max() == 1.0  # a parked quad stays in range
    # outdoors: x scaled by the start box (2/3 · 124 m), y by the park point (6.25 + 10 m)
    assert torch.allclose(env.p_scale, torch.tensor([124 * 2 / 3, 16.25]))


def test_masked_tiles_read_as_done_and_history_switch():
    env = RunwayInspectionEnv(preset("indoor", shape="C", action_history=False), batch_size=2)
    obs = env.reset()["agents", "observation"]
    assert obs.shape == (2, 1, 4 + 32) and env.obs_dim == 36
    tiles = obs[:, 0, 4:].reshape(2, 8, 4)
    assert torch.equal(tiles == 1, ~env.mask.expand(2, 8, 4))


def test_others_history_follows_the_own_in_cyclic_order():
    """With others_history, quad i's history block holds the last D commands of quads
    i, i+1, i+2 (mod 3), each oldest first, / a_max; the rest of the layout is unchanged."""
    cfg = preset("indoor", n_agents=3, delay_steps=2, others_history=True)
    env = RunwayInspectionEnv(cfg, batch_size=1, seed=0)
    td = env.reset()
    acts = [torch.tensor([[[1.0, -2.0], [0.5, 0.5], [-1.0, 0.0]]]),
            torch.tensor([[[0.25, 2.0], [-1.5, 1.0], [2.0, -0.5]]])]
    for a in acts:
        td["agents", "action"] = a
        td = env.step(td)["next"]
    obs = td["agents", "observation"][0]
    assert env.obs_dim == obs.shape[-1] == 12 + 3 * 4 + 32
    own = torch.stack([acts[0][0], acts[1][0]], dim=1) / cfg.accel_max  # [Q, D, 2]
    for i, order in enumerate([[0, 1, 2], [1, 2, 0], [2, 0, 1]]):
        assert torch.equal(obs[i, 12:24], own[order].flatten()), i
    plain = RunwayInspectionEnv(cfg.replace(others_history=False), batch_size=1, seed=0)
    td2 = plain.reset()
    for a in acts:
        td2["agents", "action"] = a
        td2 = plain.step(td2)["next"]
    ref = td2["agents", "observation"][0]
    assert torch.equal(obs[:, :16], ref[:, :16]) and torch.equal(obs[:, 24:], ref[:, 16:])
    with pytest.raises(ValueError, match="others_history needs action_history"):
        preset("indoor", n_agents=2, action_history=False, others_history=True)
