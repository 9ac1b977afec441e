"""The three baselines on the seeded evaluation worlds, kinematics mode.

Each completes indoor and outdoor 1Q / 2Q with >= 99 % success; the planner and the
greedy one also when quad 0 fails at 5 s, 20 s or 60 s outdoors (and at 5 s indoors,
where every episode is over by 20 s); the zig-zag is slower than the planner.
"""

import pytest

from runway_rl.envs import preset
from runway_rl.evaluation import evaluate
from runway_rl.guidance import make_guidance

N = 100  # worlds (the harness's default seed): >= 99 % allows one miss
CASES = [("indoor", 1), ("indoor", 2), ("outdoor", 1), ("outdoor", 2)]
_times: dict = {}


def _eval(name, q, guidance, failure=None):
    cfg = preset(name, n_agents=q)
    return evaluate(cfg, make_guidance(guidance, cfg), n_worlds=N, failure=failure)


@pytest.mark.parametrize("guidance", ["zigzag", "planner", "greedy"])
@pytest.mark.parametrize("name, q", CASES)
def test_completes_the_task(name, q, guidance):
    s = _eval(name, q, guidance)
    assert s["success_rate"] >= 0.99, s
    assert s["solve_time_mean"] >= s["lower_bound_mean"]
    _times[(name, q, guidance)] = s["solve_time_mean"]


@pytest.mark.parametrize("name, q", CASES)
def test_zigzag_slower_than_planner(name, q):
    for g in ("zigzag", "planner"):
        if (name, q, g) not in _times:
            _times[(name, q, g)] = _eval(name, q, g)["solve_time_mean"]
    assert _times[(name, q, "zigzag")] > _times[(name, q, "planner")]


@pytest.mark.parametrize("guidance", ["planner", "greedy"])
@pytest.mark.parametrize("name, fail_at", [("outdoor", 5.0), ("outdoor", 20.0),
                                           ("outdoor", 60.0), ("indoor", 5.0)])
def test_survives_a_failure(name, guidance, fail_at):
    s = _eval(name, 2, guidance, failure=(0, fail_at))
    assert s["success_rate"] >= 0.99, s


def test_zigzag_is_not_fault_tolerant():
    s = _eval("indoor", 2, "zigzag", failure=(0, 5.0))
    assert s["success_rate"] == 0.0 and s["tiles_left_timeout_mean"] > 0
