"""evaluate(): seeded worlds, overrides, failures, plain-JSON output, bad inputs."""

import json

import pytest
import torch

from runway_rl.envs import preset
from runway_rl.evaluation import evaluate
from runway_rl.evaluation.initial_conditions import failure_steps, initial_positions, parse_failure
from runway_rl.guidance import make_guidance

OUT = preset("outdoor", n_agents=2, max_steps=150)


def test_same_numbers_every_call_and_json_ready():
    g = make_guidance("greedy", OUT)
    a = evaluate(OUT, g, n_worlds=16, seed=7)
    b = evaluate(OUT, g, n_worlds=16, seed=7)
    assert a == b
    json.dumps(a, allow_nan=False)  # strict JSON: no NaN anywhere
    assert a["n_worlds"] == 16 and a["dynamics"] == "kinematics" and a["failure"] is None
    c = evaluate(OUT, g, n_worlds=16, seed=8)
    assert c["mean_distance"] != a["mean_distance"]  # another seed, other worlds


def test_worlds_depend_on_the_seed_only():
    p = initial_positions(OUT, 32, 5)
    assert torch.equal(p, initial_positions(OUT, 32, 5))
    assert torch.equal(p, initial_positions(OUT.replace(dynamics="dynamics", failure_prob=0.5),
                                            32, 5))
    assert not torch.equal(p, initial_positions(OUT, 32, 6))
    lim = torch.tensor([OUT.length, OUT.width], dtype=torch.float64) * OUT.init_extent
    assert (p.abs() <= lim).all() and (p.abs() > 0.8 * lim).any()


def test_overrides_and_timeouts():
    g = make_guidance("zigzag", OUT)
    s = evaluate(OUT, g, n_worlds=8, dynamics="dynamics", max_steps=20)
    assert s["dynamics"] == "dynamics" and s["success_rate"] == 0.0
    assert s["solve_time_mean"] is None and s["gap_mean"] is None
    assert s["tiles_left_timeout_mean"] == s["tiles_left_mean"] > 0
    assert OUT.dynamics == "kinematics" and OUT.max_steps == 150  # not mutated


def test_scripted_failure_happens_on_time():
    fs = failure_steps(OUT, 4, parse_failure((1, 20.0), OUT), 0)
    assert fs.tolist() == [[-1, 100]] * 4
    g = make_guidance("planner", OUT)
    s = evaluate(OUT.replace(max_steps=500), g, n_worlds=16, failure=[0, 5.0])
    assert s["failure"] == [0, 5.0] and s["success_rate"] == 1.0
    base = evaluate(OUT.replace(max_steps=500), g, n_worlds=16)
    assert s["solve_time_mean"] > base["solve_time_mean"]  # losing a quad early costs time


def test_random_failures_follow_the_config():
    cfg = OUT.replace(failure_prob=0.5, failure_window=30.0)
    fs = failure_steps(cfg, 2000, "random", 3)
    assert torch.equal(fs, failure_steps(cfg, 2000, "random", 3))
    failed = (fs >= 0).sum(-1)
    assert failed.max() == 1  # at most one quad per world
    assert 0.45 < failed.float().mean() < 0.55
    assert fs.max() < 150
    assert failure_steps(OUT, 10, "random", 3).eq(-1).all()  # failure_prob = 0


def test_any_failure_fails_one_quad_in_every_world_within_the_window():
    spec = parse_failure("any60", OUT)
    assert spec == ("any", 60.0) == parse_failure(spec, OUT)
    fs = failure_steps(OUT, 2000, spec, 3)  # OUT trains without failures: the spec decides
    assert torch.equal(fs, failure_steps(OUT, 2000, spec, 3))
    assert ((fs >= 0).sum(-1) == 1).all()  # exactly one quad per world
    steps = fs.max(-1).values
    assert steps.min() >= 0 and steps.max() < 300 and steps.float().mean() > 120  # [0, 60 s)
    assert 0.45 < (fs[:, 0] >= 0).float().mean() < 0.55  # either quad


@pytest.mark.parametrize("bad, msg", [
    ((2, 5.0), "agent"), ((0, -1.0), "time"), ("often", "failure"), ((0,), "failure"),
    ("any", "after 'any'"), ("anyx", "after 'any'"), ("any0", "after 'any'")])
def test_bad_failure_specs(bad, msg):
    with pytest.raises(ValueError, match=msg):
        parse_failure(bad, OUT)


def test_failure_needs_two_quads_and_bad_arguments():
    one = preset("indoor")
    with pytest.raises(ValueError, match="n_agents >= 2"):
        parse_failure((0, 1.0), one)
    g = make_guidance("greedy", one)
    with pytest.raises(ValueError, match="dynamics"):
        evaluate(one, g, n_worlds=2, dynamics="rigid")
    with pytest.raises(ValueError, match="n_worlds"):
        evaluate(one, g, n_worlds=0)
    with pytest.raises(TypeError, match="RunwayConfig"):
        evaluate({"length": 4.0}, g)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_cuda_gives_the_cpu_numbers():
    cfg = preset("indoor", n_agents=2)
    cpu = evaluate(cfg, make_guidance("planner", cfg), n_worlds=16)
    gpu = evaluate(cfg, make_guidance("planner", cfg).to("cuda"), n_worlds=16, device="cuda")
    assert gpu["success_rate"] == cpu["success_rate"]
    assert gpu["solve_time_mean"] == pytest.approx(cpu["solve_time_mean"], abs=0.5)
