"""Flight log: JSON lines, one per decision tick, readable as a simulated ``Flight``.

Line 1 ``{"kind": "header", ...}``: env (RunwayConfig), guidance, sysids, frame, transport,
dt (s), time_scale, started (UTC). Then one ``{"kind": "tick", ...}`` per tick: k (dt slot),
t = k·dt (s), pos [Q][2] m and vel m/s (runway frame, as the guidance saw them: failed quads
at the park point), alive, status, cmd [Q][2] m/s² (runway frame, clipped; null at the last
tick), sent ("accel" | "hold" | null per quad), new_tiles [[j, k], ...], tiles_left, events
(failures, returns), rx (packets received since the last tick: the prewarm's polls and the
tick's own), bad (bad packets per reason among them), latency_ms
(wall, the whole tick), decision_ms (wall, until every working quad was sent its command once;
null without a command), cpu_ms (its CPU time), jitter_ms, parts_ms (receive, observation, policy, send),
kept (the quads sent their last command again: no new state since their last decision), and
with ``no_new_state=predict`` predicted (the quads decided on a predicted state instead).
Last ``{"kind": "end", ...}``: the loop's summary (reason, solve_time, counters, latency
percentiles). Every line is flushed: a crash leaves a readable log.

``read_flight(path)`` returns a ``reporting.record.Flight`` (batch of one world), so
``reporting.trajectories.plot_trajectory`` and ``reporting.animation.animate_flight`` draw
it::

    python -m runway_rl.runtime.flight_log LOG.jsonl --png flight.png --gif flight.gif
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch

from runway_rl.envs.config import RunwayConfig


class FlightLog:
    """Writes the flight log at ``path`` (parents created); ``header`` goes first."""

    def __init__(self, path: str | Path, header: dict):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(self.path, "w")  # noqa: SIM115 - closed by end()
        self._write({"kind": "header", "version": 1,
                     "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), **header})

    def _write(self, obj: dict) -> None:
        if self._fh is None:
            return
        self._fh.write(json.dumps(obj, separators=(",", ":"), allow_nan=True) + "\n")
        self._fh.flush()

    def tick(self, rec: dict) -> None:
        self._write({"kind": "tick", **rec})

    def end(self, summary: dict) -> None:
        self._write({"kind": "end", **summary})
        if self._fh is not None:
            self._fh.close()
            self._fh = None


def read_log(path: str | Path) -> tuple[dict, list[dict], dict | None]:
    """(header, tick records, end summary or None if the run did not finish)."""
    header, ticks, end = None, [], None
    with open(path) as fh:
        for n, line in enumerate(fh, 1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
            except ValueError:
                raise ValueError(f"{path}:{n}: not a JSON line") from None
            kind = rec.get("kind")
            if kind == "header":
                header = rec
            elif kind == "tick":
                ticks.append(rec)
            elif kind == "end":
                end = rec
    if header is None:
        raise ValueError(f"{path}: no header line (not a runway_rl flight log)")
    return header, ticks, end


def read_flight(path: str | Path):
    """The logged flight as a ``Flight`` (positions [T+1, 1, Q, 2] m, alive [T+1, 1, Q],
    inspect_time [1, S_L, S_W] s, done_time [1] s) for the plotting code."""
    from runway_rl.envs.runway_env import RunwayInspectionEnv
    from runway_rl.reporting.record import Flight

    header, ticks, end = read_log(path)
    if not ticks:
        raise ValueError(f"{path}: the flight has no tick (the mission never started)")
    cfg = RunwayConfig(**header["env"])
    env = RunwayInspectionEnv(cfg, batch_size=1)
    pos = torch.tensor([t["pos"] for t in ticks], dtype=torch.float32).unsqueeze(1)
    alive = torch.tensor([t["alive"] for t in ticks]).unsqueeze(1)
    inspect_time = torch.full((1, cfg.tiles_long, cfg.tiles_wide), float("nan"))
    for t in ticks:
        for j, k in t["new_tiles"]:
            inspect_time[0, j, k] = t["k"] * cfg.dt
    solve = end.get("solve_time") if end else None
    done = torch.tensor([float("nan") if solve is None else float(solve)])
    return Flight(pos, alive, inspect_time, done, env)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description="Plot or animate a ground-station flight log")
    ap.add_argument("log", type=Path, help="flight.jsonl written by python -m runway_rl.guide")
    ap.add_argument("--png", type=Path, default=None, help="trajectory plot (.png/.pdf)")
    ap.add_argument("--gif", type=Path, default=None, help="animation")
    ap.add_argument("--title", default=None)
    args = ap.parse_args(argv)
    flight = read_flight(args.log)
    header = read_log(args.log)[0]
    title = args.title or f"{header.get('guidance', 'flight')} (ground station)"
    if args.png is None and args.gif is None:
        args.png = args.log.with_suffix(".png")
    if args.png is not None:
        from runway_rl.reporting.trajectories import plot_trajectory

        for p in plot_trajectory(flight, args.png.with_suffix(""), title):
            print(p)
    if args.gif is not None:
        from runway_rl.reporting.animation import animate_flight

        print(animate_flight(flight, args.gif, title))


if __name__ == "__main__":
    main()
