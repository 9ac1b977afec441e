# @package _global_
# Outdoor runway, one quadrotor (paper Table 1 "outdoor 1Q": 63.6 s in simulation)
defaults:
  - override /env: outdoor
name: outdoor1q
demos:
  margin: 0.2   # the DAgger teacher's turn margin: 0.2 is best outdoors (RESULTS, session 6)
trainer:
  max_updates: 20000   # after pre-training (paper recipe: 200000)
