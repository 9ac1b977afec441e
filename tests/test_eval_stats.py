"""The harness's statistics on scripted constant-velocity flights, checked by hand.

Indoor geometry (4 m x 4 m, tiles 0.5 m along x, 1 m along y, area x, y in [-2, 2]), no
command delay, no proximity penalty. Every quad is commanded 2 m/s² along +x in the
first step and nothing after: it flies 0.04 m in step 1, then 0.08 m per step (0.4 m/s).
Along y = 0.25 (tile row 2) it starts at x = -2.5, 0.5 m off the area.
"""

import math

import pytest
import torch
from tensordict.nn import TensorDictModuleBase

from runway_rl.envs import RunwayInspectionEnv, preset
from runway_rl.evaluation.episode_stats import summarize
from runway_rl.evaluation.harness import run_episodes

ACTION = ("agents", "action")


class Scripted(TensorDictModuleBase):
    """2 m/s² along +x at step 0, then zero (a constant-velocity flight)."""

    in_keys = ["step_count"]  # noqa: RUF012 - TensorDictModuleBase's class-attribute keys
    out_keys = [ACTION]  # noqa: RUF012

    def forward(self, td):
        b, q = td.get(("agents", "position")).shape[:2]
        first = (td.get("step_count").view(b, 1, 1) == 0).float()
        td.set(ACTION, torch.cat([2.0 * first.expand(b, q, 1), torch.zeros(b, q, 1)], -1))
        return td


def _x(step: int) -> float:
    """x after `step` steps (m)."""
    return -2.5 + 0.04 + 0.08 * (step - 1)


def _run(cfg, starts, fail=None):
    env = RunwayInspectionEnv(cfg, batch_size=1, seed=0)
    q = cfg.n_agents
    fs = torch.full((1, q), -1) if fail is None else torch.tensor([fail])
    return run_episodes(env, Scripted(), torch.tensor([starts], dtype=torch.float64), fs)


def test_timeout_flight_by_hand():
    cfg = preset("indoor", delay_steps=0, max_steps=20)
    w = _run(cfg, [[-2.5, 0.25]])
    s = summarize(w)
    dist = 0.04 + 19 * 0.08  # 1.56 m: x ends at -0.94
    assert _x(20) == pytest.approx(-0.94)
    assert s["success_rate"] == 0.0 and s["solve_time_mean"] is None
    assert s["mean_distance"] == pytest.approx(dist, abs=1e-5)
    assert s["mean_speed"] == pytest.approx(dist / (20 * 0.2), abs=1e-5)
    # off the area while x < -2: steps 1..6 (x_6 = -2.06, x_7 = -1.98)
    assert _x(6) < -2 < _x(7)
    assert s["time_off_area_mean"] == pytest.approx(6 * 0.2)
    # row 2, columns 0, 1, 2 (x in [-2, -1] and touching [-1, -0.5]) are inspected
    assert s["tiles_left_mean"] == 29 and s["tiles_left_timeout_mean"] == 29
    assert s["mean_return"] == pytest.approx(3.0)


def test_success_flight_by_hand():
    # only tiles (columns 0..2, row 2: x in [-2, -0.5]) exist: success once the quad
    # touches column 2, i.e. x reaches -1.0, at step 20
    mask = [[j <= 2 and k == 2 for k in range(4)] for j in range(8)]
    cfg = preset("indoor", delay_steps=0, max_steps=40, shape=mask)
    w = _run(cfg, [[-2.5, 0.25]])
    s = summarize(w)
    assert _x(19) < -1.0 <= _x(20)
    assert s["success_rate"] == 1.0
    assert s["solve_time_mean"] == pytest.approx(20 * 0.2) and s["solve_time_std"] == 0.0
    assert s["mean_distance"] == pytest.approx(0.04 + 19 * 0.08, abs=1e-5)
    # off the existing tiles at steps 1..6 only (x_20 = -0.94 is over column 2)
    assert s["time_off_area_mean"] == pytest.approx(6 * 0.2)
    assert s["tiles_left_mean"] == 0 and s["tiles_left_timeout_mean"] is None
    assert s["mean_return"] == pytest.approx(3.0)


def test_failed_quad_by_hand():
    """Quad 1 flies along y = -0.75 and fails at step 10: it flew steps 0..9 only (the
    jump to its parking spot is no flight); the return averages the working quad only."""
    cfg = preset("indoor", n_agents=2, delay_steps=0, max_steps=20, proximity_c1=0.0)
    w = _run(cfg, [[-2.5, 0.25], [-2.5, -0.75]], fail=[-1, 10])
    d0, d1 = 0.04 + 19 * 0.08, 0.04 + 9 * 0.08
    assert w["distance"].item() == pytest.approx((d0 + d1) / 2, abs=1e-5)
    # speed per quad over its own flying time, then averaged
    assert w["speed"].item() == pytest.approx((d0 / 4.0 + d1 / 2.0) / 2, abs=1e-5)
    # off area: quad 0 at steps 1..6; quad 1 at steps 1..6 too (then dead, not counted)
    assert w["time_off_area"].item() == pytest.approx((1.2 + 1.2) / 2)
    # tiles: quad 1 inspected row 1, column 0 only (x ends at -2.5 + 0.76 = -1.74 < -1.5);
    # quad 0 row 2, columns 0..2; the reward is shared: quad 0's return counts all 4
    assert _x(10) == pytest.approx(-1.74)
    assert w["tiles_left"].item() == 32 - 4
    assert w["return"].item() == pytest.approx(4.0)
    assert not math.isnan(w["speed"].item())


def test_summary_is_plain_json_numbers():
    cfg = preset("indoor", delay_steps=0, max_steps=5)
    s = summarize(_run(cfg, [[0.0, 0.0]]))
    for key, value in s.items():
        assert value is None or type(value) in (int, float), key
