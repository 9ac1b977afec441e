# @package _global_
# Indoor facility, two quadrotors, no failures (paper Table 1 "indoor 2QN": 11 s in simulation)
defaults:
  - override /env: indoor
name: indoor2q
env:
  n_agents: 2
trainer:
  max_updates: 15000   # after pre-training (paper recipe: 150000)
