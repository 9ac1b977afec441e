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
automatic partial resets pass only ``"_reset"`` and get random starts.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from runway_rl.envs.config import RunwayConfig
from runway_rl.envs.coverage import over_area, segment_hits
from runway_rl.envs.dynamics import dynamics_step, kinematics_step
from runway_rl.envs.geometry import tile_edges
from runway_rl.envs.observation import build_observation, cyclic_others, observation_size
from runway_rl.envs.reward import agent_reward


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
        half = torch.tensor([cfg.length / 2, cfg.width / 2], dtype=dtype, device=dev)
        self.init_half_extent = 2 * cfg.init_extent * half  # ±init_extent·(L, W)
        self.park = -(half + cfg.park_offset)  # m, where failed quads are parked
        # positions are scaled by the larger of the start box and the park point
        self.p_scale = torch.maximum(self.init_half_extent, self.park.abs())
        self.obs_dim = observation_size(q, cfg.delay_steps, cfg.action_history,
                                        cfg.tiles_long * cfg.tiles_wide)
        self._make_specs(b, q)
        self._alloc_state(b, q)
        self._rng = torch.Generator(device=dev)
        self._set_seed(seed)

    # ------------------------------------------------------------------ specs
    def _make_specs(self, b: int, q: int) -> None:
        c, dev, dt = self.cfg, self.device, self._dtype
        bool_spec = lambda *s: Categorical(2, shape=torch.Size(s), dtype=torch.bool, device=dev)  # noqa: E731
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

    def _alloc_state(self, b: int, q: int) -> None:
        z = lambda *s: torch.zeros(s, dtype=self._dtype, device=self.device)  # noqa: E731
        d = self.cfg.delay_steps
        self.pos, self.vel = z(b, q, 2), z(b, q, 2)
        self.history = z(b, q, d, 2)  # last D commands, oldest first, m/s²
        self.force, self.acc_meas = z(b, q, 2), z(b, q, 2)
        self.inspected = torch.zeros(b, self.cfg.tiles_long, self.cfg.tiles_wide,
                                     dtype=torch.bool, device=self.device)
        self.alive = torch.ones(b, q, dtype=torch.bool, device=self.device)
        self.fail_step = torch.full((b, q), -1, dtype=torch.int64, device=self.device)
        self.steps = torch.zeros(b, dtype=torch.int64, device=self.device)

    def _set_seed(self, seed: int | None):
        if seed is None:
            seed = int(torch.empty((), dtype=torch.int64).random_())
        self._rng.manual_seed(int(seed))
        return seed

    # ------------------------------------------------------------------ reset
    def _sample_failures(self, n: int) -> torch.Tensor:
        """Failure steps [n, Q] int64: with prob failure_prob one random quad (Q > 1)
        fails at a step uniform in [0, failure_window / dt)."""
        c, q = self.cfg, self.n_agents
        out = torch.full((n, q), -1, dtype=torch.int64, device=self.device)
        window = max(1, int(round(c.failure_window / c.dt)))
        if q < 2 or c.failure_prob <= 0:
            return out
        u = torch.rand(n, generator=self._rng, device=self.device)
        who = torch.randint(0, q, (n,), generator=self._rng, device=self.device)
        when = torch.randint(0, window, (n,), generator=self._rng, device=self.device)
        fails = u < c.failure_prob
        out[torch.arange(n, device=self.device), who] = torch.where(fails, when, -1)
        return out

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        b, q = self.n_worlds, self.n_agents
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict.get("_reset").reshape(b).to(self.device)
        else:
            mask = torch.ones(b, dtype=torch.bool, device=self.device)
        given = tensordict if tensordict is not None else None
        pos = (torch.rand(b, q, 2, generator=self._rng, device=self.device, dtype=self._dtype)
               * 2 - 1) * self.init_half_extent
        fail = self._sample_failures(b)
        if given is not None:
            p = given.get(("agents", "position"), None)
            if p is not None:
                pos = self._check_given(p, (b, q, 2), ("agents", "position")).to(self._dtype)
            f = given.get("failure_step", None)
            if f is not None:
                fail = self._check_given(f, (b, q), "failure_step").to(torch.int64)
        m2, m3 = mask.view(b, 1), mask.view(b, 1, 1)
        self.pos = torch.where(m3, pos, self.pos)
        self.vel = torch.where(m3, 0.0, self.vel)
        self.force = torch.where(m3, 0.0, self.force)
        self.acc_meas = torch.where(m3, 0.0, self.acc_meas)
        self.history = torch.where(mask.view(b, 1, 1, 1), 0.0, self.history)
        self.inspected = torch.where(m3, ~self.mask, self.inspected)
        self.alive = torch.where(m2, True, self.alive)
        self.fail_step = torch.where(m2, fail, self.fail_step)
        self.steps = torch.where(mask, 0, self.steps)
        done = self._all_inspected().unsqueeze(-1)
        return self._output(done, torch.zeros_like(done), reward=None)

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
        c, b, q = self.cfg, self.n_worlds, self.n_agents
        action = tensordict.get(("agents", "action"))
        if tuple(action.shape) != (b, q, 2):
            raise ValueError(f"('agents', 'action') must have shape [B={b}, Q={q}, 2], "
                             f"got {list(action.shape)}")
        if not torch.isfinite(action).all():
            raise ValueError("('agents', 'action') contains NaN or inf")
        cmd = action.to(self._dtype).clamp(-c.accel_max, c.accel_max)
        # delay line: apply the command of D steps ago, remember the new one
        if c.delay_steps > 0:
            applied = self.history[:, :, 0]
            self.history = torch.cat([self.history[:, :, 1:], cmd.unsqueeze(2)], dim=2)
        else:
            applied = cmd
        # failures scheduled for this step happen before the motion
        failing = self.alive & (self.fail_step == self.steps.unsqueeze(-1))
        self.alive = self.alive & ~failing
        alive3 = self.alive.unsqueeze(-1)

        prev = self.pos
        if c.dynamics == "kinematics":
            pos, vel = kinematics_step(prev, self.vel, applied, c.dt, c.vel_max)
        else:
            pos, vel, self.force, self.acc_meas = dynamics_step(
                prev, self.vel, self.force, applied, self.acc_meas, dt=c.dt,
                vel_max=c.vel_max, mass=c.mass, k_i=c.k_i,
                zero_overspeed=c.zero_overspeed_command)
        self.pos = torch.where(alive3, pos, self.park)
        self.vel = torch.where(alive3, vel, 0.0)
        self.force = torch.where(alive3, self.force, 0.0)
        self.acc_meas = torch.where(alive3, self.acc_meas, 0.0)

        hits = segment_hits(prev, self.pos, self.edges_x, self.edges_y)  # [B, Q, S_L, S_W]
        hits = (hits & self.alive.view(b, q, 1, 1)).any(dim=1) & self.mask
        new = hits & ~self.inspected
        self.inspected = self.inspected | hits
        self.steps = self.steps + 1

        off = ~over_area(self.pos, self.edges_x, self.edges_y, self.mask)
        reward = agent_reward(new.sum(dim=(-1, -2)).to(self._dtype), self.pos, self.alive,
                              off, c.proximity_c1, c.proximity_c2, c.offrunway_penalty)
        terminated = self._all_inspected().unsqueeze(-1)
        truncated = (self.steps >= c.max_steps).unsqueeze(-1) & ~terminated
        return self._output(terminated, truncated, reward)

    # ----------------------------------------------------------------- output
    def _all_inspected(self) -> torch.Tensor:
        return self.inspected.flatten(1).all(dim=-1)

    def _output(self, terminated, truncated, reward) -> TensorDict:
        c, b, q = self.cfg, self.n_worlds, self.n_agents
        hist = self.history if c.action_history else None
        obs = build_observation(self.pos, self.vel, hist, self.inspected, self.others,
                                self.p_scale, c.vel_max, c.accel_max)
        agents = {"observation": obs, "position": self.pos, "velocity": self.vel,
                  "alive": self.alive.unsqueeze(-1)}
        if reward is not None:
            agents["reward"] = reward
        return TensorDict(
            {"agents": TensorDict(agents, batch_size=(b, q), device=self.device),
             "inspected": self.inspected, "failure_step": self.fail_step,
             "step_count": self.steps.unsqueeze(-1),
             "done": terminated | truncated, "terminated": terminated, "truncated": truncated},
            batch_size=(b,), device=self.device)
