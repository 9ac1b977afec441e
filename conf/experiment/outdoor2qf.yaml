# @package _global_
# Failure-intolerant model (paper "2QF"): trained without failures, evaluated with quad 0 failing at 20 s (paper: 0 % success)
# Periodic evaluation (and the exported best policy) use its own task, no failure; the final
# eval.json of every 2-quad run adds "dynamics_failure_20s" (quad 0 fails at 20 s).
defaults:
  - override /env: outdoor
name: outdoor2qf   # paper recipe (algo=d4pg demos=none): trainer.max_updates=300000
env:
  n_agents: 2
  failure_prob: 0.0
demos:
  orders: position   # the teacher of outdoor2q (RESULTS, session 8)
  margin: 0.3
