# @package _global_
# Grid size study (paper Sec. 4): 8x4, 16x8, 24x12 tiles, each exported to results/NAME.
#   python -m runway_rl.train -m +sweep=grid_size
# More seeds: add seed=0,1,2 'export=results/${name}/seed${seed}'
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      +experiment: outdoor2q,grid4x,grid9x
export: results/${name}
