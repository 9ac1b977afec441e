# @package _global_
# Four times the tiles: 16 x 8 grid, 200 s, two fault-tolerant quads (paper "2Q 4x grid": 157 s)
defaults:
  - override /env: outdoor
name: grid4x   # paper recipe (algo=d4pg demos=none): trainer.max_updates=600000
env:
  n_agents: 2
  tiles_long: 16
  tiles_wide: 8
  max_steps: 1000
  failure_prob: 0.5
