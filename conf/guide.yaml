# Ground station: fly a guidance on quads over JSON/UDP or MAVLink at 1/dt (5 Hz):
#   python -m runway_rl.guide run=results/outdoor2q
#   python -m runway_rl.guide +experiment=outdoor2q guidance=planner transport=mavlink
#   python -m runway_rl.guide run=results/outdoor2q policy=onnx
# Writes the flight log (one JSON line per tick) to `log` or Hydra's run dir.
# The same groups as config.yaml, so that +experiment=NAME overlays compose.
defaults:
  - base_guide          # typed schema (runway_rl/runtime/cli_config.py)
  - env: indoor
  - algo: d4pg_fast
  - collector: local
  - replay: prioritized
  - logger: default
  - eval: default
  - _self_

name: indoor1q
guidance: learned       # learned | planner | greedy | zigzag | rollout (lookahead; with run=: over its policy)
run: null               # run directory: its policy (learned) and its task (every guidance)
checkpoint: null        # or a policy.pt file / checkpoint directory
policy: torch           # torch | onnx (onnxruntime; needs the onnx extra)
onnx_file: null         # exported actor; default RUN/actor.onnx, else exported in memory
model: dynamics         # motion model the baselines predict the vehicles with
transport: json         # json | mavlink (needs the mavlink extra)
listen: 127.0.0.1:14550 # where the ground station listens (port 0: ephemeral)
vehicles: null          # MAVLink system id of each quad, default [1, ..., Q]
vehicle_addresses: null # host:port per quad for commands, default where its packets come from
frame:                  # vehicles' local NED -> runway frame
  origin: [0.0, 0.0]    # m: (north, east) of the runway's centre
  heading_deg: 0.0      # runway +x (its length), degrees clockwise from north
  altitude: 10.0        # m above the local origin (z setpoints = -altitude)
failure_timeout: 1.0    # s without an accepted state: the quad has failed
stale_after: 0.5        # s of transit delay beyond which a state is ignored as stale
rejoin: false           # a failed quad that comes back flies again (else: parked, held)
no_new_state: predict   # a quad with no new state since the last tick: predict decides on its state one step on
                        # (a lost or late state); keep sends its last command again (a vehicle that stalled); decide: on the old state
predict_max: 2          # predict: at most this many missing states in a row, then keep (a silent quad is not flown on)
start_timeout: 30.0     # s to wait for the others once one quad is heard (then start without them)
limits:                 # states beyond these are ignored as out of bounds
  position: null        # [x_max, y_max] m (runway frame); null: 3x the env's position scale
  speed: null           # m/s per axis; null: 3x vel_max
time_scale: 1.0         # mission seconds per wall second (10: ten times faster, for SITL)
max_steps: null         # default env.max_steps
hold_repeats: 3         # hold setpoints sent to every quad on exit
setpoint_copies: 2      # each tick's setpoints sent this many times: a lost setpoint costs a policy seconds (1: a link short of bandwidth)
prewarm_ms: 10.0        # wake this early before a tick and keep warming the caches until it (0: plain sleep)
gc_between_ticks: true  # Python's garbage collector runs between ticks, never inside one
log: null               # flight log path; default <hydra run dir>/flight.jsonl
threads: 1              # torch intra-op threads
rollout_budget: 0.25    # guidance=rollout: share of a tick (dt / time_scale) its lookahead may take, < 0.5;
                        # a world none of whose copies finished by then gets the base's command (null: no limit)
device: cpu

hydra:
  run:
    dir: ${new_dir:'outputs/guide/${task_name:${name},${run},${checkpoint}}/${now:%Y-%m-%d_%H-%M-%S}'}  # a fresh directory (runway_rl/output_dirs.py)
  job:
    chdir: false
