# @package _global_
# Outdoor runway, two quads, fault-tolerant: one fails in 50 % of episodes in the first 30 s (Table 1 "2Q": 44.7 s)
defaults:
  - override /env: outdoor
name: outdoor2q   # paper recipe (algo=d4pg demos=none): trainer.max_updates=300000
env:
  n_agents: 2
  failure_prob: 0.5
  failure_window: 30.0
demos:
  # The teacher keeps the quads' order along the stripes (no region swaps when it replans
  # every step): its clone flies 21.2 s, 24.4 s with quad 0 failing at 20 s, against 24.4 /
  # 30.4 s over every order (RESULTS, session 8); margin 0.3 is best with the kept order.
  orders: position
  margin: 0.3
  # four times the default DAgger worlds per round: with a failure at 20 s 99.2 % of the flights
  # finish in 29.5-30.4 s, against 93-95 % in 34-38 s with 256 (two seeds each; RESULTS,
  # "Outdoor 2Q: more DAgger worlds")
  dagger_worlds: 1024
