# @package _global_
# Delay study: D in {0,1,3,5}, with and without the action-history augmentation (indoor 1Q).
#   python -m runway_rl.train -m +sweep=delay
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      +experiment: delay
      env.delay_steps: 0,1,3,5
      env.action_history: true,false
