"""Ground station: fly a trained policy or a baseline on quadrotors at 1/dt (5 Hz).

    python -m runway_rl.guide run=results/outdoor2q                       # JSON over UDP
    python -m runway_rl.guide run=results/outdoor2q transport=mavlink listen=0.0.0.0:14550
    python -m runway_rl.guide run=results/outdoor2q policy=onnx           # onnxruntime
    python -m runway_rl.guide +experiment=outdoor2q guidance=planner
    python -m runway_rl.guide run=results/indoor1q guidance=rollout         # lookahead (slow ticks)
    python -m runway_rl.guide run=results/outdoor2q frame.origin=[120,-40] frame.heading_deg=35

Listens on ``listen`` for each quad's LOCAL_POSITION_NED and HEARTBEAT (system ids
``vehicles``, default 1..Q), maps them to the runway frame (``frame``), and sends each
working quad an acceleration setpoint every dt (``runtime.loop``). A quad silent for
``failure_timeout`` s, or in failsafe / landed, is flown around as in training; the
others carry on. Ctrl-C (or SIGTERM) holds every quad and exits 130 (143). The flight log
(``log``, default Hydra's run dir / flight.jsonl) plots like a simulated flight:
``python -m runway_rl.runtime.flight_log flight.jsonl --png flight.png``.
"""

from __future__ import annotations

import json
import logging
import signal
import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

import runway_rl.runtime.cli_config

log = logging.getLogger("runway_rl.guide")


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C."""


def _sigterm(signum, frame):
    raise _Terminated()


def build(cfg: DictConfig, out_dir: Path | None = None, clock=None):
    """(loop, link) for a guide config (see module docstring)."""
    from runway_rl.runtime.clock import RealClock
    from runway_rl.runtime.flight_log import FlightLog
    from runway_rl.runtime.frames import RunwayFrame
    from runway_rl.runtime.guidances import load_guidance
    from runway_rl.runtime.loop import make_loop
    from runway_rl.runtime.transport import make_ground_link, parse_address

    runway_rl.runtime.cli_config.check_guide(cfg)
    env_cfg = None
    if cfg.guidance != "learned" and cfg.run is None and cfg.checkpoint is None:
        from runway_rl.training.validate import env_config

        env_cfg = env_config(cfg)
    guidance, env_cfg, label = load_guidance(
        cfg.guidance, run=cfg.run, checkpoint=cfg.checkpoint, env_cfg=env_cfg,
        policy=cfg.policy, onnx_file=cfg.onnx_file, model=cfg.model, threads=cfg.threads,
        rollout_budget=cfg.rollout_budget, time_scale=cfg.time_scale)
    frame = RunwayFrame.from_config(OmegaConf.to_container(cfg.frame))
    host, port = parse_address(cfg.listen, "listen")
    addresses = None if cfg.vehicle_addresses is None else [
        parse_address(a, "vehicle_addresses") for a in cfg.vehicle_addresses]
    sysids = None if cfg.vehicles is None else list(cfg.vehicles)
    lim = cfg.limits
    link = make_ground_link(cfg.transport, host, port)
    try:
        path = Path(cfg.log) if cfg.log else (out_dir or Path(".")) / "flight.jsonl"
        header = {"env": env_cfg.to_dict(), "guidance": label, "transport": cfg.transport,
                  "listen": list(link.address), "frame": frame.to_dict(), "dt": env_cfg.dt,
                  "time_scale": cfg.time_scale, "failure_timeout": cfg.failure_timeout,
                  "rejoin": cfg.rejoin, "no_new_state": cfg.no_new_state,
                  "setpoint_copies": cfg.setpoint_copies,
                  "sysids": sysids or list(range(1, env_cfg.n_agents + 1))}
        loop = make_loop(guidance, env_cfg, link, clock or RealClock(cfg.time_scale),
                         sysids=sysids, frame=frame, failure_timeout=cfg.failure_timeout,
                         stale_after=cfg.stale_after, rejoin=cfg.rejoin,
                         limits_position=None if lim.position is None else list(lim.position),
                         limits_speed=lim.speed, start_timeout=cfg.start_timeout,
                         max_steps=cfg.max_steps, hold_repeats=cfg.hold_repeats,
                         addresses=addresses, prewarm_ms=cfg.prewarm_ms,
                         gc_between_ticks=cfg.gc_between_ticks, no_new_state=cfg.no_new_state,
                         setpoint_copies=cfg.setpoint_copies, predict_max=cfg.predict_max)
        loop.flight_log = FlightLog(path, header)
    except BaseException:
        link.close()
        raise
    return loop, link


def run(cfg: DictConfig, out_dir: Path | None = None) -> int:
    """Fly as configured; returns the exit status (0, or 130/143 when interrupted)."""
    import torch

    torch.set_num_threads(int(cfg.threads))
    loop, link = build(cfg, out_dir)
    host, port = link.address
    print(f"ground station listening on {host}:{port} ({cfg.transport}), "
          f"{loop.cfg.n_agents} quads, log {loop.flight_log.path}", flush=True)
    old = signal.signal(signal.SIGTERM, _sigterm)
    code = 0
    try:
        summary = loop.run()
    except KeyboardInterrupt as err:
        code = 143 if isinstance(err, _Terminated) else 130
        summary = loop.summary()
    finally:
        signal.signal(signal.SIGTERM, old)
        link.close()
    print(json.dumps({"guide": summary}), flush=True)
    return code


@hydra.main(config_path="../conf", config_name="guide", version_base=None)
def main(cfg: DictConfig) -> None:
    from hydra.core.hydra_config import HydraConfig

    try:
        code = run(cfg, Path(HydraConfig.get().runtime.output_dir))
    except (ValueError, FileNotFoundError, ImportError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        code = 2
    sys.exit(code)


if __name__ == "__main__":
    from runway_rl.cli import run_hydra

    run_hydra(main)  # a configuration error: one line on stderr, exit status 2
