# @package _global_
# C-shaped area on the outdoor 8 x 4 grid, two fault-tolerant quads (paper "2Q C-shape": 27.6 s)
defaults:
  - override /env: outdoor
name: shape_c   # paper recipe (algo=d4pg demos=none): trainer.max_updates=300000
env:
  n_agents: 2
  shape: C
  failure_prob: 0.5
demos:
  orders: position   # the teacher and DAgger worlds of outdoor2q (RESULTS, session 8)
  margin: 0.3
  dagger_worlds: 1024
