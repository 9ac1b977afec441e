# @package _global_
# Outdoor runway, two quads, never a failure (paper Table 1 "2QN": 38.5 s)
defaults:
  - override /env: outdoor
name: outdoor2qn   # paper recipe (algo=d4pg demos=none): trainer.max_updates=300000
env:
  n_agents: 2
