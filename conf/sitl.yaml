# Software in the loop: the dynamics env flies N quads as UDP vehicles on 127.0.0.1:
#   python -m runway_rl.sitl +experiment=outdoor2q
#   python -m runway_rl.sitl +experiment=outdoor2q transport=mavlink failures=[[0,20.0]]
#   python -m runway_rl.sitl +experiment=outdoor2q link.drop_rate=0.1 link.outages=[[1,10.0,12.5]]
# Start the ground station (python -m runway_rl.guide) with the same transport, frame and
# time_scale. Prints the env's ground truth as one JSON line at the end.
defaults:
  - base_sitl           # typed schema (runway_rl/runtime/cli_config.py)
  - env: indoor
  - algo: d4pg_fast
  - collector: local
  - replay: prioritized
  - logger: default
  - eval: default
  - _self_

name: indoor1q
transport: json         # json | mavlink (needs the mavlink extra)
ground: 127.0.0.1:14550 # the ground station's address
bind: 127.0.0.1         # the vehicles' sockets (one per quad, ephemeral ports)
vehicles: null          # MAVLink system id of each quad, default [1, ..., Q]
frame:                  # runway frame -> the vehicles' local NED (as the ground station's)
  origin: [0.0, 0.0]
  heading_deg: 0.0
  altitude: 10.0
world: 0                # start from evaluation world `world` of eval.seed
start: null             # or explicit starts [[x, y], ...] m
time_scale: 1.0         # mission seconds per wall second
duration: null          # s of mission time; default env.max_steps * dt + 10
heartbeat_period: 1.0   # s
hold_tau: 1.0           # s: a held quad brakes with a = -v / hold_tau (clipped)
link:                   # injected link faults
  drop_rate: 0.0        # probability that a packet is lost, each way
  drop_on: both         # both | setpoints (lost on the way to the vehicles) | states (to the ground)
  outages: []           # [[quad, start_s, end_s], ...]: nothing gets through
  latency: 0.0          # s one way, both ways
  seed: 0
failures: []            # [[quad, time_s], ...] or [[quad, time_s, silent|failsafe|landed], ...]
threads: 1
device: cpu

hydra:
  run:
    dir: ${new_dir:'outputs/sitl/${name}/${now:%Y-%m-%d_%H-%M-%S}'}  # a fresh directory (runway_rl/output_dirs.py)
  job:
    chdir: false
