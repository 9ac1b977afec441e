"""Private TorchRL / tensordict internals the project relies on, one test each.

Each test fails with a message naming the internal, where we use it and what to do,
when an upgrade removes it, changes its signature, or makes it behave differently from
the public path it stands in for. Pinned versions: see pyproject.toml.
"""

from __future__ import annotations

import copy
import inspect
import os
import signal

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.envs import EnvBase
from torchrl.objectives import SoftUpdate

from runway_rl.envs import RunwayInspectionEnv, preset


def _require(cond: bool, internal: str, used_by: str, todo: str) -> None:
    if not cond:
        pytest.fail(f"TorchRL/tensordict internal changed: {internal} (used by {used_by}). "
                    f"{todo}", pytrace=False)


def _params(fn) -> list[str]:
    """Parameter names, without self / cls."""
    return [p for p in inspect.signature(fn).parameters if p not in ("self", "cls")]


def test_soft_update_sources_and_targets():
    """``ForeachSoftUpdate`` lerps the flat lists of ``SoftUpdate._sources`` / ``_targets``
    (keys ``k`` / ``target_k``) instead of calling the stock ``step``."""
    from runway_rl.d4pg import D4PGLoss, ForeachSoftUpdate, make_actor, make_critic

    env = RunwayInspectionEnv(preset("indoor"), batch_size=1)
    torch.manual_seed(0)
    actor = make_actor(env.obs_dim, env.agent_action_spec, hidden=(8, 8))
    critic = make_critic(env.obs_dim, 2, n_atoms=5, hidden=(8, 8))
    ours_loss = D4PGLoss(actor, critic, v_min=0.0, v_max=4.0, n_atoms=5)
    stock_loss = copy.deepcopy(ours_loss)
    ours, stock = ForeachSoftUpdate(ours_loss, eps=0.9), SoftUpdate(stock_loss, eps=0.9)
    where = "runway_rl.d4pg.soft_update.ForeachSoftUpdate"
    todo = ("Adapt ForeachSoftUpdate._flat_pairs to the new layout, or let D4PGLearner use "
            "torchrl.objectives.SoftUpdate (same semantics, ~1 ms slower per update).")
    for name in ("_sources", "_targets", "initialized", "eps"):
        _require(hasattr(ours, name), f"SoftUpdate.{name}", where, todo)
    keys = {k if isinstance(k, str) else k[0] for k in ours._sources.keys(True, True)}
    targets = {k if isinstance(k, str) else k[0] for k in ours._targets.keys(True, True)}
    _require(keys and {f"target_{k}" for k in keys} <= targets,
             "SoftUpdate._targets keys 'target_<source key>'", where, todo)
    for upd in (ours, stock):
        if not upd.initialized:
            upd.init_()
    with torch.no_grad():  # move the online networks away from the targets
        for loss in (ours_loss, stock_loss):
            for p in loss.actor_network_params.values(True, True):
                p.add_(1.0)
            for p in loss.critic_network_params.values(True, True):
                p.mul_(-2.0)
    ours.step()
    stock.step()
    for name in ("target_actor_network_params", "target_critic_network_params"):
        a, b = getattr(ours_loss, name), getattr(stock_loss, name)
        for key, value in a.items(True, True):
            _require(torch.allclose(value, b.get(key), atol=1e-6),
                     f"SoftUpdate.step semantics ({name}.{key} differs from the stock step)",
                     where, todo)


def test_tensordict_module_write_to_tensordict():
    """``TensorOutModule`` overrides ``TensorDictModule._write_to_tensordict`` (a cheaper
    write of plain-tensor outputs); forward must still call it and give stock results."""
    from runway_rl.d4pg.networks import TensorOutModule

    where = "runway_rl.d4pg.networks.TensorOutModule"
    todo = ("Adapt TensorOutModule to the new method (or drop the override: it only saves "
            "~150 µs per module call).")
    _require(hasattr(TensorDictModule, "_write_to_tensordict"),
             "TensorDictModule._write_to_tensordict exists", where, todo)
    _require(_params(TensorDictModule._write_to_tensordict)
             == ["tensordict", "tensors", "tensordict_out", "out_keys"],
             f"TensorDictModule._write_to_tensordict signature "
             f"{_params(TensorDictModule._write_to_tensordict)}", where, todo)
    lin = nn.Linear(3, 2)
    ours = TensorOutModule(lin, in_keys=[("agents", "obs")], out_keys=[("agents", "out")])
    stock = TensorDictModule(lin, in_keys=[("agents", "obs")], out_keys=[("agents", "out")])
    td = TensorDict({"agents": TensorDict({"obs": torch.randn(4, 3)}, [4])}, [4])
    calls = []
    real = TensorOutModule._write_to_tensordict

    def spy(self, *args, **kwargs):
        calls.append(1)
        return real(self, *args, **kwargs)

    TensorOutModule._write_to_tensordict = spy
    try:
        a = ours(td.clone())
    finally:
        TensorOutModule._write_to_tensordict = real
    _require(bool(calls), "TensorDictModule.forward calls _write_to_tensordict", where, todo)
    b = stock(td.clone())
    _require(set(a.keys(True, True)) == set(b.keys(True, True))
             and torch.equal(a["agents", "out"], b["agents", "out"]),
             "TensorDictModule output written by _write_to_tensordict", where, todo)


