# @package _global_
# Swarm of 3 quads on the outdoor runway, no failures, c2 = 2.15 m (paper Sec. 4, swarms)
defaults:
  - override /env: outdoor
name: swarm3
env:
  n_agents: 3
  proximity_c2: 2.15
trainer:
  max_updates: 30000   # after pre-training (paper recipe: 300000)
