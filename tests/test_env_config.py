"""RunwayConfig: the paper's presets, shape masks, and ValueErrors that name the bad field."""

import math

import pytest
import torch

from runway_rl.envs import RunwayConfig, RunwayInspectionEnv, preset
from runway_rl.envs.geometry import shape_mask, tile_edges


@pytest.mark.parametrize("name, geom", [
    # task: (L m, W m, S_L, S_W, a_max m/s², v_max m/s, max steps) — docs/paper.md "Scenarios"
    ("indoor", (4.0, 4.0, 8, 4, 2.0, 4.0, 300)),
    ("outdoor", (124.0, 12.5, 8, 4, 2.5, 5.0, 500)),
    ("grid4x", (124.0, 12.5, 16, 8, 2.5, 5.0, 1000)),
    ("grid9x", (124.0, 12.5, 24, 12, 2.5, 5.0, 1500)),
])
def test_presets_match_paper_table(name, geom):
    c = preset(name)
    got = (c.length, c.width, c.tiles_long, c.tiles_wide, c.accel_max, c.vel_max, c.max_steps)
    assert got == geom
    assert c.dt == 0.2 and c.delay_steps == 3 and c.proximity_c1 == 1.0


def test_proximity_constants_and_park_point():
    indoor, outdoor = preset("indoor"), preset("outdoor")
    assert indoor.proximity_c2 == 0.43 and outdoor.proximity_c2 == 4.3
    # 0.01 penalty at 2 m indoors and 20 m outdoors (paper eq. 9 comments)
    assert math.exp(-2.0 / indoor.proximity_c2) == pytest.approx(0.01, abs=5e-4)
    assert math.exp(-20.0 / outdoor.proximity_c2) == pytest.approx(0.01, abs=5e-4)
    # the authors' code value stays selectable
    assert preset("outdoor", proximity_c2=2.15).proximity_c2 == 2.15
    env = RunwayInspectionEnv(outdoor, batch_size=1)
    # failed quads are parked 10 m outside the lower corner (authors' lower state bound)
    assert env.park.tolist() == [-72.0, -16.25]


def test_preset_overrides_and_unknown_name():
    c = preset("grid9x", n_agents=2, shape="L")
    assert (c.n_agents, c.shape, c.length) == (2, "L", 124.0)
    with pytest.raises(ValueError, match="unknown preset 'moon'"):
        preset("moon")


def test_shape_masks_C_and_L():
    c_mask = torch.tensor(shape_mask("C", 8, 4))
    expected_c = torch.ones(8, 4, dtype=torch.bool)
    expected_c[2:6, 2:] = False  # the middle half of the length, +y half, is cut
    assert torch.equal(c_mask, expected_c)
    l_mask = torch.tensor(shape_mask("L", 8, 4))
    expected_l = torch.ones(8, 4, dtype=torch.bool)
    expected_l[4:, 2:] = False  # quadrant x > 0, y > 0 is cut
    assert torch.equal(l_mask, expected_l)
    assert preset("indoor", shape="C").n_tiles == 24
    assert preset("indoor", shape="L").n_tiles == 24
    assert preset("indoor").n_tiles == 32
    custom = [[j == k for k in range(4)] for j in range(8)]
    assert preset("indoor", shape=custom).n_tiles == 4


def test_tile_edges_index_convention():
    ex, ey = tile_edges(124.0, 12.5, 8, 4)
    assert ex[0] == -62.0 and ex[-1] == 62.0 and ey[0] == -6.25 and ey[-1] == 6.25
    assert torch.allclose(ex.diff(), torch.full((8,), 15.5, dtype=ex.dtype))
    assert torch.allclose(ey.diff(), torch.full((4,), 3.125, dtype=ey.dtype))


@pytest.mark.parametrize("field, value", [
    ("length", -4.0), ("length", 0.0), ("width", float("nan")), ("width", -1),
    ("tiles_long", 0), ("tiles_wide", 0), ("tiles_long", 2.5), ("n_agents", 0),
    ("dt", 0.0), ("dt", -0.2), ("max_steps", 0), ("accel_max", 0.0), ("vel_max", -4.0),
    ("mass", 0.0), ("delay_steps", -1), ("dynamics", "odeint"), ("proximity_c2", 0.0),
    ("proximity_c1", -1.0), ("failure_prob", 1.5), ("failure_prob", -0.1),
    ("failure_window", -1.0), ("offrunway_penalty", float("inf")), ("init_extent", -0.5),
    ("park_offset", 0.0), ("n_agents", True), ("length", "4"), ("action_history", 1),
    ("zero_overspeed_command", None),
])
def test_bad_values_name_the_field(field, value):
    with pytest.raises(ValueError, match=rf"RunwayConfig\.{field} "):
        RunwayConfig(**{field: value})


@pytest.mark.parametrize("shape, msg", [
    ([[False] * 4 for _ in range(8)], "no tile"),
    ([[True] * 4 for _ in range(7)], r"shape \[tiles_long=8, tiles_wide=4\]"),
    ([[True] * 3 for _ in range(8)], r"shape \[tiles_long=8, tiles_wide=4\]"),
    ("Z", "must be 'rect', 'C', 'L' or a boolean mask"),
    (5, "must be 'rect', 'C', 'L' or a boolean mask"),
])
def test_bad_shape_is_a_value_error_naming_shape(shape, msg):
    with pytest.raises(ValueError, match=r"RunwayConfig\.shape .*" + msg):
        RunwayConfig(shape=shape)


def test_shape_needs_enough_tiles():
    with pytest.raises(ValueError, match=r"RunwayConfig\.shape 'C' needs at least 3x2"):
        RunwayConfig(tiles_long=2, tiles_wide=4, shape="C")
    with pytest.raises(ValueError, match=r"RunwayConfig\.shape 'L' needs at least 2x2"):
        RunwayConfig(tiles_long=8, tiles_wide=1, shape="L")


def test_env_rejects_bad_batch_and_cfg():
    with pytest.raises(ValueError, match="batch_size must be an integer >= 1"):
        RunwayInspectionEnv(preset("indoor"), batch_size=0)
    with pytest.raises(TypeError, match="cfg must be a RunwayConfig or a dict"):
        RunwayInspectionEnv("indoor")
    env = RunwayInspectionEnv(preset("indoor").to_dict(), batch_size=2)  # a dict is fine
    assert env.batch_size == torch.Size([2])
