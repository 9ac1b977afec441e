# @package _global_
# Outdoor runway, two quads, never a failure (paper Table 1 "2QN": 38.5 s)
defaults:
  - override /env: outdoor
name: outdoor2qn
env:
  n_agents: 2
trainer:
  max_updates: 30000   # after pre-training (paper recipe: 300000)
