# @package _global_
# Shapes and penalty (paper Table 1): C- and L-shaped areas and the off-runway penalty
# (2QEP), two fault-tolerant quads each, exported to results/NAME.
#   python -m runway_rl.train -m +sweep=shapes
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      +experiment: shape_c,shape_l,outdoor2qep
export: results/${name}