def test_env_reset_proc_data():
    """``RunwayInspectionEnv._reset_proc_data`` replaces ``EnvBase._reset_proc_data`` (a
    row-wise partial-reset merge) and calls ``EnvBase._complete_done`` and
    ``_reset_check_done``: same signatures, still called by ``reset``, same result."""
    where = "runway_rl.envs.runway_env.RunwayInspectionEnv._reset_proc_data"
    todo = ("Adapt the override to TorchRL's new reset post-processing, or delete it "
            "(TorchRL's merge is correct, ~2 ms slower per partial reset at B = 4096).")
    for name, params in (("_reset_proc_data", ["tensordict", "tensordict_reset"]),
                         ("_complete_done", ["done_spec", "data"]),
                         ("_reset_check_done", ["tensordict", "tensordict_reset"])):
        _require(hasattr(EnvBase, name), f"EnvBase.{name} exists", where, todo)
        got = _params(getattr(EnvBase, name))
        _require(got == params, f"EnvBase.{name} signature {got}", where, todo)

    class TorchRLMerge(RunwayInspectionEnv):
        _reset_proc_data = EnvBase._reset_proc_data

    results, inputs, calls = [], [], []
    real = RunwayInspectionEnv._reset_proc_data

    def spy(self, *args):
        calls.append(1)
        return real(self, *args)

    for cls in (RunwayInspectionEnv, TorchRLMerge):
        env = cls(preset("indoor", n_agents=2, failure_prob=0.5), batch_size=6, seed=4)
        td = env.reset()
        td["agents", "action"] = torch.linspace(-2, 2, 24).view(6, 2, 2)
        _, nxt = env.step_and_maybe_reset(td)
        nxt["done"] = torch.tensor([True, False, False, True, False, False]).view(6, 1)
        inputs.append(nxt.clone())
        if cls is RunwayInspectionEnv:
            RunwayInspectionEnv._reset_proc_data = spy
        try:
            results.append((env.maybe_reset(nxt), env.pos.clone()))
        finally:
            RunwayInspectionEnv._reset_proc_data = real
    _require(bool(calls), "EnvBase.reset / maybe_reset call _reset_proc_data", where, todo)
    (mine, pos_a), (ref, pos_b) = results
    _require(set(mine.keys(True, True)) == set(ref.keys(True, True)),
             "partial-reset output keys", where, todo)
    for key in ref.keys(True, True):
        _require(torch.equal(mine[key], ref[key]), f"partial-reset merge of {key}", where, todo)
    assert torch.equal(pos_a, pos_b)
    assert (mine["step_count"][:, 0] == torch.tensor([0, 1, 1, 0, 1, 1])).all()
    # the input's entries are replaced, never written into
    assert torch.equal(inputs[0]["agents", "observation"], inputs[1]["agents", "observation"])


def test_tensordict_new_unsafe():
    """``RunwayInspectionEnv._output`` builds its output with ``TensorDict._new_unsafe``
    (no per-entry validation): it must still exist and build what the constructor does."""
    where = ("runway_rl.envs.runway_env.RunwayInspectionEnv._output and "
             "runway_rl.d4pg.gather_storage._gather")
    todo = "Build the output with TensorDict(...) (validated, a few µs slower)."
    _require(hasattr(TensorDict, "_new_unsafe"), "TensorDict._new_unsafe exists", where, todo)
    data = {"x": torch.ones(3, 2), "y": torch.zeros(3, 1, dtype=torch.bool)}
    fast = TensorDict._new_unsafe(dict(data), batch_size=torch.Size([3]), device=None)
    slow = TensorDict(dict(data), batch_size=[3])
    _require(fast.batch_size == slow.batch_size and set(fast.keys()) == set(slow.keys())
             and all(torch.equal(fast[k], slow[k]) for k in slow.keys()),  # noqa: SIM118
             # (iterating a TensorDict walks its batch dimension, not its keys)
             "TensorDict._new_unsafe(source, batch_size, device) result", where, todo)


