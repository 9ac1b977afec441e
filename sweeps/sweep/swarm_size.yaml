# @package _global_
# Swarm size (paper Sec. 4): 3, 5, 8, 12 quads on the outdoor runway, each exported to
# results/NAME (Q = 2 is results/outdoor2qn or outdoor2q).
#   python -m runway_rl.train -m +sweep=swarm_size
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      +experiment: swarm3,swarm5,swarm8,swarm12
export: results/${name}
