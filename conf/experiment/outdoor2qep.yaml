# @package _global_
# Extra penalty (paper "2QEP"): -0.05 per step per quad off the runway, two fault-tolerant quads (38.8 s)
defaults:
  - override /env: outdoor
name: outdoor2qep   # paper recipe (algo=d4pg demos=none): trainer.max_updates=300000
env:
  n_agents: 2
  failure_prob: 0.5
  offrunway_penalty: 0.05
algo:
  v_margin: 5.0
