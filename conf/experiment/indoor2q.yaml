# @package _global_
# Indoor facility, two quadrotors, no failures (paper Table 1 "indoor 2QN": 11 s in simulation)
defaults:
  - override /env: indoor
name: indoor2q   # paper recipe (algo=d4pg demos=none): trainer.max_updates=150000
env:
  n_agents: 2
  # Each quad also observes the other's last D commands: indoors 0.6 s of pending commands
  # move a quad about a tile, and the planner's split of the area (what DAgger imitates)
  # depends on where both quads will be. Measured: 12.6 s against 15.0 s without (RESULTS).
  others_history: true
demos:
  # The teacher keeps the quads' order along the stripes: replanning every step over every
  # order, it swapped the quads' regions back and forth (8.1 s; kept order 6.9 s, 64 worlds
  # of seed 999) and its clone flew 11.5 s; with the kept order 7.8 s (RESULTS, session 8).
  orders: position
  margin: 0.3   # the DAgger teacher's turn margin: 0.3 is best with the kept order
  # and keeps the area's advance axis unless the other is 1 s faster: near-equal estimates
  # switched it in 3.5 % of the steps (0 with the hold, the teacher as fast)
  axis_hold: 1.0
  # twice the default DAgger worlds per round: 11.5 / 11.7 s against 12.6 / 12.5 s with 256
  # (seeds 0 / 1; RESULTS, "Outdoor 2Q: 512 DAgger worlds")
  dagger_worlds: 512
