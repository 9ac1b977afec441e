"""The ground station's decision loop: one tick every dt on a monotonic clock.

A tick (``GuidanceLoop.tick``): drain the link (every packet checked by ``FleetState``),
detect failures, mark the tiles swept since the last tick (``TileMap``), build the env's
observation TensorDict (``ObservationBuilder``), run the guidance, clip its commands to
±accel_max (NaN/inf become 0, counted), and send each working quad its acceleration setpoint
(NED); quads that came back but do not rejoin get a hold. Then the own last D commands per
quad shift (the action history of the observation). A working quad with no new state since
the last decision (a late or lost state, a vehicle that stalled) is decided on the state it
predicts (``no_new_state="predict"``, default, below), or sent its last command again with its
history not shifted (``no_new_state="keep"``): deciding again on the same
state would shift a command into the history that the vehicle may never fly, and a vehicle that
takes the latest setpoint at its step loses the one before. When its next state comes, the
vehicle's clock (``time_boot_ms``) says how many steps it flew meanwhile; each step the
history has not counted gets the kept command. ``no_new_state="predict"`` assumes the
vehicle flew its step (a state lost or late on the way: what a real vehicle's clock does) and
decides on the state it predicts: the last state flown one step further, with the command the
vehicle's delay line applied, in the env's point-mass model (``guidance.base.model_step``, as
the baselines predict; the controller
state from the last two velocities), and the history shifts as on any tick. The tiles under a
predicted path count in the observation only; the map marks them when a state confirms the
path (a quad that fell silent inspects nothing it was not seen to), so a mission whose last
state was lost ends a tick later. At most ``predict_max`` (2) missing states in a row are
predicted; after that the quad keeps its last command (a silent quad is not flown on until
``failure_timeout``). A vehicle that in fact stalled is then a command behind (its next state
says so: counted as ``predicted_ahead``); ``keep`` is right there. In lockstep over 32 indoor
worlds with 5 % of the states lost, predict cost the trained policy 0.01 s on average and keep
0.49 s; a stall costs predict as much as deciding again (RESULTS, issue 15, "Session 22").
``no_new_state="decide"`` decides on the repeated state as on any other. The mission starts at
the first tick
that has heard every quad (or ``start_timeout`` s after the first quad was heard; the
missing quads start failed); "step_count" counts dt slots since then, so the classical
guidances reset at the first tick. It ends when every tile is inspected ("inspected"), at
max_steps ("max_steps"), when no quad works ("all_failed"), or when interrupted; every quad
then gets a hold (``hold_repeats`` times: UDP is lossy), also on an exception or Ctrl-C.
``setpoint_copies`` (default 2) sends every setpoint of a tick that many times back to back: a
vehicle that takes the latest setpoint at its step flies the same command whichever copy
arrives, and one that loses the setpoint flies the last one again. With 5 % of the setpoints
lost that cost the trained indoor policy 3.4 s per flight on average (lockstep, 32 worlds); with
two copies nothing (RESULTS, issue 15, "Session 22"). 1 on a link short of bandwidth.

``run()`` paces the ticks at 1/dt on the clock (accelerated by its ``time_scale``); a tick
that overruns skips the slots it missed (the vehicles keep their last command meanwhile, and
the history says so). It wakes ``prewarm_ms`` before each tick and, until the tick, receives
and checks the packets that arrive, at their arrival time (the tick then drains only what came
last; it counts them among its received ones), and keeps re-running the link's receive and
send code (nothing read or sent), the tile test on a scratch
map, the observation and a trained policy on their last
inputs (pure functions: the baselines are not re-run), so that the decision meets warm
caches: after a sleep the same work is 3-6x slower, and one warm-up followed by an idle
busy-wait recovers only part of it (RESULTS, issue 15). Where one more of those passes would
end past the tick, a trained policy alone fills the rest of the window, call by call, so the
tick starts within one policy call of the last warm work (p99 0.74-0.94 ms against 0.90-1.11 ms
with an idle spin there, two quads, ONNX; RESULTS, "Session 28"). With ``gc_between_ticks`` (default)
``run()`` freezes the objects that exist when it starts (``gc.freeze``) and turns Python's
automatic cyclic garbage collection off: it collects the young generations right after
each tick and everything every 100 ticks, outside the tick, so a collection never lands
inside a decision; on the way out the collector is as it was. Tick
latency (receive -> observation -> policy -> send, every copy and the tick's bookkeeping;
wall seconds from ``time.perf_counter``), decision latency (from the same start until every
working quad has been sent its command once: the send loop sends one copy to each quad
before any second copy) and tick jitter (wall s late) go to the flight log (with the tick's
CPU time, ``time.thread_time``) and ``latencies`` / ``decisions`` / ``jitters``. A guidance with
``tick_record()`` / ``summary_record()`` adds their fields to a decision's record / the
summary (the lookahead: ``lookahead_cut``, a decision out of its budget).
"""

