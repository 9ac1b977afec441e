"""FusedAdamStep: the same parameters and state as ``Adam(fused=True).step()``, to the bit."""

import copy

import pytest
import torch
from torch import nn

from runway_rl.d4pg.fused_adam_step import FusedAdamStep


def _net(seed):
    torch.manual_seed(seed)
    return nn.Sequential(nn.Linear(5, 16), nn.ReLU(), nn.Linear(16, 3))


def _grads(net, i):
    g = torch.Generator().manual_seed(i)
    net(torch.randn(8, 5, generator=g)).pow(2).sum().backward()


def _run(net, opt, step, zero, n, sched=None, start=0):
    for i in range(start, start + n):
        zero()
        _grads(net, i)
        step()
        if sched is not None:
            sched.step()


def _same(a: nn.Module, oa, b: nn.Module, ob):
    for pa, pb in zip(a.parameters(), b.parameters(), strict=True):
        assert torch.equal(pa, pb)
    sa, sb = oa.state_dict()["state"], ob.state_dict()["state"]
    assert sa.keys() == sb.keys() and sa
    for k in sa:
        for name in ("step", "exp_avg", "exp_avg_sq"):
            assert torch.equal(sa[k][name], sb[k][name]), (k, name)


@pytest.mark.parametrize("wd", [0.0, 0.01])
def test_matches_adam_step_bit_for_bit_with_a_schedule(wd):
    ref, fast = _net(0), _net(0)
    o_ref = torch.optim.Adam(ref.parameters(), lr=3e-3, weight_decay=wd, fused=True)
    o_fast = torch.optim.Adam(fast.parameters(), lr=3e-3, weight_decay=wd, fused=True)
    s_ref = torch.optim.lr_scheduler.LinearLR(o_ref, 1.0, 0.1, total_iters=6)
    s_fast = torch.optim.lr_scheduler.LinearLR(o_fast, 1.0, 0.1, total_iters=6)
    f = FusedAdamStep(o_fast)
    _run(ref, o_ref, o_ref.step, lambda: o_ref.zero_grad(set_to_none=True), 10, s_ref)
    _run(fast, o_fast, f.step, f.zero_grad, 10, s_fast)
    assert f._lists is not None  # the fast path ran (after the first, state-making step)
    _same(ref, o_ref, fast, o_fast)


def test_after_load_state_dict_it_steps_the_loaded_state():
    ref, fast = _net(1), _net(2)
    o_ref = torch.optim.Adam(ref.parameters(), lr=1e-2, fused=True)
    o_fast = torch.optim.Adam(fast.parameters(), lr=1e-2, fused=True)
    f = FusedAdamStep(o_fast)
    _run(fast, o_fast, f.step, f.zero_grad, 3)  # the lists now point at this state
    _run(ref, o_ref, o_ref.step, lambda: o_ref.zero_grad(set_to_none=True), 4)
    fast.load_state_dict(ref.state_dict())
    o_fast.load_state_dict(copy.deepcopy(o_ref.state_dict()))  # new state tensors
    _run(ref, o_ref, o_ref.step, lambda: o_ref.zero_grad(set_to_none=True), 3, start=4)
    _run(fast, o_fast, f.step, f.zero_grad, 3, start=4)
    _same(ref, o_ref, fast, o_fast)


def test_falls_back_to_adam_step_where_the_fast_path_does_not_apply():
    net = _net(3)
    two_groups = torch.optim.Adam([{"params": net[0].parameters()},
                                   {"params": net[2].parameters(), "lr": 1e-4}], fused=True)
    f = FusedAdamStep(two_groups)
    _grads(net, 0)
    f.step()
    f.step()
    assert f._lists is None and all(two_groups.state[p]["step"] == 2 for p in net.parameters())
    net[2].bias.grad = None  # a parameter without a gradient
    one = torch.optim.Adam(net.parameters(), fused=True)
    g = FusedAdamStep(one)
    _grads(net, 1)
    g.step()
    net[2].bias.grad = None
    g.step()  # the stock step skips it; so does the fallback
    assert one.state[net[2].bias]["step"] == 1 and one.state[net[0].weight]["step"] == 2


def test_needs_a_fused_adam():
    net = _net(4)
    with pytest.raises(ValueError, match="fused=True"):
        FusedAdamStep(torch.optim.Adam(net.parameters()))
    with pytest.raises(ValueError, match="fused=True"):
        FusedAdamStep(torch.optim.SGD(net.parameters(), lr=0.1))
