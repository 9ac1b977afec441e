"""Software in the loop: Q quads of the project's dynamics env flying as UDP vehicles.

``SimVehicles`` steps one ``RunwayInspectionEnv`` world (dynamics mode: point mass +
integral acceleration controller, with the task's command delay D) every dt and speaks for
each quad on its own socket, as system ``sysids[i]``: ``LOCAL_POSITION_NED`` after every
step (time_boot_ms = step·dt), ``HEARTBEAT`` every ``heartbeat_period`` s and at once when
its state changes. Positions go out in the vehicles' local NED through the same
``RunwayFrame`` the ground station uses. An acceleration setpoint replaces the quad's
command; a hold setpoint switches it to braking, a = clip(−v / hold_tau, ±a_max). With no
new setpoint (link loss) a quad keeps its last acceleration (the paper's link-loss
behaviour).

Faults to inject (``LinkFaults``): each packet lost with ``drop_rate``, either way or only
one (``drop_on``: the setpoints to the vehicles, or the states and heartbeats to the ground);
``outages`` (quad, start s, end s) during which nothing gets through; ``latency`` s of
one-way delay both ways. ``ScriptedFailure(quad, time s, mode)``: the quad fails in the env
at step round(time / dt) (parked, inspects nothing, as the evaluation's scripted failure)
and then goes "silent" (sends nothing), or reports "failsafe" (heartbeats with
MAV_STATE_EMERGENCY) or "landed" (MAV_STATE_STANDBY, disarmed) without states.

Driving: ``publish()`` once at the start; then per tick ``pump()`` (deliver due packets),
``step()`` (take the setpoints received, step the env), advance the clock, ``publish()``.
``run(duration)`` does this in real time on a ``RealClock``; ``lockstep.fly_lockstep``
interleaves it with a ground station on a ``ManualClock``. The env's own tile state is the
ground truth (``truth()``).
"""

from __future__ import annotations

import heapq
import logging
import random
from collections import Counter
from dataclasses import dataclass, field

import torch
from tensordict import TensorDict

from runway_rl.envs.config import RunwayConfig
from runway_rl.envs.runway_env import RunwayInspectionEnv
from runway_rl.runtime.frames import RunwayFrame
from runway_rl.runtime.transport import (
    MAV_MODE_FLAG_GUIDED_ENABLED,
    MAV_MODE_FLAG_SAFETY_ARMED,
    MAV_STATE_ACTIVE,
    MAV_STATE_EMERGENCY,
    MAV_STATE_STANDBY,
    Address,
    Heartbeat,
    Setpoint,
    VehicleState,
    make_vehicle_link,
)

log = logging.getLogger("runway_rl.sitl")
FAILURE_MODES = ("silent", "failsafe", "landed")
DROP_ON = ("both", "setpoints", "states")  # which way link.drop_rate loses packets
_ARMED = MAV_MODE_FLAG_SAFETY_ARMED | MAV_MODE_FLAG_GUIDED_ENABLED


@dataclass
class LinkFaults:
    """drop_rate: probability a packet is lost, on the way(s) ``drop_on`` (DROP_ON: both,
    setpoints to the vehicles, states and heartbeats to the ground); outages: (quad, start s,
    end s), both ways; latency: s one way; seed: of the loss draws."""

    drop_rate: float = 0.0
    drop_on: str = "both"
    outages: list = field(default_factory=list)
    latency: float = 0.0
    seed: int = 0

    def __post_init__(self):
        if not 0.0 <= float(self.drop_rate) <= 1.0:
            raise ValueError(f"link.drop_rate must lie in [0, 1] (got {self.drop_rate!r})")
        if self.drop_on not in DROP_ON:
            raise ValueError(f"link.drop_on must be one of {list(DROP_ON)} (got {self.drop_on!r})")
        if not float(self.latency) >= 0.0:
            raise ValueError(f"link.latency must be >= 0 s (got {self.latency!r})")
        out = []
        for o in self.outages:
            if len(o) != 3 or not float(o[1]) <= float(o[2]):
                raise ValueError(f"link.outages entries must be [quad, start_s, end_s] with "
                                 f"start <= end (got {list(o)!r})")
            out.append((int(o[0]), float(o[1]), float(o[2])))
        self.outages = out