from __future__ import annotations

import gc
import logging
import math
import time

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from runway_rl.envs.config import RunwayConfig
from runway_rl.guidance.base import Guidance, model_step
from runway_rl.runtime.fleet_state import FAILED, FleetState
from runway_rl.runtime.flight_log import FlightLog
from runway_rl.runtime.observation import ObservationBuilder
from runway_rl.runtime.observation_policy import observation_policy
from runway_rl.runtime.tiles import TileMap
from runway_rl.runtime.transport import TYPE_MASK_ACCEL, TYPE_MASK_HOLD, GroundLink, Setpoint

log = logging.getLogger("runway_rl.runtime")
ACTION = ("agents", "action")
NO_NEW_STATE = ("keep", "decide", "predict")  # a working quad with no new state at a tick
_EPS = 1e-6  # s: slack on clock comparisons (sums of dt in float)


class GuidanceLoop:
    """Ground station for ``guidance`` on the task ``env_cfg`` (see module docstring).

    link: the ground link; fleet: the quads' tracks (its frame maps NED <-> runway);
    clock: ``RealClock`` or ``ManualClock``; flight_log: optional ``FlightLog``;
    addresses: optional fixed (host, port) per quad for commands (default: where its
    packets come from); max_steps: default env_cfg.max_steps.
    """

    def __init__(self, guidance, env_cfg: RunwayConfig, link: GroundLink, fleet: FleetState,
                 clock, flight_log: FlightLog | None = None, *, start_timeout: float = 30.0,
                 max_steps: int | None = None, hold_repeats: int = 3, addresses=None,
                 prewarm_ms: float = 10.0, gc_between_ticks: bool = True,
                 no_new_state: str = "predict", setpoint_copies: int = 2, predict_max: int = 2):
        if len(fleet.quads) != env_cfg.n_agents:
            raise ValueError(f"the fleet has {len(fleet.quads)} quads but the task has "
                             f"n_agents={env_cfg.n_agents}")
        if addresses is not None and len(addresses) != env_cfg.n_agents:
            raise ValueError(f"vehicle_addresses must list one host:port per quad "
                             f"({env_cfg.n_agents}), got {len(addresses)}")
        self.guidance, self.cfg, self.link, self.fleet = guidance, env_cfg, link, fleet
        self.clock, self.flight_log = clock, flight_log
        self.dt = env_cfg.dt
        self.start_timeout = float(start_timeout)
        self.max_steps = int(max_steps if max_steps is not None else env_cfg.max_steps)
        self.hold_repeats = int(hold_repeats)
        if isinstance(setpoint_copies, bool) or int(setpoint_copies) != setpoint_copies \
                or setpoint_copies < 1:
            raise ValueError(f"setpoint_copies must be an integer >= 1 (got {setpoint_copies!r})")
        self.setpoint_copies = int(setpoint_copies)
        if not (math.isfinite(prewarm_ms) and 0 <= prewarm_ms < 1e3 * env_cfg.dt):
            raise ValueError(f"prewarm_ms must lie in [0, dt) (got {prewarm_ms!r})")
        self.prewarm = prewarm_ms / 1e3
        self.gc_between_ticks = bool(gc_between_ticks)
        if no_new_state not in NO_NEW_STATE:
            raise ValueError(f"no_new_state must be one of {list(NO_NEW_STATE)} "
                             f"(got {no_new_state!r})")
        self.keep_on_no_state = no_new_state == "keep"
        self.predict_on_no_state = no_new_state == "predict"
        # a pure policy (a trained actor) may be run again on the last input; the
        # baselines keep state between calls and are not
        self._pure = not isinstance(guidance, Guidance)
        self._model_cfg = env_cfg.replace(dynamics="dynamics")  # what vehicles fly, any task
        self._last_input = None
        self._act_cost = 0.0  # s: the prewarm's last policy-only call (0: none yet)
        self._last_state = None  # (pos, vel, alive) of the last tick, for the warm-up
        # a trained policy reads the observation alone: its tensor function, no TensorDict
        self._act = observation_policy(guidance)
        # a guidance's own flight-log and summary fields (the lookahead's budget cuts)
        self._tick_record = getattr(guidance, "tick_record", None)
        self._summary_record = getattr(guidance, "summary_record", None)
        self._flew_again = None if self._pure else guidance.flew_again
        self.addresses = addresses
        self._warm_link = getattr(link, "warm", None)  # optional in a GroundLink
        self._polled = 0  # packets received (polls, the tick's own) since the last tick
        self._bad_mark = dict(fleet.bad)  # bad-packet counts after the last tick's receive
        self.obs = ObservationBuilder(env_cfg)
        self.tiles = TileMap(self.obs.env)
        q, d = env_cfg.n_agents, env_cfg.delay_steps
        # own last D commands, oldest first, m/s²: Q rows of 2·D floats, and as [Q, D, 2]
        self._hist = [[0.0] * (2 * d) for _ in range(q)]
        self.history = torch.zeros(q, d, 2)
        self.last_cmd = [[0.0, 0.0] for _ in range(q)]  # [Q][2] m/s²
        # per quad: vehicle time (ms) of the state its last decision read (None: none yet),
        # and the commands shifted into its history since then
        self._read_ms: list[int | None] = [None] * q
        self._shifted = [0] * q
        self.kept = 0  # quad-ticks that kept the last command for want of a new state
        self.predicted = 0  # quad-ticks decided on a predicted state (no_new_state="predict")
        self.predicted_ahead = 0  # states that came after fewer steps than were predicted
        # per quad, for the prediction: the command its delay line applies in the step after
        # the last decision (m/s²), and the state decided on last (pos m, vel m/s, and the
        # controller's acceleration m/s² over the step before; None: not working)
        self._applied = [[0.0, 0.0] for _ in range(q)]
        self._flown: list = [None] * q
        self._missed = [0] * q  # missing states in a row
        # predicted segments [(p0, p1) m] not yet confirmed by a state: their tiles count
        # in the observation only (a quad that fell silent must not inspect anything)
        self._pending: list[list] = [[] for _ in range(q)]
        if not (isinstance(predict_max, int) and predict_max >= 1):
            raise ValueError(f"predict_max must be an integer >= 1 (got {predict_max!r})")
        self.predict_max = predict_max
        self._a32 = float(torch.tensor(env_cfg.accel_max, dtype=torch.float32))  # the bound
        self.prev_pos = torch.zeros(q, 2)
        self.prev_alive = [False] * q
        self.failure_step = [-1] * q  # step at which each quad was declared failed
        self._deterministic = set_exploration_type(ExplorationType.DETERMINISTIC)
        self.phase = "waiting"
        self.step = -1  # dt slots since the mission started
        self.t_wait = None  # clock time the first quad was heard (s)
        self.t_start = None  # scheduled clock time of slot 0 (s)
        self.end_reason: str | None = None
        self.solve_time: float | None = None
        self.latencies: list[float] = []  # s per decision tick
        self.decisions: list[float] = []  # s per decision tick, until every quad has one copy
        self.jitters: list[float] = []  # s late per tick (run() only)
        self.overruns = 0  # slots skipped
        self.bad_commands = 0
        self._closed = False
        self._warm_up()

    def _poll(self, now: float | None = None) -> None:
        """Receive and check what has arrived, at clock time ``now`` (default: when it is
        read; ``FleetState.ingest``); the next tick's record counts it (``_polled``)."""
        received = self.link.receive()
        if received:
            now, fleet = self.clock.now() if now is None else now, self.fleet
            for msg, addr in received:
                fleet.ingest(msg, addr, now)
            self._polled += len(received)

    def _warm(self) -> None:
        """Before a tick: what has arrived is received (``_poll``), then the link's receive
        and send code runs again without effect (``warm``, if it has one), the tile
        test on a scratch copy, the observation of the last state and a pure policy on its
        last input (no state changes), so that the tick finds the code and weights in the
        caches (after a sleep, other processes have evicted
        them: 3-6x slower on a shared VM)."""
        self._poll()
        if self._warm_link is not None:
            self._warm_link()
        with torch.inference_mode():
            self.tiles.warm(self.prev_pos)
            if self._last_state is not None:
                self.obs.observation(*self._last_state, self.history, self.tiles.tiles,
                                     self.tiles.signed)
            if self._pure and self._last_input is not None:
                if self._act is not None:
                    self._act(self._last_input)
                    return
                with self._deterministic:
                    self.guidance(self._last_input)

    def _warm_until(self, t: float) -> tuple[int, int]:
        """``_warm`` again and again until one more would end past clock time t (s), then a
        trained policy alone on its last input until one more call would: the tick then
        starts within one policy call of the last warm work, not after up to a whole
        ``_warm`` of idle spinning, after which the tick's policy part cost 0.17-0.20 ms
        against 0.13-0.14 ms now (two quads, ONNX; RESULTS, issue 15, "Session 28"). Returns
        (warms, policy-only calls). Once only on a clock that does not move meanwhile
        (``ManualClock``)."""
        clock = self.clock
        t0 = clock.now()
        self._warm()
        n, cost = 1, clock.now() - t0
        while cost > 0 and clock.now() + cost < t:
            self._warm()
            n += 1
        m = 0
        if cost > 0 and self._pure and self._act is not None and self._last_input is not None:
            act, inp, c1 = self._act, self._last_input, self._act_cost
            with torch.inference_mode():
                while clock.now() + c1 < t:
                    t1 = clock.now()
                    act(inp)
                    c1 = self._act_cost = clock.now() - t1
                    m += 1
        return n, m

    def _warm_up(self) -> None:
        """One decision on a dummy world (first calls are slow), then the guidance's state
        is cleared: the first mission tick must not overrun."""
        q = self.cfg.n_agents
        with torch.inference_mode(), self._deterministic:
            td = self.obs.build(torch.zeros(q, 2), torch.zeros(q, 2),
                                torch.ones(q, dtype=torch.bool), self.history, self.tiles.tiles,
                                0, self.failure_step)
            self.guidance(td)
            if self._act is not None:
                t0 = self.clock.now()
                self._act(td.get(("agents", "observation")))
                self._act_cost = self.clock.now() - t0  # a first guess for the prewarm
        if hasattr(self.guidance, "reset"):
            self.guidance.reset()

    # ------------------------------------------------------------------ ticks
    @property
    def finished(self) -> bool:
        return self.end_reason is not None

    def tick(self, scheduled: float | None = None, jitter: float = 0.0) -> dict | None:
        """One decision at clock time ``scheduled`` (default: now). Returns the tick's
        record (None while waiting for the quads, or once finished)."""
        if self.finished:
            return None
        t0, c0 = time.perf_counter(), time.thread_time()
        now = self.clock.now()
        sched = now if scheduled is None else scheduled
        fleet = self.fleet
        self._poll(now)  # what came after the prewarm's last poll
        # packets since the last tick's receive (the prewarm's polls too); none after this
        n_rx, self._polled = self._polled, 0
        bad0, self._bad_mark = self._bad_mark, dict(fleet.bad)
        fleet.update(now)
        if self.phase == "waiting":
            if self.t_wait is None:
                if all(qd.status == "waiting" for qd in fleet.quads):
                    return None  # nobody yet: keep listening
                self.t_wait = now
            if not (fleet.all_heard() or now - self.t_wait >= self.start_timeout - _EPS):
                return None
            self._start(now, sched)
        t_rx = time.perf_counter()
        slot = round((sched - self.t_start) / self.dt)
        alive_l = fleet.alive
        cmd = sent = t_decided = None
        with torch.inference_mode():
            for _ in range(max(0, slot - self.step - 1)):  # skipped slots: last command kept
                self._push_history(self.last_cmd)
            self.step = slot
            for qd in fleet.quads:
                if qd.rejoined:  # a fresh start for its command history
                    self._hist[qd.index] = [0.0] * len(self._hist[qd.index])
                    self.history = self._history_tensor()
                    self.failure_step[qd.index] = -1
                    self._read_ms[qd.index] = None
            stale = (self._no_new_state(alive_l)
                     if self.keep_on_no_state or self.predict_on_no_state else None)
            keep, predicted = (stale if self.keep_on_no_state else None), []
            if self.predict_on_no_state:  # up to predict_max missing states in a row
                self._missed = [m + 1 if i in stale else 0 for i, m in enumerate(self._missed)]
                predicted = [i for i in stale if self._missed[i] <= self.predict_max]
                keep = [i for i in stale if i not in predicted]
            if keep and not self._pure and len(keep) < sum(alive_l):
                # a baseline mirrors the commands it decided: it decides for every quad,
                # or (no working quad has a new state) is not asked at all
                keep = []
            for i, (was, ok) in enumerate(zip(self.prev_alive, alive_l, strict=True)):
                if not ok and (was or self.step == 0):
                    self.failure_step[i] = self.step
            if self.predict_on_no_state:
                kin = torch.tensor(self._states(alive_l, stale, predicted), dtype=torch.float32)
            else:
                kin = torch.tensor([qd.pos + qd.vel for qd in fleet.quads], dtype=torch.float32)
            pos, vel = kin[:, :2], kin[:, 2:]
            new_tiles = []
            tiles, signed, all_done = self.tiles.tiles, self.tiles.signed, self.tiles.done
            if self.step > 0:
                working = [a and b for a, b in zip(alive_l, self.prev_alive, strict=True)]
                if self.predict_on_no_state:
                    new_tiles = self._confirm(working, stale, predicted, pos)
                    if any(self._pending):
                        tiles, signed, all_done = self._with_pending()
                else:
                    new_tiles = self.tiles.mark(self.prev_pos, pos, working)
            if self._act is not None:  # a trained policy: the observation alone
                inp, pos_o, vel_o = self.obs.observation(pos, vel, alive_l, self.history,
                                                         tiles, signed)
            else:  # the guidance's TensorDict, as the env writes it
                inp = self.obs.build(pos, vel, torch.tensor(alive_l), self.history, tiles,
                                     self.step, self.failure_step, all_done)
                pos_o, vel_o = inp.get(("agents", "position")), inp.get(("agents", "velocity"))
            self._last_state = (pos, vel, alive_l)
            t_obs = time.perf_counter()
            if self.tiles.done:
                self.solve_time = self.step * self.dt
                self.end_reason = "inspected"
            elif self.step >= self.max_steps:
                self.end_reason = "max_steps"
            elif not any(alive_l):
                self.end_reason = "all_failed"
            t_pol = t_obs
            if not self.finished:
                if self._pure:
                    self._last_input = inp
                if keep and len(keep) == sum(alive_l):  # nothing new: the last commands
                    cmd = [list(c) for c in self.last_cmd]
                else:
                    if self._act is not None:
                        out = self._act(inp)
                    else:
                        with self._deterministic:
                            out = self.guidance(inp).get(ACTION)
                    cmd = self._clip(out)
                    for i in keep or ():
                        cmd[i] = self.last_cmd[i]
                t_pol = time.perf_counter()
                sent, t_decided = self._send(cmd, alive_l, now)
                self.kept += len(keep or ())
                self.predicted += len(predicted)
                self._push_history(cmd, keep)
                if stale is not None:
                    for i, qd in enumerate(fleet.quads):
                        if i not in stale:  # decided on a new state
                            self._read_ms[i], self._shifted[i] = qd.time_ms, 1
            self.prev_pos = pos if all(alive_l) else torch.where(
                torch.tensor(alive_l).view(-1, 1), pos, self.obs.park)
        self.prev_alive = alive_l
        t_end = time.perf_counter()
        latency, cpu = t_end - t0, time.thread_time() - c0
        decision = None if t_decided is None else t_decided - t0
        if cmd is not None:
            self.latencies.append(latency)
            self.decisions.append(decision)
        rec = self._record(pos_o, vel_o, cmd, sent, new_tiles, n_rx, bad0, latency, decision,
                           jitter, (t_rx - t0, t_obs - t_rx, t_pol - t_obs, t_end - t_pol), cpu)
        rec["kept"] = list(keep) if keep and cmd is not None else []
        if self.predict_on_no_state:
            rec["predicted"] = list(predicted) if cmd is not None else []
        if cmd is not None and self._tick_record is not None:
            rec.update(self._tick_record())
        if self.flight_log is not None:
            self.flight_log.tick(rec)
        if self.finished:
            self.finish()
        return rec

    def _start(self, now: float, sched: float) -> None:
        self.fleet.start(now)
        self.phase, self.t_start = "flying", sched
        missing = [qd.index for qd in self.fleet.quads if qd.fail_reason == "never_heard"]
        log.info("mission starts at %.2f s%s", now,
                 f" without quads {missing} (never heard)" if missing else "")

    def _clip(self, out: torch.Tensor) -> list[list[float]]:
        """The guidance's commands [..., Q, 2] as [Q][2] float32 values within ±accel_max
        (as float32 ``clamp`` gives them); NaN / inf become 0 (counted per quad, logged).
        In Python floats: a handful of numbers, where each tensor operation costs more."""
        if out.dtype != torch.float32:
            out = out.to(torch.float32)
        cmd = out.reshape(self.cfg.n_agents, 2).tolist()  # a wrong shape is an error
        a = self._a32
        if not all(math.isfinite(x) and math.isfinite(y) for x, y in cmd):
            self.bad_commands += sum(not (math.isfinite(x) and math.isfinite(y)) for x, y in cmd)
            log.error("guidance returned non-finite commands %s: sending 0 instead", cmd)
            cmd = [[v if math.isfinite(v) else 0.0 for v in c] for c in cmd]
        return [[min(a, max(-a, x)), min(a, max(-a, y))] for x, y in cmd]

    def _no_new_state(self, alive: list) -> list[int]:
        """The working quads with no new state since the last decision on a new one. For
        the others, the steps their vehicle flew since that state (by its clock) and the
        history has not counted get the last command."""
        keep, pushed = [], False
        dt_ms = 1e3 * self.dt
        for i, qd in enumerate(self.fleet.quads):
            read = self._read_ms[i]
            if not alive[i] or read is None:
                continue
            if qd.time_ms == read:
                keep.append(i)
                continue
            behind = round((qd.time_ms - read) / dt_ms) - self._shifted[i]
            if behind < 0:  # predicted steps the vehicle did not fly (it stalled)
                self.predicted_ahead += 1
            for _ in range(behind):
                self._push_quad(i, self.last_cmd[i])
                pushed = True
                if self._flew_again is not None:  # a baseline's own delay line too
                    self._flew_again(i)
        if pushed:
            self.history = self._history_tensor()
        return keep

    def _states(self, alive: list, stale: list, predicted: list) -> list[list[float]]:
        """Each quad's [x, y, vx, vy] (m, m/s, runway frame) to decide on: the received state,
        for the quads in ``predicted`` the state the last one flies to in one more step with
        the command its delay line applies (``model_step``; chained over missed states),
        for the other ``stale`` ones the last state decided on."""
        c, out = self.cfg, []
        for i, qd in enumerate(self.fleet.quads):
            prev = self._flown[i]
            if i in stale and prev is not None and i not in predicted:
                pass  # kept: the last state decided on
            elif i in predicted and prev is not None:
                pos, vel, acc = (torch.tensor(v, dtype=torch.float32) for v in prev)
                cmd = torch.tensor(self._applied[i], dtype=torch.float32)
                p, v, a = model_step(self._model_cfg, pos, vel, acc, cmd)
                self._flown[i] = (p.tolist(), v.tolist(), a.tolist())
            elif alive[i]:
                vel = list(qd.vel)
                # the controller state: this step's velocity change (none known: at rest)
                acc = ([(v - u) / c.dt for v, u in zip(vel, prev[1], strict=True)]
                       if prev is not None and i not in stale else [0.0, 0.0])
                self._flown[i] = (list(qd.pos), vel, acc)
            else:
                self._flown[i] = None
                self._pending[i] = []
            out.append(list(qd.pos) + list(qd.vel) if self._flown[i] is None
                       else self._flown[i][0] + self._flown[i][1])
        return out

    def _confirm(self, working: list, stale: list, predicted: list, pos: torch.Tensor) -> list:
        """Mark the tiles of the working quads' segments since the last tick; a predicted
        quad's segment waits in ``_pending`` until a state confirms it (then all its
        segments are marked). Returns the newly inspected tiles."""
        sure = [w and i not in stale for i, w in enumerate(working)]
        new = self.tiles.mark(self.prev_pos, pos, sure)
        for i, segs in enumerate(self._pending):
            if segs and sure[i]:  # its state came: the predicted path was flown
                for p0, p1 in segs:  # (one quad's segment: a one-row mark)
                    new += self.tiles.mark(torch.tensor([p0]), torch.tensor([p1]), [True])
            if segs and (sure[i] or not working[i]):
                segs.clear()
        for i in predicted:
            if working[i]:
                self._pending[i].append((self.prev_pos[i].tolist(), pos[i].tolist()))
        return sorted(new)

    def _with_pending(self):
        """(tiles [1, N], signed, all done) with the pending segments' tiles marked too, for
        the observation: the map itself stays as the states confirm it."""
        extra = set()
        for segs in self._pending:
            for p0, p1 in segs:
                got, _ = self.tiles.touched(torch.tensor([p0]), torch.tensor([p1]), [True])
                extra.update(got or ())
        tiles, signed = self.tiles.tiles.clone(), self.tiles.signed.clone()
        for j in extra:
            tiles[0, j] = signed[0, j] = 1.0
        return tiles, signed, self.tiles.n_done + len(extra) >= self.tiles.n_cells

    def _push_history(self, cmd: list, keep=None) -> None:
        """Shift cmd [Q][2] m/s² into the own last D commands (oldest first), but for the
        quads in ``keep`` (which keep their last command and history)."""
        if keep:
            for i, c in enumerate(cmd):
                if i not in keep:
                    self._push_quad(i, c)
            self.history = self._history_tensor()
            return
        if self.cfg.delay_steps > 0:
            self._applied = [h[:2] for h in self._hist]
            self._hist = [h[2:] + c for h, c in zip(self._hist, cmd, strict=True)]
            self.history = self._history_tensor()
        else:
            self._applied = [list(c) for c in cmd]
        self.last_cmd = cmd
        self._shifted = [n + 1 for n in self._shifted]

    def _push_quad(self, i: int, c: list) -> None:
        """Shift quad i's command c [2] m/s² into its own last D commands (the caller
        rebuilds ``history`` from them)."""
        if self.cfg.delay_steps > 0:
            self._applied[i] = self._hist[i][:2]
            self._hist[i] = self._hist[i][2:] + list(c)
        else:
            self._applied[i] = list(c)
        self.last_cmd = [list(c) if j == i else v for j, v in enumerate(self.last_cmd)]
        self._shifted[i] += 1

    def _history_tensor(self) -> torch.Tensor:
        q, d = self.cfg.n_agents, self.cfg.delay_steps
        return torch.tensor(self._hist, dtype=torch.float32).view(q, d, 2)

    def _address(self, i: int):
        return self.addresses[i] if self.addresses is not None else self.fleet.quads[i].addr

    def _send(self, cmd: list, alive: list, now: float) -> tuple[list, float]:
        """Acceleration setpoints cmd [Q][2] (runway m/s²) to the working quads, in NED;
        holds to those back but out; each ``setpoint_copies`` times: first one copy to every
        quad, then the other copies. Returns (what each quad was sent, the
        ``time.perf_counter`` at which every quad had its first copy)."""
        frame, ms = self.fleet.frame, round(now * 1000)
        sent: list = []
        out = []
        for i, qd in enumerate(self.fleet.quads):
            addr = self._address(i)
            kind = "accel" if alive[i] else ("hold" if qd.back else None)
            if kind is None or addr is None:
                sent.append(None)
                continue
            if kind == "accel":
                an, ae = frame.vector_to_ned(cmd[i][0], cmd[i][1])
                sp = Setpoint(qd.sysid, ms, TYPE_MASK_ACCEL, (an, ae, 0.0), frame.down)
            else:
                sp = Setpoint(qd.sysid, ms, TYPE_MASK_HOLD, (0.0, 0.0, 0.0), frame.down)
            self.link.send(sp, addr)
            out.append((sp, addr))
            sent.append(kind)
        # every quad has its command once: the decision is out; then the other copies
        t_decided = time.perf_counter()
        for _ in range(self.setpoint_copies - 1):
            for sp, addr in out:
                self.link.send(sp, addr)
        return sent, t_decided

    # ------------------------------------------------------------------ record
    def _record(self, pos, vel, cmd, sent, new_tiles, n_rx, bad0, latency, decision, jitter,
                parts, cpu) -> dict:
        fleet, s_w = self.fleet, self.cfg.tiles_wide
        bad = {r: n - bad0.get(r, 0) for r, n in fleet.bad.items() if n - bad0.get(r, 0)}
        return {
            "k": self.step, "t": round(self.step * self.dt, 9),
            "pos": pos[0].tolist(), "vel": vel[0].tolist(),
            "alive": [bool(a) for a in fleet.alive],
            "status": [qd.status + ("/back" if qd.back else "") for qd in fleet.quads],
            "cmd": cmd,
            "sent": sent if sent is not None else [None] * len(fleet.quads),
            "new_tiles": [[i // s_w, i % s_w] for i in new_tiles],
            "tiles_left": self.tiles.n_left, "events": fleet.pop_events(),
            "rx": n_rx, "bad": bad, "latency_ms": latency * 1e3,
            "decision_ms": None if decision is None else decision * 1e3, "cpu_ms": cpu * 1e3,
            "jitter_ms": jitter * 1e3,
            "parts_ms": [p * 1e3 for p in parts],
        }

    # ------------------------------------------------------------------ pacing
    def run(self, max_ticks: int | None = None) -> dict:
        """Tick at 1/dt on the clock until the mission ends (or max_ticks ticks); holds
        every quad on the way out, whatever happens. Returns ``summary()``."""
        clock, dt = self.clock, self.dt
        scale = getattr(clock, "time_scale", 1.0)
        n = 0
        lead = self.prewarm * scale  # mission s
        gc_enabled = gc.isenabled()
        if self.gc_between_ticks:
            gc.collect()
            gc.freeze()  # what exists now is never scanned again
            gc.disable()
        try:
            t_next = clock.now()
            while not self.finished and (max_ticks is None or n < max_ticks):
                if lead > 0:
                    clock.sleep_until(t_next - lead)
                    self._warm_until(t_next)
                    clock.spin_until(t_next)
                else:
                    clock.sleep_until(t_next)
                late = max(0.0, clock.now() - t_next) / scale
                self.jitters.append(late)
                self.tick(scheduled=t_next, jitter=late)
                n += 1
                if self.gc_between_ticks:  # after the decision, in the idle part of the slot
                    gc.collect(1 if n % 100 else 2)
                t_next += dt
                now = clock.now()
                if now >= t_next:  # overran: skip the missed slots
                    missed = int((now - t_next) // dt) + 1
                    t_next += missed * dt
                    if self.phase == "flying":
                        self.overruns += missed
                        log.warning("tick %d overran by %.1f ms: %d slot(s) skipped",
                                    self.step, (now - t_next + missed * dt) / scale * 1e3,
                                    missed)
        except KeyboardInterrupt:
            self.end_reason = self.end_reason or "interrupted"
            raise
        except BaseException:
            self.end_reason = self.end_reason or "error"
            raise
        finally:
            if self.gc_between_ticks:
                gc.unfreeze()
                if gc_enabled:
                    gc.enable()
            if not self.finished:
                self.end_reason = "stopped"
            self.finish()
        return self.summary()

    def hold_all(self) -> int:
        """Send every quad with a known address a hold (``hold_repeats`` times)."""
        frame, ms = self.fleet.frame, round(self.clock.now() * 1000)
        n = 0
        for _ in range(self.hold_repeats):
            for i, qd in enumerate(self.fleet.quads):
                addr = self._address(i)
                if addr is not None:
                    self.link.send(Setpoint(qd.sysid, ms, TYPE_MASK_HOLD, (0.0, 0.0, 0.0),
                                            frame.down), addr)
                    n += 1
        return n

    def finish(self) -> None:
        """Hold every quad and close the flight log (once)."""
        if self._closed:
            return
        self._closed = True
        if self.end_reason is None:
            self.end_reason = "stopped"
        try:
            held = self.hold_all()
            log.info("mission ended (%s) at step %d: %d hold setpoints sent", self.end_reason,
                     self.step, held)
        finally:
            if self.flight_log is not None:
                self.flight_log.end(self.summary())

    def summary(self) -> dict:
        lat = sorted(self.latencies)
        dec = sorted(self.decisions)
        jit = sorted(self.jitters)

        def pct(xs, p):
            return xs[min(len(xs) - 1, math.ceil(p / 100 * len(xs)) - 1)] * 1e3 if xs else None

        fleet = self.fleet
        return {
            "reason": self.end_reason, "steps": max(self.step, 0),
            "solve_time": self.solve_time, "tiles_left": self.tiles.n_left,
            "n_tiles": int(self.obs.env.n_tiles),
            "failures": [{"quad": qd.index, "sysid": qd.sysid, "reason": qd.fail_reason,
                          "t": None if qd.fail_time is None or self.t_start is None
                          else round(qd.fail_time - self.t_start, 6)}
                         for qd in fleet.quads if qd.status == FAILED],
            **fleet.counters(), "ignored": int(getattr(self.link, "ignored", 0)),
            "bad_commands": self.bad_commands, "overruns": self.overruns,
            "kept_for_no_new_state": self.kept,
            "predicted_for_no_new_state": self.predicted,
            "predicted_ahead": self.predicted_ahead,
            "latency_ms": {"p50": pct(lat, 50), "p99": pct(lat, 99),
                           "max": lat[-1] * 1e3 if lat else None, "n": len(lat)},
            "decision_ms": {"p50": pct(dec, 50), "p99": pct(dec, 99),
                            "max": dec[-1] * 1e3 if dec else None},
            "jitter_ms": {"p50": pct(jit, 50), "p99": pct(jit, 99),
                          "max": jit[-1] * 1e3 if jit else None},
        } | (self._summary_record() if self._summary_record is not None else {})


def make_loop(guidance, env_cfg: RunwayConfig, link: GroundLink, clock, *, sysids=None,
              frame=None, failure_timeout: float = 1.0, stale_after: float = 0.5,
              rejoin: bool = False, limits_position=None, limits_speed=None,
              flight_log: FlightLog | None = None, **loop_kw) -> GuidanceLoop:
    """A ``GuidanceLoop`` with its ``FleetState``: sysids default 1..Q, frame the identity
    ``RunwayFrame()``, limits the defaults of ``Limits.for_task`` unless given (m, m/s)."""
    from runway_rl.envs.runway_env import RunwayInspectionEnv
    from runway_rl.runtime.fleet_state import Limits
    from runway_rl.runtime.frames import RunwayFrame

    q = env_cfg.n_agents
    sysids = list(range(1, q + 1)) if sysids is None else list(sysids)
    if len(sysids) != q:
        raise ValueError(f"vehicles must list one system id per quad ({q}), got {sysids}")
    p_scale = RunwayInspectionEnv(env_cfg, batch_size=1).p_scale.tolist()
    limits = Limits.for_task(p_scale, env_cfg.vel_max, limits_position, limits_speed)
    fleet = FleetState(sysids, frame or RunwayFrame(), limits, failure_timeout, stale_after,
                       rejoin)
    return GuidanceLoop(guidance, env_cfg, link, fleet, clock, flight_log, **loop_kw)


__all__ = ["NO_NEW_STATE", "GuidanceLoop", "make_loop"]