def test_torch_fused_adam_kernel():
    """``FusedAdamStep`` calls torch's private ``torch._fused_adam_`` (the kernel behind
    ``Adam(fused=True)``) and ``_foreach_add_`` on the step counters, as torch's
    ``_fused_adam`` does: the op must keep its arguments, and torch's Adam must still
    reach it the same way (else the two paths may no longer agree bit for bit)."""
    from torch.optim import adam

    where = "runway_rl.d4pg.fused_adam_step.FusedAdamStep.step"
    todo = ("Compare with torch/optim/adam.py's _fused_adam and update the call, or let "
            "FusedAdamStep.step call optim.step() (~0.1 ms slower per optimiser step).")
    _require(hasattr(torch, "_fused_adam_"), "torch._fused_adam_ exists", where, todo)
    schema = str(torch.ops.aten._fused_adam_.default._schema)
    for arg in ("grads", "exp_avgs", "exp_avg_sqs", "max_exp_avg_sqs", "state_steps",
                "float lr", "float beta1", "float beta2", "float weight_decay", "float eps",
                "bool amsgrad", "bool maximize", "grad_scale", "found_inf"):
        _require(arg in schema, f"torch._fused_adam_ argument {arg!r} ({schema})", where, todo)
    src = inspect.getsource(adam._fused_adam)
    _require("torch._foreach_add_(device_state_steps, 1)" in src
             and "torch._fused_adam_" in src,
             "torch.optim.adam._fused_adam increments the steps, then calls _fused_adam_",
             where, todo)


def test_multiprocess_collector_procs():
    """``training.collector.dead_workers`` reads the collector's ``procs`` (the worker
    ``multiprocessing.Process`` list) to stop a run whose worker died."""
    from runway_rl.d4pg import GaussianExploration, make_actor
    from runway_rl.training.collector import dead_workers, make_collector, shutdown_collector

    where = "runway_rl.training.collector.dead_workers"
    todo = ("Find the worker processes where TorchRL now keeps them (without them a dead "
            "worker is only seen by the bounded weight push, after its timeout).")
    cfg = preset("indoor")
    env = RunwayInspectionEnv(cfg, batch_size=1)
    actor = make_actor(env.obs_dim, env.agent_action_spec, hidden=(8,))
    explore = GaussianExploration(actor, env.agent_action_spec)
    collector = make_collector(cfg, explore, workers=1, envs_per_worker=2, frames_per_batch=8)
    try:
        procs = getattr(collector, "procs", None)
        _require(isinstance(procs, list) and len(procs) == 1
                 and all(hasattr(p, a) for p in procs
                         for a in ("is_alive", "pid", "exitcode", "name")),
                 "MultiSyncCollector.procs: one multiprocessing.Process per worker",
                 where, todo)
        assert dead_workers(collector) == []
        os.kill(procs[0].pid, signal.SIGKILL)
        procs[0].join(timeout=10)
        _require(len(dead_workers(collector)) == 1 and "exit code -9" in dead_workers(
            collector)[0], "MultiSyncCollector.procs reflect a killed worker", where, todo)
    finally:
        shutdown_collector(collector)


def test_lazy_tensor_storage_holds_a_tensordict_read_by_get():
    """``GatherTensorStorage`` (d4pg/gather_storage.py) reads ``LazyTensorStorage._storage``
    and overrides ``get``, which the replay buffer's ``sample`` must call."""
    from torchrl.data import LazyTensorStorage, RandomSampler, TensorDictReplayBuffer

    store = LazyTensorStorage(10)
    rb = TensorDictReplayBuffer(storage=store, sampler=RandomSampler(), batch_size=4)
    rb.extend(TensorDict({"x": torch.arange(6.0)}, [6]))
    data = getattr(store, "_storage", None)
    _require(isinstance(data, TensorDict) and data.batch_size == (10,),
             "LazyTensorStorage._storage (the items as one TensorDict of the capacity)",
             "runway_rl.d4pg.gather_storage", "read the rows through the new attribute or "
             "drop the fast path (make_replay_buffer: LazyTensorStorage)")
    calls = []
    real = store.get
    store.get = lambda index: calls.append(index) or real(index)
    rb.sample()
    _require(len(calls) == 1, "ReplayBuffer.sample -> storage.get(index)",
             "runway_rl.d4pg.gather_storage", "override the method sample now calls")
