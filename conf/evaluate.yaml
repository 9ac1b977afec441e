# Evaluate a guidance on the seeded evaluation worlds (eval.seed), in each mode:
#   python -m runway_rl.evaluate +experiment=outdoor1q guidance=zigzag
#   python -m runway_rl.evaluate +experiment=outdoor2q guidance=planner failure=[0,20.0]
#   python -m runway_rl.evaluate run=results/outdoor1q          # a trained policy
# Writes eval.json (all statistics per mode) and eval.md (Table-1-style rows) into
# hydra.run.dir below, or into out=DIR (out=results/NAME to update a committed result).
# The same groups as config.yaml (which cannot be included: it sets hydra.searchpath).
defaults:
  - base_evaluate       # typed schema (runway_rl/evaluation/cli_config.py)
  - env: indoor
  - algo: d4pg_fast
  - collector: local
  - replay: prioritized
  - logger: default
  - eval: default
  - _self_

name: indoor1q
guidance: learned       # learned | zigzag | planner | greedy | rollout (slow: lookahead)
run: null               # run directory (guidance=learned): its policy and env config
checkpoint: null        # or a policy.pt file / checkpoint directory
failure: null           # null | random | anyT (e.g. any60: a failure in every world, any quad, any time in T s) | [agent, time_s], e.g. failure=[0,20.0]
n_worlds: 256
modes: [kinematics, dynamics]
out: null               # default: Hydra's run dir (a run's own files stay as they are)
device: cpu

hydra:
  run:
    dir: ${new_dir:'outputs/eval/${task_name:${name},${run},${checkpoint},${guidance}}/${guidance}/${now:%Y-%m-%d_%H-%M-%S}'}  # a fresh directory (runway_rl/output_dirs.py)
  job:
    chdir: false