@dataclass(frozen=True)
class ScriptedFailure:
    """Quad ``quad`` fails at ``time`` s and then behaves as ``mode`` (FAILURE_MODES)."""

    quad: int
    time: float
    mode: str = "silent"

    @classmethod
    def parse(cls, spec) -> ScriptedFailure:
        """From [quad, time_s] or [quad, time_s, mode]."""
        items = list(spec)
        if len(items) not in (2, 3):
            raise ValueError(f"failures entries must be [quad, time_s] or [quad, time_s, mode] "
                             f"(got {items!r})")
        mode = str(items[2]) if len(items) == 3 else "silent"
        if mode not in FAILURE_MODES:
            raise ValueError(f"failure mode must be one of {list(FAILURE_MODES)} (got {mode!r})")
        return cls(int(items[0]), float(items[1]), mode)


def phase_shift(to_step: float, dt: float) -> float:
    """How far (s) to move the next step, due ``to_step`` s after the last setpoint
    arrived, so that the setpoints arrive mid-step: later by dt/2 when it arrived just
    before the step (the step still takes it), earlier by dt/2 when it arrived just after the
    last one. Later in that case would leave the ground station's next tick without a new
    state, and the step would take that tick's setpoint in place of this one."""
    return dt / 2 if to_step < dt / 2 else -dt / 2


