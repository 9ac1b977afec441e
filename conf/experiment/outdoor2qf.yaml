# @package _global_
# Failure-intolerant model (paper "2QF"): trained without failures, evaluated with quad 0 failing at 20 s (paper: 0 % success)
defaults:
  - override /env: outdoor
name: outdoor2qf
env:
  n_agents: 2
  failure_prob: 0.0
eval:
  failure: [0, 20.0]
trainer:
  max_updates: 300000
