"""Vehicle local NED <-> runway frame."""

from __future__ import annotations

import math
import random

import pytest

from runway_rl.runtime.frames import RunwayFrame


def test_identity_heading_zero():
    f = RunwayFrame()
    assert f.ned_to_runway(3.0, -2.0) == (3.0, -2.0)  # x north, y east
    assert f.down == -10.0


def test_heading_90_runway_x_points_east_and_y_south():
    f = RunwayFrame(origin=(100.0, 50.0), heading_deg=90.0)
    n, e = f.runway_to_ned(10.0, 0.0)
    assert (n, e) == pytest.approx((100.0, 60.0))  # +x: 10 m east of the centre
    n, e = f.runway_to_ned(0.0, 4.0)
    assert (n, e) == pytest.approx((96.0, 50.0))  # +y: 90° clockwise of +x = south
    assert f.vector_to_runway(0.0, 2.0) == pytest.approx((2.0, 0.0))  # east-bound: +x


def test_round_trip_and_vectors_ignore_the_origin():
    rng = random.Random(0)
    for _ in range(200):
        f = RunwayFrame(origin=(rng.uniform(-500, 500), rng.uniform(-500, 500)),
                        heading_deg=rng.uniform(-360, 360))
        x, y = rng.uniform(-100, 100), rng.uniform(-20, 20)
        assert f.ned_to_runway(*f.runway_to_ned(x, y)) == pytest.approx((x, y), abs=1e-9)
        assert f.vector_to_runway(*f.vector_to_ned(x, y)) == pytest.approx((x, y), abs=1e-9)
        n, e = f.vector_to_ned(x, y)
        assert math.hypot(n, e) == pytest.approx(math.hypot(x, y))  # a rotation


@pytest.mark.parametrize("kw, name", [({"heading_deg": float("nan")}, "frame.heading_deg"),
                                      ({"origin": (1.0,)}, "frame.origin"),
                                      ({"origin": (0.0, float("inf"))}, "frame.origin"),
                                      ({"altitude": "high"}, "frame.altitude")])
def test_bad_frames_are_refused_naming_the_key(kw, name):
    with pytest.raises(ValueError, match=name):
        RunwayFrame(**kw)
