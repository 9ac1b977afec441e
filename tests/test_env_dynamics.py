"""Motion models (kinematics_step, dynamics_step) and the command delay line of the env."""

import pytest
import torch
from tensordict import TensorDict

from runway_rl.envs import RunwayInspectionEnv, preset
from runway_rl.envs.dynamics import dynamics_step, kinematics_step


def fine_clipped_integration(pos, vel, acc, dt, v_max, n=4000):
    """Reference: n explicit sub-steps of x' = v, v' = a with v clipped after each (float64)."""
    h = dt / n
    for _ in range(n):
        v_next = (vel + acc * h).clamp(-v_max, v_max)
        pos = pos + 0.5 * (vel + v_next) * h
        vel = v_next
    return pos, vel


def test_kinematics_matches_fine_integration_including_saturation():
    g = torch.Generator().manual_seed(0)
    v_max, dt = 4.0, 0.2
    vel = (torch.rand(256, 2, generator=g, dtype=torch.float64) * 2 - 1) * v_max
    vel[:8] = torch.tensor([3.9, -3.9], dtype=torch.float64)  # saturate within the step
    vel[8:16] = torch.tensor([4.0, -4.0], dtype=torch.float64)  # already at the bound
    acc = (torch.rand(256, 2, generator=g, dtype=torch.float64) * 2 - 1) * 2.0
    acc[:16] = torch.tensor([2.0, -2.0], dtype=torch.float64)
    pos = torch.randn(256, 2, generator=g, dtype=torch.float64)
    p_ref, v_ref = fine_clipped_integration(pos, vel, acc, dt, v_max)
    p, v = kinematics_step(pos, vel, acc, dt, v_max)
    assert torch.allclose(v, v_ref, atol=1e-12)
    assert torch.allclose(p, p_ref, atol=1e-6)
    saturated = (vel + acc * dt).abs() > v_max
    assert saturated.sum() >= 16  # the clipped branch was exercised


def test_kinematics_unsaturated_is_the_closed_form_double_integrator():
    pos = torch.tensor([[1.0, -2.0]], dtype=torch.float64)
    vel = torch.tensor([[0.5, -1.0]], dtype=torch.float64)
    acc = torch.tensor([[2.0, -1.5]], dtype=torch.float64)
    p, v = kinematics_step(pos, vel, acc, 0.2, 4.0)
    assert torch.allclose(v, vel + acc * 0.2, atol=0, rtol=0)
    assert torch.allclose(p, pos + vel * 0.2 + 0.5 * acc * 0.04, atol=1e-15)
    # saturated case, by hand: v0 = 3.9, a = 2 reaches 4 after 0.05 s, then cruises 0.15 s
    p, v = kinematics_step(torch.zeros(1, 2, dtype=torch.float64),
                           torch.tensor([[3.9, 0.0]], dtype=torch.float64),
                           torch.tensor([[2.0, 0.0]], dtype=torch.float64), 0.2, 4.0)
    assert v[0, 0].item() == 4.0
    assert p[0, 0].item() == pytest.approx(3.9 * 0.05 + 0.5 * 2 * 0.05**2 + 4.0 * 0.15, abs=1e-12)


def run_controller(a_cmd, steps, k_i, mass, vel0=0.0, v_max=100.0, zero=True):
    pos = torch.zeros(1, 2, dtype=torch.float64)
    vel = torch.full((1, 2), vel0, dtype=torch.float64)
    force = torch.zeros(1, 2, dtype=torch.float64)
    a_meas = torch.zeros(1, 2, dtype=torch.float64)
    cmd = torch.tensor([a_cmd], dtype=torch.float64)
    accs = []
    for _ in range(steps):
        pos, vel, force, a_meas = dynamics_step(pos, vel, force, cmd, a_meas, dt=0.2,
                                                vel_max=v_max, mass=mass, k_i=k_i,
                                                zero_overspeed=zero)
        accs.append(a_meas.clone())
    return torch.cat(accs), pos, vel


def test_integral_controller_converges_geometrically_to_the_command():
    cmd = torch.tensor([1.5, -0.7], dtype=torch.float64)
    accs, _, _ = run_controller(cmd.tolist(), 60, k_i=0.1, mass=0.5)
    err = (cmd - accs).abs()
    # e_t = (1 - K_I / m)^t · a_cmd for a_meas = Δv/dt of a constant-force step
    expected = cmd.abs() * 0.8 ** torch.arange(1, 61, dtype=torch.float64).unsqueeze(1)
    assert torch.allclose(err, expected, rtol=1e-9, atol=1e-12)
    assert err[-1].max() < 1e-5
    # the paper's gains (K_I = 0.5, m = 0.5 kg) track a constant command after one step
    accs, _, _ = run_controller(cmd.tolist(), 3, k_i=0.5, mass=0.5)
    assert torch.allclose(accs, cmd.expand(3, 2), atol=1e-12)


def test_point_mass_motion_is_exact_for_a_constant_force():
    _, pos, vel = run_controller([1.0, -2.0], 1, k_i=0.5, mass=0.5)
    assert torch.allclose(vel, torch.tensor([[0.2, -0.4]], dtype=torch.float64))
    assert torch.allclose(pos, torch.tensor([[0.02, -0.04]], dtype=torch.float64))


