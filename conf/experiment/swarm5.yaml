# @package _global_
# Swarm of 5 quads on the outdoor runway, no failures, c2 = 1.08 m (paper Sec. 4, swarms)
defaults:
  - override /env: outdoor
name: swarm5   # paper recipe (algo=d4pg demos=none): trainer.max_updates=300000
env:
  n_agents: 5
  proximity_c2: 1.08
demos:
  orders: position   # the teacher of outdoor2q: the quads keep their order along the stripes
  margin: 0.3
