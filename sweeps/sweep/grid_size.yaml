# @package _global_
# Grid size study (paper Sec. 4): 16x8 and 24x12 tiles, each exported to results/NAME; the
# 8x4 point is results/outdoor2q (trained on its own: this sweep does not overwrite it).
#   python -m runway_rl.train -m +sweep=grid_size demos.margin=0.1   # as committed (teacher margin of its time)
# More seeds: add seed=0,1,2 'export=results/${name}/seed${seed}'
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      +experiment: grid4x,grid9x
export: results/${name}
