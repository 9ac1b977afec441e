# @package _global_
# Fault tolerance (paper Sec. 2.2.4): 2Q (trained with failures) vs 2QF (without), both evaluated with quad 0 failing at 20 s.
#   python -m runway_rl.train -m +sweep=fault_tolerance
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      +experiment: outdoor2q,outdoor2qf
      eval.failure: "[0,20.0]"
      seed: 0,1,2
