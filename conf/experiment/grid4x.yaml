# @package _global_
# Four times the tiles: 16 x 8 grid, 200 s, two fault-tolerant quads (paper "2Q 4x grid": 157 s)
defaults:
  - override /env: outdoor
name: grid4x   # paper recipe (algo=d4pg demos=none): trainer.max_updates=600000
env:
  n_agents: 2
  tiles_long: 16
  tiles_wide: 8
  max_steps: 1000
  failure_prob: 0.5
demos:
  orders: position   # the teacher of outdoor2q: the quads keep their order along the stripes
  margin: 0.3
  # three times the default fit per round: the 142-input observation underfits at 2000 steps
  # (loss 0.027 against 0.058 on round 0's flights); its clone finishes 56.6 % of the flights
  # against 14.5 % (RESULTS, "Grid size", session 12; one seed)
  dagger_fit_steps: 6000
  # 18 rounds instead of 12: the actor-alone rounds were still climbing at round 11; with 18
  # the policy finishes 74.2 % of the 256 worlds (74.7 s) against 56.6 % (94.8 s), 44.1 %
  # against 30.5 % with random failures (RESULTS, "Grid size", session 13; seed 1 of the
  # 18-round command, session 14: 72.3 % / 76.6 s, 40.6 %)
  dagger_rounds: 18
