"""One-axis minimum times (envs.motion, hand-computed cases) and the time-optimal law
(guidance.control, simulated)."""

import math

import pytest
import torch

from runway_rl.envs.dynamics import kinematics_step
from runway_rl.envs.motion import min_time_stop, min_time_touch, rest_to_free, rest_to_rest
from runway_rl.guidance.control import accel_to, track_velocity

A, V, DT = 2.5, 5.0, 0.2
t = lambda *v: torch.tensor(v, dtype=torch.float64)


def test_rest_to_rest_triangle_and_trapezoid():
    # 6.25 m: triangle, peak 3.95 m/s < 5 -> 2·sqrt(d/a); 100 m: 2 s up, 2 s down, 90 m cruise
    out = rest_to_rest(t(6.25, 100.0, 0.0), A, V)
    assert out.tolist() == pytest.approx([2 * math.sqrt(6.25 / A), 22.0, 0.0])


def test_rest_to_free():
    # 5 m is exactly the distance to reach 5 m/s; 108.5 m = 5 m in 2 s + 103.5 m at 5 m/s
    assert rest_to_free(t(5.0, 108.5, 1.25), A, V).tolist() == pytest.approx([2.0, 22.7, 1.0])


def test_min_time_touch_moving_away_stops_first():
    # target 10 m ahead while moving away at 5 m/s: 2 s to stop (5 m further away),
    # then 15 m from rest: 2 s to 5 m/s over 5 m, 10 m at 5 m/s -> 6 s
    assert float(min_time_touch(t(10.0), t(-5.0), A, V)) == pytest.approx(6.0)
    # moving towards it at full speed: 10 m / 5 m/s
    assert float(min_time_touch(t(-10.0), t(-5.0), A, V)) == pytest.approx(2.0)


def test_min_time_stop_overshoot():
    # 1 m ahead at 5 m/s: braking takes 2 s and 5 m, i.e. 4 m past, then 4 m back rest-to-rest
    expect = 2.0 + 2 * math.sqrt(4.0 / A)
    assert float(min_time_stop(t(1.0), t(5.0), A, V)) == pytest.approx(expect)
    # at rest it is the rest-to-rest time, either direction
    assert min_time_stop(t(6.25, -6.25), t(0.0, 0.0), A, V).tolist() == pytest.approx(
        [2 * math.sqrt(6.25 / A)] * 2)


@pytest.mark.parametrize("dist", [0.3, 6.25, 40.0])
def test_accel_to_lands_on_the_point_near_the_optimum(dist):
    """Simulated with the env's exact integrator: reaches the point, stops there, within
    one step of the continuous minimum time, never beyond the bounds."""
    p, v = t(0.0), t(0.0)
    arrive = None
    for k in range(200):
        a = accel_to(t(dist) - p, v, 0.0, A, V, DT)
        assert abs(float(a)) <= A + 1e-9
        p, v = kinematics_step(p, v, a, DT, V)
        assert abs(float(v)) <= V + 1e-9
        if arrive is None and abs(float(p) - dist) < 1e-3 and abs(float(v)) < 1e-2:
            arrive = (k + 1) * DT
    assert arrive is not None
    assert arrive <= float(rest_to_rest(t(dist), A, V)) + 2 * DT
    assert float(p) == pytest.approx(dist, abs=2e-3)


def test_accel_to_passes_at_the_allowed_speed():
    p, v = t(0.0), t(0.0)
    for _ in range(100):
        prev = p
        a = accel_to(t(30.0) - p, v, 2.0, A, V, DT)
        p, v = kinematics_step(p, v, a, DT, V)
        if float(prev) < 30.0 <= float(p):
            break
    assert float(p) >= 30.0
    assert float(v) <= 2.0 + A * DT  # within the speed allowed (one step of braking slack)
    assert float(v) > 1.0  # and did not stop


def test_track_velocity_clips():
    out = track_velocity(t(10.0, 1.0), t(0.0, 0.9), A, V, DT)
    assert out.tolist() == pytest.approx([A, 0.5])
