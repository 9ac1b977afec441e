# @package _global_
# Nine times the tiles: 24 x 12 grid, 300 s, two fault-tolerant quads (paper "2Q 9x grid": 281 s)
defaults:
  - override /env: outdoor
name: grid9x
env:
  n_agents: 2
  tiles_long: 24
  tiles_wide: 12
  max_steps: 1500
  failure_prob: 0.5
trainer:
  max_updates: 50000   # after pre-training (paper recipe: 1000000)
