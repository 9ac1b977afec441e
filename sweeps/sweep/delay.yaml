# @package _global_
# Delay study: D in {0,1,3,5}, with and without the action history in the observation (the
# delay experiment's task), each exported to results/delay_d{D}_{hist,nohist}: 8 runs.
#   python -m runway_rl.train -m +sweep=delay
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      +experiment: delay
      env.delay_steps: 0,1,3,5
      +delay_history: hist,nohist   # sweeps/delay_history/: action_history, name, export
