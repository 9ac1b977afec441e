# @package _global_
# Grid size study (paper Sec. 4): 8x4, 16x8, 24x12 tiles, three seeds.
#   python -m runway_rl.train -m +sweep=grid_size
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      +experiment: outdoor2q,grid4x,grid9x
      seed: 0,1,2
