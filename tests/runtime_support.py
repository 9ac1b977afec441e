"""Shared set-up of the runtime tests: lockstep flights over 127.0.0.1 and their in-process
references (not a test module)."""

from __future__ import annotations

import functools
from pathlib import Path

import torch
from tensordict.nn import TensorDictModuleBase

from runway_rl.envs import RunwayInspectionEnv, preset
from runway_rl.envs.observation import build_observation
from runway_rl.evaluation.initial_conditions import initial_positions
from runway_rl.reporting.record import record_flight
from runway_rl.runtime.flight_log import FlightLog, read_flight
from runway_rl.runtime.lockstep import fly_world

SEED = 12345  # eval.seed: the evaluation worlds
POLICY = str(Path(__file__).resolve().parents[1] / "results" / "outdoor2q")
FAIL_AT = 20.0  # s: quad 0 fails
TIMEOUT = 1.0  # s: failure_timeout


def outdoor2q():
    return preset("outdoor", n_agents=2, dynamics="dynamics")


def start_of(cfg, world: int) -> torch.Tensor:
    """Start positions [Q, 2] m of evaluation world ``world`` (as the evaluate CLI's)."""
    return initial_positions(cfg, world + 1, SEED)[world]


def fly(guidance, cfg, start, tmp_path, *, transport="json", failures=(), faults=None,
        frame=None, name="flight", on_tick=None, max_ticks=None, stalls=(), **loop_kw):
    """Lockstep flight of ``guidance`` (runtime) and the dynamics env (SITL) over UDP on
    127.0.0.1; on_tick(k, loop, vehicles) runs after the states of tick k went out; after
    the ticks in ``stalls`` the vehicles neither step nor publish.
    Returns (summary, Flight read back from the log, vehicles, loop)."""
    log_path = tmp_path / f"{name}.jsonl"
    flog = FlightLog(log_path, {"env": cfg.to_dict(), "guidance": name})
    summary, loop, vehicles = fly_world(guidance, cfg, start, transport=transport,
                                        failures=failures, faults=faults, frame=frame,
                                        max_ticks=max_ticks, on_tick=on_tick, stalls=stalls,
                                        flight_log=flog, **loop_kw)
    return summary, read_flight(log_path), vehicles, loop


class SeenLate(TensorDictModuleBase):
    """``guidance`` fed the env's data with failures seen ``delay`` steps after a quad's
    last working step: until then the quad appears working, frozen at its last working
    position and velocity — what a ground station sees of a quad that fell silent. The
    observation is rebuilt with the env's function, the own last D commands kept here
    (the env clips them to ±accel_max, so do we)."""

    def __init__(self, guidance, cfg, delay: int):
        super().__init__()
        self.guidance, self.cfg, self.delay = guidance, cfg, delay
        self.in_keys, self.out_keys = guidance.in_keys, guidance.out_keys
        self.p_scale = RunwayInspectionEnv(cfg, batch_size=1).p_scale

    def forward(self, td):
        c = self.cfg
        step = int(td.get("step_count").reshape(()))
        alive = td.get(("agents", "alive"))[0, :, 0]
        pos, vel = td.get(("agents", "position"))[0], td.get(("agents", "velocity"))[0]
        if step == 0:
            self.last_pos, self.last_vel = pos.clone(), vel.clone()
            self.last_ok = torch.zeros(alive.shape, dtype=torch.long)
            self.history = torch.zeros(1, c.n_agents, c.delay_steps, 2)
        self.last_pos[alive], self.last_vel[alive] = pos[alive], vel[alive]
        self.last_ok[alive] = step
        shown = alive | (step - self.last_ok < self.delay)
        late = (shown & ~alive).view(-1, 1)
        p = torch.where(late, self.last_pos, pos).unsqueeze(0)
        v = torch.where(late, self.last_vel, vel).unsqueeze(0)
        tiles = td.get("inspected").reshape(1, -1).float() * 2 - 1
        obs = build_observation(p, v, self.history if c.action_history else None, tiles,
                                self.p_scale, c.vel_max, c.accel_max)
        view = td.clone()
        view.set(("agents", "alive"), shown.view(1, -1, 1))
        view.set(("agents", "position"), p)
        view.set(("agents", "velocity"), v)
        view.set(("agents", "observation"), obs)
        act = self.guidance(view).get(("agents", "action"))
        cmd = act.clamp(-c.accel_max, c.accel_max)
        if c.delay_steps:
            self.history = torch.cat([self.history[:, :, 1:], cmd.unsqueeze(2)], dim=2)
        td.set(("agents", "action"), act)
        return td


def reference(guidance, cfg, start, fail_at=None, seen_late: int | None = None):
    """In-process flight (``reporting.record.record_flight``, the evaluation's loop) of the
    same world; quad 0 fails at ``fail_at`` s; with ``seen_late`` the guidance sees the
    failure that many steps late (``SeenLate``)."""
    fail = None
    if fail_at is not None:
        fail = torch.full((1, cfg.n_agents), -1, dtype=torch.long)
        fail[0, 0] = round(fail_at / cfg.dt)
    g = guidance if seen_late is None else SeenLate(guidance, cfg, seen_late)
    return record_flight(cfg, g, start.unsqueeze(0), fail)


def inspect_times_equal(a, b) -> bool:
    """Whether two flights inspected every tile at the same time (NaN = never)."""
    return bool(torch.equal(a.inspect_time.nan_to_num(-1), b.inspect_time.nan_to_num(-1)))


@functools.lru_cache(maxsize=1)
def trained():
    """(actor, dynamics-mode task) of the committed 2Q policy."""
    from runway_rl.training.artifacts import load_policy

    actor, cfg = load_policy(POLICY)
    return actor.eval(), cfg.replace(dynamics="dynamics")


@functools.lru_cache(maxsize=1)
def learned_world(n: int = 16) -> int:
    """The first evaluation world the committed policy finishes in-process, without and
    with quad 0 failing at FAIL_AT s (seen at once, and seen TIMEOUT late), and still flies
    when the timeout declares quad 0 failed. Chosen here, not hard-coded: the policy is
    retrained from time to time (session 30's finishes some worlds before 21 s)."""
    actor, cfg = trained()
    starts = initial_positions(cfg, n, SEED)
    fail = torch.full((n, cfg.n_agents), -1, dtype=torch.long)
    fail[:, 0] = round(FAIL_AT / cfg.dt)
    free = record_flight(cfg, actor, starts).done_time  # [n] s, NaN = not finished
    ok = ~free.isnan() & (free > FAIL_AT + TIMEOUT + cfg.dt)
    ok &= ~record_flight(cfg, actor, starts, fail).done_time.isnan()
    delay = round(TIMEOUT / cfg.dt)
    for w in ok.nonzero().flatten().tolist():  # batch-1 flights are the runtime's
        if all(not bool(reference(actor, cfg, starts[w], fail_at=f, seen_late=d)
                        .done_time.isnan().any())
               for f, d in ((None, None), (FAIL_AT, None), (FAIL_AT, delay))):
            return w
    raise AssertionError(f"the committed policy finishes none of the first {n} worlds "
                         "with and without the failure")


class TickingClock:
    """perf_counter stand-in: each call is one second later (a budget of b s then runs out
    after the lookahead's copies' int(b)-th step, whatever the machine's speed)."""

    def __init__(self):
        self.t = 0.0

    def __call__(self):
        self.t += 1.0
        return self.t
