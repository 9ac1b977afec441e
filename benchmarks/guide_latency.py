"""Decision latency of the ground station per tick (not a test).

Latency: receive (drain the UDP socket, check every packet) -> observation (tiles, the env's
observation) -> policy -> send (every copy of each quad's setpoint), wall time per tick;
decision latency ("dec"): from the same start until every quad has been sent its setpoint
once (the loop sends one copy to each quad before the second copies); and the tick's
CPU time (``time.thread_time``: what it costs without the other processes sharing the core);
jitter: how late each tick starts against its fixed-rate schedule. The loop is
``runtime.loop.GuidanceLoop`` with its own ``run()`` pacing on a ``RealClock``; the vehicles
(``SimVehicles``, the dynamics env) live in the same process and step in the loop's sleep,
between ticks, so the tick itself runs alone on the pinned core (one core, one torch /
onnxruntime thread).

Policies: 2 quads the trained ``results/outdoor2q`` actor (``--run``: any trained run or
ensemble, flown where ``--agents`` is its number of quads); 12 quads an untrained actor of
the same architecture for the swarm12 task (latency does not depend on the weights; the
state limits are opened so that its wandering quads are not rejected). A mission that ends
starts again on the next evaluation world (a world the policy does not finish runs on to
``--ticks``). ``--prewarm-ms`` compares the loop's cache warming before each tick (default
10 ms) with a plain sleep (0), on the first transport. ``--time-scale 10`` (default) ticks at 50 Hz
instead of 5 Hz: the same work per tick, ten times the samples per minute, but 18 ms of sleep
between ticks instead of ~190 ms (colder caches at 5 Hz: ``--time-scale 1`` measures that; keep
the prewarm below half a tick's wall time, so that the in-process vehicles step before it).

    OMP_NUM_THREADS=1 python benchmarks/guide_latency.py                     # prints a table
    OMP_NUM_THREADS=1 python benchmarks/guide_latency.py --out benchmarks/results/guide_latency.json
    OMP_NUM_THREADS=1 python benchmarks/guide_latency.py --lockstep     # back to back, warm caches
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import subprocess
import sys
from pathlib import Path


def parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--agents", type=int, nargs="+", default=[2, 12])
    p.add_argument("--policies", nargs="+", default=["torch", "onnx"], choices=["torch", "onnx"])
    p.add_argument("--transports", nargs="+", default=["json", "mavlink"],
                   choices=["json", "mavlink"])
    p.add_argument("--ticks", type=int, default=1500, help="decision ticks per configuration")
    p.add_argument("--time-scale", type=float, default=10.0)
    p.add_argument("--core", type=int, default=0, help="CPU core to pin to (-1: no pinning)")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--prewarm-ms", type=float, nargs="+", default=[10.0, 0.0],
                   help="the loop's prewarm (0: plain sleep until the tick)")
    p.add_argument("--lockstep", action="store_true",
                   help="ticks back to back on a manual clock (no sleep between ticks: the "
                        "tick's cost with warm caches; no jitter)")
    p.add_argument("--gc", nargs="+", default=["between"], choices=["between", "auto"],
                   help="Python's garbage collection: between ticks (the loop's default) or "
                        "automatic (wherever it falls, inside ticks too); several compare")
    p.add_argument("--no-new-state", nargs="+", default=["predict"],
                   choices=["predict", "keep", "decide"], help="guide no_new_state (a row per mode)")
    p.add_argument("--setpoint-copies", type=int, nargs="+", default=[2],
                   help="guide setpoint_copies: each setpoint sent N times (a row per N)")
    p.add_argument("--run", default="results/outdoor2q",
                   help="trained policy to fly where --agents is its number of quads (run, "
                        "results or ensemble dir); other counts fly an untrained actor")
    p.add_argument("--out", type=Path, default=None, help="write the JSON record here")
    return p.parse_args()


class Records:
    """A flight-log stand-in that keeps the tick records in memory."""

    def __init__(self):
        self.ticks = []

    def tick(self, rec):
        self.ticks.append(rec)

    def end(self, summary):
        pass


class VehicleClock:
    """RealClock whose sleeps first step the in-process vehicles up to the time slept to
    (between two ticks; after an overrun they catch up, several steps at once)."""

    def __init__(self, clock):
        self.clock, self.time_scale, self.vehicles = clock, clock.time_scale, None

    def now(self):
        return self.clock.now()

    def _catch_up(self, t):
        v = self.vehicles
        while v is not None and (v.steps + 0.5) * v.dt <= t - self._t0:
            v.step()
            v.publish()

    def start(self, vehicles):
        self.vehicles, self._t0 = vehicles, self.clock.now()
        vehicles.publish()

    def sleep_until(self, t):
        self._catch_up(t)
        self.clock.sleep_until(t)

    def spin_until(self, t):
        self._catch_up(t)
        self.clock.spin_until(t)


def actor_for(q: int, policy: str, run: str = "results/outdoor2q"):
    import torch

    from runway_rl.d4pg import make_actor
    from runway_rl.envs import RunwayInspectionEnv, preset
    from runway_rl.training.artifacts import load_policy

    actor, cfg = load_policy(run)
    if cfg.n_agents == q:  # the run's own task (an ensemble's directory too)
        first = getattr(actor, "members", [actor])[0]
        hidden = [m.out_features for m in first.modules() if isinstance(m, torch.nn.Linear)][:-1]
        label = f"trained {run} ({'-'.join(map(str, hidden))})"
        if hasattr(actor, "members"):
            label += f", the median of {len(actor.members)} actors"
    else:
        cfg = preset("swarm12") if q == 12 else preset("outdoor", n_agents=q)
        env = RunwayInspectionEnv(cfg, batch_size=1)
        torch.manual_seed(0)
        actor = make_actor(env.obs_dim, env.agent_action_spec, hidden=(400, 300))
        label = "untrained, 400-300"
    cfg = cfg.replace(dynamics="dynamics", max_steps=100_000)
    if policy == "onnx":
        from runway_rl.runtime.onnx_actor import OnnxActor, export_onnx

        obs_dim = RunwayInspectionEnv(cfg, batch_size=1).obs_dim
        actor = OnnxActor(export_onnx(actor, cfg, obs_dim))
    return actor.eval(), cfg, label


def pct(xs, p):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, max(0, round(p / 100 * len(xs)) - 1))]


def measure(q: int, policy: str, transport: str, ticks: int, time_scale: float,
            prewarm_ms: float, lockstep: bool = False, run: str = "results/outdoor2q",
            gc: str = "between", copies: int = 2, no_new_state: str = "predict") -> dict:
    from runway_rl.evaluation.initial_conditions import initial_positions
    from runway_rl.runtime.clock import ManualClock, RealClock
    from runway_rl.runtime.lockstep import fly_lockstep
    from runway_rl.runtime.loop import make_loop
    from runway_rl.runtime.sim_vehicles import SimVehicles
    from runway_rl.runtime.transport import make_ground_link

    actor, cfg, label = actor_for(q, policy, run)
    lat, dec, cpu, jit, parts, world, overruns = [], [], [], [], [], 0, 0
    while len(lat) < ticks:
        clock = ManualClock() if lockstep else VehicleClock(RealClock(time_scale))
        link = make_ground_link(transport)
        rec = Records()
        wide = q != 2  # the untrained swarm wanders off: take every state it sends
        loop = make_loop(actor, cfg, link, clock, flight_log=rec,
                         limits_position=[1e7, 1e7] if wide else None,
                         limits_speed=1e4 if wide else None, failure_timeout=1e6 if wide
                         else 1.0, prewarm_ms=prewarm_ms, gc_between_ticks=gc == "between",
                         setpoint_copies=copies, no_new_state=no_new_state)
        start = initial_positions(cfg, world + 1, 12345)[world]
        vehicles = SimVehicles(cfg, link.address, start, clock, transport=transport)
        try:
            if lockstep:
                fly_lockstep(loop, vehicles, clock, max_ticks=ticks - len(lat) + 1)
            else:
                clock.start(vehicles)
                loop.run(max_ticks=ticks - len(lat) + 1)
        finally:
            link.close()
            vehicles.close()
        done = [r for r in rec.ticks if r["cmd"] is not None]
        lat += [r["latency_ms"] for r in done]
        dec += [r["decision_ms"] for r in done]
        cpu += [r["cpu_ms"] for r in done]
        jit += [r["jitter_ms"] for r in done]
        parts += [r["parts_ms"] for r in done]
        overruns += loop.overruns
        world += 1
    lat, dec, cpu, jit, parts = lat[:ticks], dec[:ticks], cpu[:ticks], jit[:ticks], parts[:ticks]
    names = ("receive", "observation", "policy", "send")
    return {"quads": q, "policy": policy, "transport": transport, "lockstep": lockstep,
            "prewarm_ms": None if lockstep else prewarm_ms, "gc": gc, "setpoint_copies": copies,
            "no_new_state": no_new_state,
            "weights": label,
            "ticks": len(lat), "missions": world, "overruns": overruns,
            "latency_ms": {"p50": pct(lat, 50), "p99": pct(lat, 99), "max": max(lat)},
            "decision_ms": {"p50": pct(dec, 50), "p99": pct(dec, 99), "max": max(dec)},
            "cpu_ms": {"p50": pct(cpu, 50), "p99": pct(cpu, 99)},
            "jitter_ms": None if lockstep else {"p50": pct(jit, 50), "p99": pct(jit, 99),
                                                "max": max(jit)},
            "parts_p50_ms": {n: pct([p[i] for p in parts], 50) for i, n in enumerate(names)},
            # each part's own p99, and the parts of the ticks at or above the p99 latency
            "parts_p99_ms": {n: pct([p[i] for p in parts], 99) for i, n in enumerate(names)},
            "slow_ticks_parts_ms": [p for t, p in zip(lat, parts, strict=True)
                                    if t >= pct(lat, 99)]}


def machine() -> dict:
    def run(cmd):
        try:
            return subprocess.run(cmd, capture_output=True, text=True, check=False).stdout
        except OSError:
            return ""

    cpu = next((line.split(":", 1)[1].strip() for line in run(["lscpu"]).splitlines()
                if line.startswith("Model name")), platform.processor())
    return {"cpu": cpu, "cores": os.cpu_count(), "uptime": run(["uptime"]).strip(),
            "python": platform.python_version(),
            "date": dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}


def main() -> None:
    args = parse()
    if args.core >= 0 and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.core})
    import torch

    torch.set_num_threads(args.threads)
    info = machine()
    print(f"{info['cpu']}, {info['cores']} cores; pinned to core {args.core}; load: "
          f"{info['uptime']}")
    rows = []
    print(f"{'Q':>3} {'policy':6} {'link':8} {'warm':>4} {'gc':7} {'p50 ms':>7} {'p99 ms':>7} {'max ms':>7} "
          f"{'dec p50':>7} {'dec p99':>7} "
          f"{'cpu p50':>7} {'cpu p99':>7} {'jit p50':>7} {'jit p99':>7}  "
          "p50 parts: rx / obs / policy / tx (ms)")
    warms = [None] if args.lockstep else args.prewarm_ms
    configs = [(q, pol, tr, w, g, c, m) for g in args.gc for w in warms for q in args.agents
               for pol in args.policies for tr in args.transports for c in args.setpoint_copies
               for m in args.no_new_state if w == warms[0] or tr == args.transports[0]]
    for q, policy, transport, warm, gc, copies, mode in configs:
        r = measure(q, policy, transport, args.ticks, args.time_scale, warm or 0.0,
                    args.lockstep, args.run, gc, copies, mode)
        rows.append(r)
        la, de, cp, pa = r["latency_ms"], r["decision_ms"], r["cpu_ms"], r["parts_p50_ms"]
        ji = r["jitter_ms"] or {"p50": float("nan"), "p99": float("nan")}
        print(f"{q:>3} {policy:6} {transport:8} {'-' if warm is None else f'{warm:g}':>4} "
              f"{gc:7}{'' if copies == 2 else f' x{copies}'}{'' if mode == 'predict' else ' ' + mode} "
              f"{la['p50']:7.3f} {la['p99']:7.3f} "
              f"{la['max']:7.2f} {de['p50']:7.3f} {de['p99']:7.3f} {cp['p50']:7.3f} {cp['p99']:7.3f} {ji['p50']:7.3f} "
              f"{ji['p99']:7.3f}  " + " / ".join(f"{v:.3f}" for v in pa.values()), flush=True)
    info["uptime_after"] = machine()["uptime"]
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"machine": info, "command": " ".join(sys.argv),
                                        "time_scale": args.time_scale, "core": args.core,
                                        "threads": args.threads, "rows": rows}, indent=2))
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
