# @package _global_
# Outdoor runway, one quadrotor (paper Table 1 "outdoor 1Q": 63.6 s in simulation)
defaults:
  - override /env: outdoor
name: outdoor1q   # paper recipe (algo=d4pg demos=none): trainer.max_updates=200000
demos:
  margin: 0.2   # the DAgger teacher's turn margin: 0.2 is best outdoors (RESULTS, session 6)
