"""`RunwayInspectionEnv`: B independent worlds of Q quadrotors inspecting a tiled area.

A TorchRL ``EnvBase`` with batch_size [B]; the multi-agent group "agents" has batch
[B, Q]. All of ``_reset`` / ``_step`` is tensor ops (no loop over worlds, agents or
tiles). The world state lives in the env (position, velocity, command history,
controller force, tile state, failures) and is written out every step:

    ("agents", "observation") [B, Q, O] float   paper eq. 5, see ``observation.py``
    ("agents", "position")    [B, Q, 2] m       origin at the area's centre, x along length
    ("agents", "velocity")    [B, Q, 2] m/s
    ("agents", "alive")       [B, Q, 1] bool
    ("agents", "action")      [B, Q, 2] m/s²    commanded acceleration (input)
    ("agents", "reward")      [B, Q, 1]         paper eq. 9, see ``reward.py``
    "inspected"               [B, S_L, S_W] bool
    "failure_step"            [B, Q] int64      step at which a quad fails, −1 = never
    "step_count"              [B, 1] int64
    "done" / "terminated" / "truncated" [B, 1] bool

``reset`` honours ``("agents", "position")`` [B, Q, 2] and ``"failure_step"`` [B, Q] in
its input to script initial conditions (for the worlds being reset); collectors'
automatic partial resets pass only ``"_reset"`` and get random starts. For a partial
reset by hand, follow TorchRL's contract: pass the current data of all worlds (e.g. the
last ``"next"`` tensordict) plus ``"_reset"``, with the scripted values written into the
reset worlds' rows (TorchRL copies the input's rows of the other worlds into the output),
or call ``reset(td, select_reset_only=True)`` for random starts.

Speed (hand-written, TorchRL has no batched geometry): the hot path avoids
``torch.where`` / ``masked_fill`` (slow CPU kernels) in favour of float arithmetic and
mirrors positions as [2, Q, B] so that the tile test (``inspection.py``) broadcasts along
the contiguous world dimension; the state lives in ``state.WorldState``.
benchmarks/env_throughput.py measures it (results in benchmarks/RESULTS.md).
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from runway_rl.envs.config import RunwayConfig
from runway_rl.envs.coverage import over_area
from runway_rl.envs.dynamics import dynamics_step, kinematics_step
from runway_rl.envs.geometry import tile_edges
from runway_rl.envs.inspection import inspect_tiles
from runway_rl.envs.observation import build_observation, cyclic_others, observation_size
from runway_rl.envs.reward import agent_reward_t
from runway_rl.envs.state import WorldState, transposed
from runway_rl.envs.worlds import sample_failures, sample_starts, start_half_extent


class RunwayInspectionEnv(EnvBase):
    """Batched multi-agent runway inspection (see module docstring for the keys)."""

    def __init__(self, cfg: RunwayConfig | dict, batch_size: int = 1, device=None,
                 seed: int | None = None, dtype: torch.dtype = torch.float32):
        if isinstance(cfg, dict):
            cfg = RunwayConfig(**cfg)
        if not isinstance(cfg, RunwayConfig):
            raise TypeError(f"cfg must be a RunwayConfig or a dict, got {type(cfg).__name__}")
        if not isinstance(batch_size, int) or batch_size < 1:
            raise ValueError(f"batch_size must be an integer >= 1 (got {batch_size!r})")
        super().__init__(device=device, batch_size=torch.Size([batch_size]))
        self.cfg = cfg
        self.n_agents = q = cfg.n_agents
        self.n_worlds = b = batch_size
        self._dtype = dtype
        dev = self.device
        self.edges_x, self.edges_y = tile_edges(cfg.length, cfg.width, cfg.tiles_long,
                                                cfg.tiles_wide, dtype=dtype, device=dev)
        self.mask = torch.tensor(cfg.tile_mask(), dtype=torch.bool, device=dev)
        self.n_tiles = int(self.mask.sum())
        self.others = cyclic_others(q, device=dev)
        self._undone_init = (~self.mask).to(dtype)  # [S_L, S_W]: tiles outside count as done
        half = torch.tensor([cfg.length / 2, cfg.width / 2], dtype=dtype, device=dev)
        self.init_half_extent = start_half_extent(cfg, dtype, dev)  # ±init_extent·(L, W)
        self.park = -(half + cfg.park_offset)  # m, where failed quads are parked
        # positions are scaled by the larger of the start box and the park point
        self.p_scale = torch.maximum(self.init_half_extent, self.park.abs())
        self.obs_dim = observation_size(q, cfg.delay_steps, cfg.action_history,
                                        cfg.tiles_long * cfg.tiles_wide, cfg.others_history)
        self._bq = torch.Size([b, q])
        self._n_cells = cfg.tiles_long * cfg.tiles_wide
        self._make_specs(b, q)
        self._s = WorldState.initial(b, q, cfg.delay_steps, self._undone_init, dtype, dev)
        self._rng = torch.Generator(device=dev)
        self._set_seed(seed)

    # ------------------------------------------------------------------ specs
    def _make_specs(self, b: int, q: int) -> None:
        c, dev, dt = self.cfg, self.device, self._dtype
        bool_spec = lambda *s: Categorical(2, shape=torch.Size(s), dtype=torch.bool, device=dev)
        self.observation_spec = Composite(
            agents=Composite(
                observation=Unbounded((b, q, self.obs_dim), dtype=dt, device=dev),
                position=Unbounded((b, q, 2), dtype=dt, device=dev),
                velocity=Unbounded((b, q, 2), dtype=dt, device=dev),
                alive=bool_spec(b, q, 1),
                shape=(b, q), device=dev),
            inspected=bool_spec(b, c.tiles_long, c.tiles_wide),
            failure_step=Unbounded((b, q), dtype=torch.int64, device=dev),
            step_count=Unbounded((b, 1), dtype=torch.int64, device=dev),
            shape=(b,), device=dev)
        self.action_spec = Composite(
            agents=Composite(
                action=Bounded(-c.accel_max, c.accel_max, (b, q, 2), dtype=dt, device=dev),
                shape=(b, q), device=dev),
            shape=(b,), device=dev)
        self.reward_spec = Composite(
            agents=Composite(reward=Unbounded((b, q, 1), dtype=dt, device=dev),
                             shape=(b, q), device=dev),
            shape=(b,), device=dev)
        self.done_spec = Composite(done=bool_spec(b, 1), terminated=bool_spec(b, 1),
                                   truncated=bool_spec(b, 1), shape=(b,), device=dev)

    @property
    def agent_action_spec(self) -> Bounded:
        """Unbatched per-agent action spec, shape (2,) m/s² (for policies)."""
        a = self.cfg.accel_max
        return Bounded(-a, a, (2,), dtype=self._dtype, device=self.device)

    # read-only views of the world state (see ``state.py`` for layouts and units)
    pos = property(lambda self: self._s.pos, doc="[B, Q, 2] m")
    vel = property(lambda self: self._s.vel, doc="[B, Q, 2] m/s")
    history = property(lambda self: self._s.history, doc="[B, Q, D, 2] m/s², oldest first")
    force = property(lambda self: self._s.force, doc="[B, Q, 2] N (dynamics mode)")
    acc_meas = property(lambda self: self._s.acc_meas, doc="[B, Q, 2] m/s² (dynamics mode)")
    inspected = property(lambda self: self._s.inspected, doc="[B, S_L, S_W] bool")
    alive = property(lambda self: self._s.alive, doc="[B, Q] bool")
    fail_step = property(lambda self: self._s.fail_step, doc="[B, Q] int64, -1 = never")
    steps = property(lambda self: self._s.steps, doc="[B] int64")

    def _set_seed(self, seed: int | None):
        if seed is None:
            seed = int(torch.empty((), dtype=torch.int64).random_())
        self._rng.manual_seed(int(seed))
        return seed

    # ------------------------------------------------------------------ reset
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        b, q = self.n_worlds, self.n_agents
        if tensordict is not None and "_reset" in tensordict:
            mask = tensordict.get("_reset").reshape(b).to(self.device)
        else:
            mask = torch.ones(b, dtype=torch.bool, device=self.device)
        # random starts are drawn for the restarted worlds only
        rows = None if bool(mask.all()) else mask.nonzero().squeeze(-1)
        n = b if rows is None else rows.numel()
        pos = sample_starts(self.cfg, n, self._rng, self._dtype, self.device)
        fail = sample_failures(self.cfg, n, self._rng, self.device)
        if rows is not None:
            pos = self._s.pos.index_put((rows,), pos)
            fail = self._s.fail_step.index_put((rows,), fail)
        if tensordict is not None:
            p = tensordict.get(("agents", "position"), None)
            if p is not None:
                pos = self._check_given(p, (b, q, 2), ("agents", "position")).to(self._dtype)
            f = tensordict.get("failure_step", None)
            if f is not None:
                fail = self._check_given(f, (b, q), "failure_step").to(torch.int64)
        self._s.reset_worlds(mask, pos, fail, self._undone_init)
        # a partial reset writes out only the restarted worlds' observations (the others'
        # rows are 0: TorchRL's reset takes them from the input, see module docstring)
        return self._output(reward=None, rows=rows)

    def _reset_proc_data(self, tensordict, tensordict_reset):
        """TorchRL's post-reset step, with a cheaper merge of a partial reset.

        Hand-written: TorchRL merges with ``torch.where`` over every world and entry
        (~2 ms at B = 4096 here, on every collector step that ends an episode somewhere);
        copying in only the restarted worlds' rows gives the same data (tested), and like
        TorchRL's it replaces the input's entries instead of writing into them. Anything
        but a root "_reset" over entries the input already holds goes to TorchRL's path.
        """
        reset = None if tensordict is None else tensordict.get("_reset", None)
        if (reset is None or bool(reset.all())
                or not set(tensordict_reset.keys(True, True)) <= set(tensordict.keys(True, True))):
            return super()._reset_proc_data(tensordict, tensordict_reset)
        self._complete_done(self.full_done_spec, tensordict_reset)
        self._reset_check_done(tensordict, tensordict_reset)
        del tensordict["_reset"]
        rows = reset.reshape(-1).nonzero().squeeze(-1)
        for key, old in tensordict.items(True, True):  # entries are replaced, as TorchRL's
            new = tensordict_reset.get(key, None)  # entries reset does not write: 0 (pad)
            new = old.new_zeros(()).expand(rows.shape[0], *old.shape[1:]) if new is None \
                else new[rows]
            tensordict.set(key, old.index_put((rows,), new))
        return tensordict

    def _check_given(self, value: torch.Tensor, shape: tuple, key) -> torch.Tensor:
        value = torch.as_tensor(value, device=self.device)
        if tuple(value.shape) != tuple(shape):
            raise ValueError(f"reset input {key!r} must have shape {list(shape)}, "
                             f"got {list(value.shape)}")
        if value.is_floating_point() and not torch.isfinite(value).all():
            raise ValueError(f"reset input {key!r} contains NaN or inf")
        return value

    # ------------------------------------------------------------------- step
    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        c, s, b, q = self.cfg, self._s, self.n_worlds, self.n_agents
        action = tensordict.get(("agents", "action"))
        if tuple(action.shape) != (b, q, 2):
            raise ValueError(f"('agents', 'action') must have shape [B={b}, Q={q}, 2], "
                             f"got {list(action.shape)}")
        # one cheap reduction; the element-wise test only when the sum is not finite
        if not math.isfinite(action.sum().item()) and not torch.isfinite(action).all():
            raise ValueError("('agents', 'action') contains NaN or inf")
        cmd = action.to(self._dtype).clamp(-c.accel_max, c.accel_max)
        # delay line: apply the command of D steps ago, remember the new one
        if c.delay_steps > 0:
            applied = s.history[:, :, 0]
            s.history = torch.cat([s.history[:, :, 1:], cmd.unsqueeze(2)], dim=2)
        else:
            applied = cmd
        # failures scheduled for this step happen before the motion
        all_alive = True
        if s.failures:
            s.alive = s.alive & (s.fail_step != s.steps.unsqueeze(-1))
            all_alive = bool(s.alive.all())

        if c.dynamics == "kinematics":
            pos, vel = kinematics_step(s.pos, s.vel, applied, c.dt, c.vel_max)
        else:
            pos, vel, s.force, s.acc_meas = dynamics_step(
                s.pos, s.vel, s.force, applied, s.acc_meas, dt=c.dt, vel_max=c.vel_max,
                mass=c.mass, k_i=c.k_i, zero_overspeed=c.zero_overspeed_command)
        start_t, pos_t = s.pos_t, transposed(pos)
        if not all_alive:  # failed quads: parked at rest, their segment shrunk to the park
            dead = (~s.alive).to(self._dtype).unsqueeze(-1)  # [B, Q, 1]
            pos, vel = torch.lerp(pos, self.park, dead), vel * (1 - dead)
            s.force, s.acc_meas = s.force * (1 - dead), s.acc_meas * (1 - dead)
            pos_t = transposed(pos)
            start_t = torch.lerp(start_t, pos_t, transposed(dead.expand(b, q, 2)))
        s.pos, s.vel, s.pos_t = pos, vel, pos_t

        # coverage: touched by some working quad's segment; masked-out tiles are already 1
        s.tiles = inspect_tiles(s.tiles, start_t, pos_t, self.edges_x, self.edges_y)
        tiles_sum = s.tiles.sum(dim=1)
        new, s.tiles_sum = tiles_sum - s.tiles_sum, tiles_sum  # [B] newly inspected
        s.steps = s.steps + 1

        dead_t = None if all_alive else (~s.alive).t().to(self._dtype)
        off_t = None
        if c.offrunway_penalty:
            off_t = (~over_area(pos, self.edges_x, self.edges_y, self.mask)).t().to(self._dtype)
        reward = agent_reward_t(new, pos_t, dead_t, off_t, c.proximity_c1, c.proximity_c2,
                                c.offrunway_penalty)
        return self._output(reward=reward.t().unsqueeze(-1))

    # ----------------------------------------------------------------- output
    def _output(self, reward, rows: torch.Tensor | None = None) -> TensorDict:
        """The data written out; with ``rows`` (world indices), observations only there."""
        c, s, b = self.cfg, self._s, self.n_worlds
        terminated = (s.tiles_sum >= self._n_cells).unsqueeze(-1)
        truncated = (s.steps >= c.max_steps).unsqueeze(-1) & ~terminated
        hist = s.history if c.action_history else None
        shape = (c.tiles_long, c.tiles_wide)
        if rows is None:
            s.inspected = s.tiles.bool().view(b, *shape)
            obs = build_observation(s.pos, s.vel, hist, torch.mul(s.tiles, 2).sub_(1),
                                    self.p_scale, c.vel_max, c.accel_max, c.others_history)
        else:
            tiles = s.tiles[rows]  # [n, S_L·S_W] 0/1
            s.inspected = s.inspected.index_put((rows,), tiles.bool().view(-1, *shape))
            obs = s.pos.new_zeros(b, self.n_agents, self.obs_dim)
            obs[rows] = build_observation(s.pos[rows], s.vel[rows],
                                          None if hist is None else hist[rows],
                                          tiles.mul_(2).sub_(1), self.p_scale, c.vel_max,
                                          c.accel_max, c.others_history)
        # fresh tensors, never the state itself: consumers (TorchRL's partial-reset merge,
        # collectors) may write into the returned data
        agents = {"observation": obs, "position": s.pos.clone(), "velocity": s.vel.clone(),
                  "alive": s.alive.unsqueeze(-1).clone()}
        if reward is not None:
            agents["reward"] = reward.clone(memory_format=torch.contiguous_format)
        # shapes and device hold by construction (check_env_specs in the tests): skip
        # TensorDict's per-entry validation, as TorchRL's own brax wrapper does
        return TensorDict._new_unsafe(
            {"agents": TensorDict._new_unsafe(agents, batch_size=self._bq, device=self.device),
             "inspected": s.inspected, "failure_step": s.fail_step.clone(),
             "step_count": s.steps.unsqueeze(-1).clone(),
             "done": terminated | truncated, "terminated": terminated, "truncated": truncated},
            batch_size=self.batch_size, device=self.device)