def test_overspeed_command_is_zeroed_only_when_pushing_further():
    kw = {"dt": 0.2, "vel_max": 5.0, "mass": 0.5, "k_i": 0.5}
    z = torch.zeros(1, 2)
    vel = torch.tensor([[5.5, -5.5]])
    # pushing both over-limit components further: both commands are zeroed -> no force
    _, v, f, _ = dynamics_step(z, vel, z, torch.tensor([[2.0, -2.0]]), z, **kw)
    assert f.tolist() == [[0.0, 0.0]] and torch.equal(v, vel)
    # braking commands pass; at |v| = v_max exactly nothing is zeroed
    _, _, f, _ = dynamics_step(z, vel, z, torch.tensor([[-2.0, 2.0]]), z, **kw)
    assert f.tolist() == [[-1.0, 1.0]]
    _, _, f, _ = dynamics_step(z, torch.tensor([[5.0, 1.0]]), z, torch.tensor([[2.0, 2.0]]), z, **kw)
    assert f.tolist() == [[1.0, 1.0]]
    # the rule can be switched off
    _, _, f, _ = dynamics_step(z, vel, z, torch.tensor([[2.0, -2.0]]), z, zero_overspeed=False, **kw)
    assert f.tolist() == [[1.0, -1.0]]


def scripted_env(delay, dynamics="kinematics", q=1):
    env = RunwayInspectionEnv(preset("indoor", n_agents=q, delay_steps=delay, dynamics=dynamics),
                              batch_size=2, seed=0)
    start = TensorDict({"agents": TensorDict({"position": torch.zeros(2, q, 2)}, [2, q])}, [2])
    return env, env.reset(start)


@pytest.mark.parametrize("dynamics", ["kinematics", "dynamics"])
@pytest.mark.parametrize("delay", [0, 1, 3])
def test_impulse_shows_up_exactly_delay_steps_later(delay, dynamics):
    env, td = scripted_env(delay, dynamics)
    vels = []
    for t in range(delay + 3):
        a = torch.zeros(2, 1, 2)
        if t == 0:
            a[0, 0] = torch.tensor([1.0, -2.0])  # world 0 only
        td["agents", "action"] = a
        td = env.step(td)["next"]
        vels.append(td["agents", "velocity"][:, 0].clone())
    vels = torch.stack(vels)  # [T, B, 2]
    assert (vels[:delay] == 0).all()  # nothing moves before the command is applied
    assert torch.allclose(vels[delay, 0], torch.tensor([0.2, -0.4]))  # a·dt at step D
    assert vels[:, 1].abs().max() == 0  # the other world never moved
    if dynamics == "kinematics":  # an impulse: the velocity stays, nothing is added
        assert torch.allclose(vels[delay:, 0], vels[delay, 0].expand(3, 2))


def test_kinematics_clips_velocity_per_axis_and_dynamics_does_not():
    for dynamics, bound_holds in (("kinematics", True), ("dynamics", False)):
        env, td = scripted_env(0, dynamics)
        for _ in range(20):  # 4 s at 1.5 m/s² would reach 6 m/s > 4 m/s
            td["agents", "action"] = torch.full((2, 1, 2), 1.5)
            td = env.step(td)["next"]
        v = td["agents", "velocity"]
        if bound_holds:
            assert torch.equal(v, torch.full_like(v, 4.0))  # per axis: diagonal speed 5.66
        else:
            # 3.9 m/s after 13 steps is under the bound, so step 14 still accelerates
            # to 4.2 m/s; beyond it the command is zeroed and the speed holds
            assert torch.allclose(v, torch.full_like(v, 4.2), atol=1e-5)


def test_history_is_observed_oldest_first():
    env, td = scripted_env(3, q=1)
    cmds = [torch.tensor([0.5, -0.5]), torch.tensor([1.0, 2.0]), torch.tensor([-2.0, 1.5])]
    for c in cmds:
        td["agents", "action"] = c.expand(2, 1, 2).clone()
        td = env.step(td)["next"]
    hist = td["agents", "observation"][0, 0, 4:10].reshape(3, 2)
    assert torch.allclose(hist, torch.stack(cmds) / 2.0)  # / a_max
    assert torch.equal(env.history[0, 0], torch.stack(cmds))


def test_commands_are_clipped_to_the_action_bound():
    env, td = scripted_env(0)
    td["agents", "action"] = torch.full((2, 1, 2), 50.0)
    td = env.step(td)["next"]
    assert torch.allclose(td["agents", "velocity"], torch.full((2, 1, 2), 0.4))


def test_kinematics_clips_an_over_limit_velocity_at_once():
    # |v| > v_max can come from a dynamics-mode state: clipped at the start of the step
    pos = torch.zeros(4, 2, dtype=torch.float64)
    vel = torch.tensor([[5.5, -5.5], [5.5, 0.0], [5.5, 0.0], [4.5, 0.0]], dtype=torch.float64)
    acc = torch.tensor([[0.0, 0.0], [1.0, 0.0], [-1.0, 0.0], [-2.0, 0.0]], dtype=torch.float64)
    p, v = kinematics_step(pos, vel, acc, 0.2, 5.0)
    assert torch.isfinite(p).all()
    assert v[:2].abs().max() == 5.0 and torch.allclose(p[:2], v[:2] * 0.2)
    # braking but still over the bound at the end: the free parabola
    assert v[2, 0].item() == 5.0 and p[2, 0].item() == pytest.approx(5.5 * 0.2 - 0.5 * 0.04)
    # braking back under the bound: free motion too
    assert v[3, 0].item() == pytest.approx(4.1) and p[3, 0].item() == pytest.approx(4.5 * 0.2 - 0.04)
