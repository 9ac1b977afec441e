# @package _global_
# Nine times the tiles: 24 x 12 grid, 300 s, two fault-tolerant quads (paper "2Q 9x grid": 281 s)
defaults:
  - override /env: outdoor
name: grid9x   # paper recipe (algo=d4pg demos=none): trainer.max_updates=1000000
env:
  n_agents: 2
  tiles_long: 24
  tiles_wide: 12
  max_steps: 1500
  failure_prob: 0.5
demos:
  dagger_worlds: 64   # its rounds fly up to 1500 steps: 64 worlds keep DAgger to ~35 min (as results/grid9x)
