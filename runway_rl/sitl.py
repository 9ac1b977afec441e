"""Software in the loop: N simulated quads (the dynamics env) as UDP vehicles on 127.0.0.1.

    python -m runway_rl.sitl +experiment=outdoor2q                         # JSON over UDP
    python -m runway_rl.sitl +experiment=outdoor2q transport=mavlink
    python -m runway_rl.sitl +experiment=outdoor2q failures=[[0,20.0]]     # quad 0 goes silent
    python -m runway_rl.sitl +experiment=outdoor2q link.drop_rate=0.1 link.latency=0.05 \
        link.outages=[[1,10.0,12.5]] failures=[[0,20.0,failsafe]]
    python -m runway_rl.sitl +experiment=outdoor2q time_scale=10           # 10x real time

Starts from evaluation world ``world`` of ``eval.seed`` (the evaluate CLI's worlds) or
``start``; sends to the ground station at ``ground`` (run ``python -m runway_rl.guide``
with the same ``transport``, ``frame`` and ``time_scale``). Runs ``duration`` s of mission
time (default max_steps·dt + 10 s) or until Ctrl-C, then prints the env's ground truth as
one JSON line (``{"sitl": {...}}``).
"""

from __future__ import annotations

import json
import sys

import hydra
from omegaconf import DictConfig, OmegaConf

import runway_rl.runtime.cli_config


def build(cfg: DictConfig, clock=None):
    """``SimVehicles`` for a SITL config."""
    import torch

    from runway_rl.evaluation.initial_conditions import initial_positions
    from runway_rl.runtime.clock import RealClock
    from runway_rl.runtime.frames import RunwayFrame
    from runway_rl.runtime.sim_vehicles import LinkFaults, SimVehicles
    from runway_rl.runtime.transport import parse_address
    from runway_rl.training.validate import env_config

    runway_rl.runtime.cli_config.check_sitl(cfg)
    env_cfg = env_config(cfg)
    q = env_cfg.n_agents
    if cfg.start is not None:
        start = torch.tensor(OmegaConf.to_container(cfg.start), dtype=torch.float32)
        if tuple(start.shape) != (q, 2) or not bool(torch.isfinite(start).all()):
            raise ValueError(f"start must be {q} finite [x, y] pairs in m "
                             f"(got {OmegaConf.to_container(cfg.start)!r})")
    else:
        start = initial_positions(env_cfg, cfg.world + 1, cfg.eval.seed)[cfg.world]
    link = OmegaConf.to_container(cfg.link)
    return SimVehicles(
        env_cfg, parse_address(cfg.ground, "ground"), start, clock or RealClock(cfg.time_scale),
        transport=cfg.transport, sysids=None if cfg.vehicles is None else list(cfg.vehicles),
        frame=RunwayFrame.from_config(OmegaConf.to_container(cfg.frame)),
        faults=LinkFaults(**link), failures=OmegaConf.to_container(cfg.failures),
        heartbeat_period=cfg.heartbeat_period, hold_tau=cfg.hold_tau, host=cfg.bind,
        seed=cfg.seed)


def run(cfg: DictConfig) -> int:
    import torch

    torch.set_num_threads(int(cfg.threads))
    vehicles = build(cfg)
    duration = cfg.duration if cfg.duration is not None else \
        vehicles.cfg.max_steps * vehicles.dt + 10.0
    ports = ", ".join(f"{h}:{p}" for h, p in vehicles.addresses)
    print(f"sitl: {vehicles.q} quads (sysids {vehicles.sysids}) on {ports} -> ground "
          f"{cfg.ground} ({cfg.transport}), {duration:g} s at x{cfg.time_scale:g}", flush=True)
    code = 0
    try:
        truth = vehicles.run(duration)
    except KeyboardInterrupt:
        truth, code = vehicles.truth(), 130
    finally:
        vehicles.close()
    print(json.dumps({"sitl": truth}), flush=True)
    return code


@hydra.main(config_path="../conf", config_name="sitl", version_base=None)
def main(cfg: DictConfig) -> None:
    try:
        code = run(cfg)
    except (ValueError, FileNotFoundError, ImportError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        code = 2
    sys.exit(code)


if __name__ == "__main__":
    from runway_rl.cli import run_hydra

    run_hydra(main)  # a configuration error: one line on stderr, exit status 2
