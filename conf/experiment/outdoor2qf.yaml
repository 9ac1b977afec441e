# @package _global_
# Failure-intolerant model (paper "2QF"): trained without failures, evaluated with quad 0 failing at 20 s (paper: 0 % success)
# Periodic evaluation (and the exported best policy) use its own task, no failure; the final
# eval.json of every 2-quad run adds quad 0 failing at 20 s and at 10 s.
defaults:
  - override /env: outdoor
name: outdoor2qf   # paper recipe (algo=d4pg demos=none): trainer.max_updates=300000
env:
  n_agents: 2
  failure_prob: 0.0
demos:
  orders: position   # the teacher of outdoor2q (RESULTS, session 8)
  margin: 0.3
  # The teacher is failure-intolerant: it never splits the area anew after a failure, and the
  # working quad holds once its own region is done. Its flights (DAgger rounds, demonstrations)
  # draw failures as outdoor2q's training does, so that the clone learns what it does after
  # one; the D4PG fine-tuning and the evaluations without a failure have none. A clone of
  # outdoor2q's tolerant teacher never shown a failure finished 64.5 % of the flights with
  # quad 0 failing at 20 s and 11 % at 10 s; this one 53.5 % and 0 % (RESULTS, session 9).
  fault_tolerant: false
  failure_prob: 0.5
  failure_window: 30.0
  dagger_worlds: 1024   # as outdoor2q: 99.6 % / 23.3 s without a failure, against 98.0 % / 28.1 s with 256
