"""Replay: only working quads' transitions are stored, priorities steer sampling, checkpoints."""

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from runway_rl.d4pg import (
    TransitionBuilder,
    annealed_beta,
    make_actor,
    make_replay_buffer,
    set_beta,
)
from runway_rl.envs import RunwayInspectionEnv, preset


def items(n):
    return TensorDict({"agents": {"observation": torch.arange(n, dtype=torch.float32)[:, None]
                                  .expand(n, 4).clone()},
                       "gamma": torch.ones(n, 1)}, [n])


def test_failed_quad_transitions_never_enter_the_buffer():
    torch.manual_seed(0)
    cfg = preset("outdoor", n_agents=3, failure_prob=1.0, failure_window=2.0, max_steps=25)
    env = RunwayInspectionEnv(cfg, batch_size=6, seed=2)
    actor = make_actor(env.obs_dim, env.agent_action_spec, hidden=(16, 16))
    with torch.no_grad():
        ro = env.rollout(40, actor, break_when_any_done=False)
    alive = ro["next", "agents", "alive"]
    assert (~alive).any()
    rb = make_replay_buffer(capacity=10_000, batch_size=64)
    rb.extend(TransitionBuilder(0.99, 5)(ro))
    assert len(rb) == int(alive.sum())
    stored = rb.storage[: len(rb)]
    parked = (env.park / env.p_scale).float()
    for key in [("agents", "observation"), ("next", "agents", "observation")]:
        assert not torch.isclose(stored[key][:, :2], parked, atol=1e-6).all(-1).any()


def test_td_error_is_the_priority_and_beta_is_settable():
    """Our wiring of TorchRL's prioritised buffer: the loss's "td_error" entry sets the
    priorities (high-error items are drawn more and get smaller importance weights), and
    ``set_beta`` reaches the sampler (beta 1 shrinks the weights of likely items more)."""
    rb = make_replay_buffer(capacity=1000, batch_size=500, alpha=0.6, beta=0.4, eps=1e-5,
                            generator=torch.Generator().manual_seed(0))
    rb.extend(items(100))
    everything = items(100)
    everything["index"] = torch.arange(100)
    everything["td_error"] = torch.where(torch.arange(100) < 10, 100.0, 1.0)
    rb.update_tensordict_priority(everything)
    s = rb.sample()
    hot = s["index"] < 10
    assert hot.float().mean() > 0.4  # 10 % of the items, drawn ~64 % of the time
    w_hot = s["priority_weight"][hot].max()
    assert w_hot < s["priority_weight"][~hot].min()
    set_beta(rb, 1.0)
    s = rb.sample()
    assert s["priority_weight"][s["index"] < 10].max() < 0.9 * w_hot


def test_generator_makes_sampling_reproducible():
    for prioritized in (True, False):
        draws = []
        for _ in range(2):
            rb = make_replay_buffer(capacity=100, batch_size=32, prioritized=prioritized,
                                    generator=torch.Generator().manual_seed(3))
            rb.extend(items(100))
            draws.append(rb.sample()["agents", "observation"][:, 0])
        assert torch.equal(draws[0], draws[1])
        assert len(set(draws[0].tolist())) > 10


def test_uniform_buffer_and_beta_schedule():
    rb = make_replay_buffer(capacity=50, batch_size=8, prioritized=False)
    rb.extend(items(60))
    assert len(rb) == 50  # ring buffer
    s = rb.sample()
    assert s.batch_size == (8,) and "priority_weight" not in s.keys()  # noqa: SIM118
    set_beta(rb, 0.7)  # no-op, no error
    assert annealed_beta(0.0) == 0.4 and annealed_beta(0.5) == pytest.approx(0.7)
    assert annealed_beta(2.0) == 1.0


