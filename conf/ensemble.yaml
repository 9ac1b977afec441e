# Fly several trained policies of one task as one: each action component the median of
# theirs (runway_rl/d4pg/median_ensemble.py), then evaluate it on the members' worlds:
#   python -m runway_rl.ensemble "runs=[results/a,results/b,results/c]" out=results/NAME
# Writes out/ensemble.json (the members, relative to out/), eval.json and eval.md; out/ must
# not exist yet or be empty. Evaluate, export or fly it again with run=out.
defaults:
  - base_ensemble       # typed schema (runway_rl/runtime/cli_config.py)
  - _self_

runs: []                # member run directories (policy.pt), one task; 3 or more for a median that helps
out: null               # the ensemble's directory (required)
combine: median
baselines: true         # fly planner, greedy and zigzag on the same worlds too (eval.json "baselines")
threads: 1

hydra:
  run:
    dir: ${new_dir:'outputs/ensemble/${now:%Y-%m-%d_%H-%M-%S}'}  # Hydra's log only; the ensemble goes to out=
  job:
    chdir: false
