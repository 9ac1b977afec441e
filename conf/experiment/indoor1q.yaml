# @package _global_
# Indoor facility, one quadrotor (paper Table 1, "indoor 1Q": 14 s in simulation)
defaults:
  - override /env: indoor
name: indoor1q
