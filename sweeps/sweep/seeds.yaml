# @package _global_
# Seeds of one experiment: python -m runway_rl.train -m +sweep=seeds +experiment=outdoor1q
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      seed: 0,1,2,3,4
