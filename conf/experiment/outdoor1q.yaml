# @package _global_
# Outdoor runway, one quadrotor (paper Table 1 "outdoor 1Q": 63.6 s in simulation)
defaults:
  - override /env: outdoor
name: outdoor1q
trainer:
  max_updates: 20000   # after pre-training (paper recipe: 200000)