@pytest.mark.parametrize("storage", ["tensor", "memmap"])
def test_dumps_loads_round_trip(tmp_path, storage):
    def make(name):
        scratch = str(tmp_path / name) if storage == "memmap" else None
        return make_replay_buffer(capacity=200, batch_size=16, storage=storage,
                                  scratch_dir=scratch)

    rb = make("scratch")
    rb.extend(items(120))
    upd = items(120)
    upd["index"] = torch.arange(120)
    upd["td_error"] = torch.linspace(0.1, 5.0, 120)
    rb.update_tensordict_priority(upd)
    rb.dumps(tmp_path / "ckpt")
    back = make("scratch2")
    back.loads(tmp_path / "ckpt")
    assert len(back) == 120
    assert torch.equal(back.storage[:120]["agents", "observation"],
                       rb.storage[:120]["agents", "observation"])
    np.random.seed(5)  # TorchRL's prioritised sampler draws from NumPy's global RNG
    a = rb.sample()
    np.random.seed(5)
    b = back.sample()
    assert torch.equal(a["index"], b["index"])
    torch.testing.assert_close(a["priority_weight"], b["priority_weight"])


def test_memmap_scratch_dir_must_be_empty_unless_cleared(tmp_path):
    scratch = tmp_path / "scratch"
    rb = make_replay_buffer(capacity=50, storage="memmap", scratch_dir=str(scratch))
    rb.extend(items(10))
    rb.dumps(tmp_path / "ckpt")
    del rb
    with pytest.raises(ValueError, match="is not empty"):
        make_replay_buffer(capacity=50, storage="memmap", scratch_dir=str(scratch))
    resumed = make_replay_buffer(capacity=50, storage="memmap", scratch_dir=str(scratch),
                                 clear_scratch=True)
    resumed.loads(tmp_path / "ckpt")
    resumed.extend(items(5))
    assert len(resumed) == 15


@pytest.mark.parametrize("kwargs, match", [
    ({"capacity": 0}, "capacity"), ({"batch_size": 0}, "batch_size"),
    ({"storage": "disk"}, "storage"), ({"alpha": -1.0}, "alpha"), ({"eps": 0.0}, "eps"),
    ({"scratch_dir": "/tmp/x"}, "scratch_dir"),
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make_replay_buffer(**kwargs)


def _stock_twin(rb):
    """The same buffer's storage read through TorchRL's own LazyTensorStorage.get."""
    from torchrl.data import LazyTensorStorage

    return lambda index: LazyTensorStorage.get(rb.storage, index)


@pytest.mark.parametrize("filled", [40, 200])  # partly filled, full
def test_gather_storage_reads_what_the_stock_storage_reads(filled):
    from runway_rl.d4pg.gather_storage import GatherTensorStorage

    rb = make_replay_buffer(capacity=200, batch_size=16, prioritized=False)
    assert isinstance(rb.storage, GatherTensorStorage)
    data = items(filled)
    data["next"] = {"terminated": torch.arange(filled)[:, None] % 3 == 0}
    rb.extend(data)
    stock = _stock_twin(rb)
    g = torch.Generator().manual_seed(1)
    for index in (torch.randint(0, filled, (64,), generator=g), torch.tensor([filled - 1, 0, 0]),
                  torch.tensor([-1, 3]), slice(2, 9), 5, [1, 4]):
        got, want = rb.storage.get(index), stock(index)
        assert got.batch_size == want.batch_size and got.device == want.device
        assert got["next"].batch_size == want["next"].batch_size
        assert set(got.keys(True, True)) == set(want.keys(True, True))
        assert (got == want).all(), index
        assert got["next", "terminated"].dtype == torch.bool
    for bad in (torch.tensor([filled]), torch.tensor([0, 10**6])):  # past the stored items
        with pytest.raises(IndexError):
            stock(bad)
        with pytest.raises(IndexError):
            rb.storage.get(bad)


@pytest.mark.parametrize("prioritized", [False, True])
def test_gather_storage_samples_the_stock_batches(prioritized):
    """Same seeds, same buffer content: the sampled batches are identical."""
    from torchrl.data import LazyTensorStorage

    batches = []
    for cls in (None, LazyTensorStorage):
        rb = make_replay_buffer(capacity=500, batch_size=32, prioritized=prioritized,
                                generator=torch.Generator().manual_seed(3))
        if cls is not None:
            rb.storage.__class__ = cls  # the stock read path on the same storage object
        rb.extend(items(300))
        np.random.seed(0)
        batches.append([rb.sample() for _ in range(3)])
    for a, b in zip(*batches, strict=True):
        assert torch.equal(a["agents", "observation"], b["agents", "observation"])
        assert torch.equal(a["index"], b["index"])