class SimVehicles:
    """The dynamics env as UDP vehicles (see module docstring).

    env_cfg: the task (flown in dynamics mode); ground: the ground station's (host, port);
    start: initial positions [Q, 2] m (runway frame, at rest); clock: ``now()`` in s.
    """

    def __init__(self, env_cfg: RunwayConfig, ground: Address, start: torch.Tensor, clock, *,
                 transport: str = "json", sysids=None, frame: RunwayFrame | None = None,
                 faults: LinkFaults | None = None, failures=(), heartbeat_period: float = 1.0,
                 hold_tau: float = 1.0, host: str = "127.0.0.1", seed: int = 0):
        q = env_cfg.n_agents
        self.cfg = cfg = env_cfg.replace(dynamics="dynamics", failure_prob=0.0)
        self.q, self.dt, self.clock = q, cfg.dt, clock
        self.sysids = list(range(1, q + 1)) if sysids is None else [int(s) for s in sysids]
        if len(self.sysids) != q:
            raise ValueError(f"vehicles must list {q} system ids (got {self.sysids})")
        self.frame = frame or RunwayFrame()
        self.faults = faults or LinkFaults()
        self.failures = {f.quad: f for f in (ScriptedFailure.parse(f) if not isinstance(
            f, ScriptedFailure) else f for f in failures)}
        for f in self.failures.values():
            if not 0 <= f.quad < q:
                raise ValueError(f"failure quad must be in [0, {q}) (got {f.quad})")
        for o in self.faults.outages:
            if not 0 <= o[0] < q:
                raise ValueError(f"link.outages quad must be in [0, {q}) (got {o[0]})")
        self.heartbeat_every = max(1, round(heartbeat_period / cfg.dt))
        self.hold_tau = float(hold_tau)
        start = torch.as_tensor(start, dtype=torch.float32).reshape(q, 2)
        fail = torch.full((1, q), -1, dtype=torch.int64)
        for f in self.failures.values():
            fail[0, f.quad] = round(f.time / cfg.dt)
        self.env = RunwayInspectionEnv(cfg, batch_size=1, seed=seed)
        given = TensorDict({"agents": TensorDict({"position": start.unsqueeze(0)},
                                                 batch_size=(1, q)),
                            "failure_step": fail}, batch_size=(1,))
        self.td = self.env.reset(given)
        self.links = [make_vehicle_link(transport, s, ground, host) for s in self.sysids]
        self.cmd = torch.zeros(q, 2)  # runway m/s², the last acceleration setpoint
        self.holding = [False] * q
        self.steps = 0
        self.solve_time: float | None = None
        self._rng = random.Random(self.faults.seed)
        self._out: list = []  # heap of (due s, seq, quad, kind, payload)
        self._in: list = []  # heap of (due s, seq, quad, Setpoint)
        self._seq = 0
        self._status = [MAV_STATE_ACTIVE] * q
        self.counts: Counter = Counter()
        self.last_arrival: float | None = None  # clock time of the last setpoint (s)
        self.phase_shifts = 0  # run(): times the steps moved away from the arrivals
        self.positions = [self.td.get(("agents", "position"))[0].clone()]  # [Q, 2] m per step
        self.actions: list[torch.Tensor] = []  # [Q, 2] m/s² commanded at each step

    # ------------------------------------------------------------- link model
    def _cut(self, quad: int, t: float, way: str) -> bool:
        """Whether a packet of ``quad`` at time t (s) going ``way`` ("setpoints" to the
        vehicle, "states" to the ground) is lost (drop draw or outage)."""
        if any(o[0] == quad and o[1] <= t < o[2] for o in self.faults.outages):
            return True
        f = self.faults
        return (f.drop_rate > 0 and f.drop_on in ("both", way)
                and self._rng.random() < f.drop_rate)

    def _queue_out(self, quad: int, kind: str, payload, now: float) -> None:
        if self._cut(quad, now, "states"):
            self.counts[f"{kind}_lost"] += 1
            return
        self._seq += 1
        heapq.heappush(self._out, (now + self.faults.latency, self._seq, quad, kind, payload))

    def pump(self, now: float | None = None) -> None:
        """Send the packets due by ``now`` and read the setpoints waiting on the sockets."""
        now = self.clock.now() if now is None else now
        while self._out and self._out[0][0] <= now + 1e-9:
            _, _, quad, kind, payload = heapq.heappop(self._out)
            link = self.links[quad]
            (link.send_state if kind == "state" else link.send_heartbeat)(payload)
            self.counts[f"{kind}_sent"] += 1
        for i, link in enumerate(self.links):
            for msg in link.receive():
                if not isinstance(msg, Setpoint):
                    self.counts["bad_received"] += 1
                    continue
                if self._cut(i, now, "setpoints"):
                    self.counts["setpoint_lost"] += 1
                    continue
                self._seq += 1
                self.last_arrival = now
                heapq.heappush(self._in, (now + self.faults.latency, self._seq, i, msg))

    # -------------------------------------------------------------- vehicles
    def _failed(self, i: int) -> bool:
        return not bool(self.td.get(("agents", "alive"))[0, i, 0])

    def publish(self) -> None:
        """Each quad's state (and heartbeat when due or changed), as of the current step."""
        now = self.clock.now()
        t_ms = round(self.steps * self.dt * 1000)
        pos = self.td.get(("agents", "position"))[0].tolist()
        vel = self.td.get(("agents", "velocity"))[0].tolist()
        fr = self.frame
        for i in range(self.q):
            failure = self.failures.get(i)
            status = MAV_STATE_ACTIVE
            if self._failed(i):
                if failure is None or failure.mode == "silent":
                    continue
                status = MAV_STATE_EMERGENCY if failure.mode == "failsafe" else MAV_STATE_STANDBY
            changed = status != self._status[i]
            self._status[i] = status
            if changed or self.steps % self.heartbeat_every == 0:
                mode = _ARMED if status != MAV_STATE_STANDBY else 0
                self._queue_out(i, "heartbeat", Heartbeat(self.sysids[i], status, mode), now)
            if status != MAV_STATE_ACTIVE:
                continue
            n, e = fr.runway_to_ned(*pos[i])
            vn, ve = fr.vector_to_ned(*vel[i])
            self._queue_out(i, "state", VehicleState(self.sysids[i], t_ms, (n, e, fr.down),
                                                     (vn, ve, 0.0)), now)
        self.pump(now)

    def take_setpoints(self, now: float | None = None) -> None:
        """Apply the setpoints that have arrived by ``now`` (latest wins)."""
        now = self.clock.now() if now is None else now
        self.pump(now)
        while self._in and self._in[0][0] <= now + 1e-9:
            _, _, i, sp = heapq.heappop(self._in)
            if self._failed(i):
                continue
            self.counts["hold_applied" if sp.hold else "setpoint_applied"] += 1
            if sp.hold:
                self.holding[i] = True
            else:
                self.holding[i] = False
                ax, ay = self.frame.vector_to_runway(sp.accel[0], sp.accel[1])
                self.cmd[i] = torch.tensor([ax, ay])

    def step(self) -> None:
        """Apply the setpoints that have arrived, then advance the env by dt."""
        self.take_setpoints()
        a = self.cfg.accel_max
        action = self.cmd.clone()
        if any(self.holding):
            vel = self.td.get(("agents", "velocity"))[0]
            brake = (-vel / self.hold_tau).clamp(-a, a)
            hold = torch.tensor(self.holding).view(-1, 1)
            action = torch.where(hold, brake, action)
        action = action.clamp(-a, a)
        self.actions.append(action)
        self.td.set(("agents", "action"), action.unsqueeze(0))
        with torch.no_grad():
            self.td = self.env.step(self.td).get("next")
        self.steps += 1
        self.positions.append(self.td.get(("agents", "position"))[0].clone())
        if self.solve_time is None and bool(self.td.get("terminated").all()):
            self.solve_time = self.steps * self.dt

    def truth(self) -> dict:
        """The env's view: steps, solve_time (s, None if unsolved), tiles_left, counts."""
        left = int((self.env.mask & ~self.td.get("inspected")[0]).sum())
        return {"steps": self.steps, "solve_time": self.solve_time, "tiles_left": left,
                "holding": list(self.holding), "counts": dict(self.counts)}

    @property
    def addresses(self) -> list[Address]:
        return [link.address for link in self.links]

    def run(self, duration: float, should_stop=None) -> dict:
        """Fly in real time on a ``RealClock`` for ``duration`` s, or until Ctrl-C or
        ``should_stop()`` returns True. Returns ``truth()``.

        Phase: a real vehicle takes a setpoint whenever it arrives; these step every dt.
        When the setpoints keep arriving within dt/4 of a step (3 ticks running), whether
        one makes that step or the next is left to scheduling jitter, so the steps move by
        dt/2 (``phase_shift``; ``phase_shifts`` counts it): the setpoints then arrive
        mid-step, as the in-process evaluation has it.
        """
        clock, dt = self.clock, self.dt
        poll, guard = dt / 20, dt / 4
        self.publish()
        t_next = clock.now() + dt
        near, seen = 0, None
        while clock.now() < duration and not (should_stop is not None and should_stop()):
            now = clock.now()
            if now >= t_next - 1e-9:
                self.step()
                t_next += dt
                self.publish()
                continue
            due = [t_next, now + poll] + ([self._out[0][0]] if self._out else [])
            clock.sleep_until(min(due))
            self.pump()
            if self.last_arrival is not None and self.last_arrival != seen:
                seen = self.last_arrival
                to_step = t_next - seen  # s until the next step
                near = near + 1 if min(to_step, dt - to_step) < guard else 0
                if near >= 3:
                    shift = phase_shift(to_step, dt)
                    t_next += shift
                    near = 0
                    self.phase_shifts += 1
                    log.info("setpoints arrive at the steps: steps moved %s by dt/2",
                             "later" if shift > 0 else "earlier")
        return self.truth()

    def close(self) -> None:
        for link in self.links:
            link.close()


__all__ = ["DROP_ON", "FAILURE_MODES", "LinkFaults", "ScriptedFailure", "SimVehicles", "phase_shift"]
