# Training configuration. Every key is a Hydra override:
#   python -m runway_rl.train +experiment=outdoor2q seed=3 collector.workers=4
defaults:
  - base_train          # typed schema (runway_rl/training/schema.py)
  - env: indoor
  - algo: d4pg_finetune # D4PG fine-tuning a pre-trained actor (algo=d4pg: the paper's; d4pg_fast: before)
  - collector: local
  - replay: uniform     # the authors' code default (replay=prioritized for PER)
  - logger: default
  - eval: default
  - demos: planner_dagger  # DAgger from the planner, then its flights in the batches (none: plain RL)
  - _self_

name: indoor1q
seed: 0
device: auto
resume: null
export: null        # e.g. export=results/indoor1q: copy policy, config, eval.json, curve there

trainer:
  # D4PG updates after the pre-training (paper recipe: 100000). 5000 = algo.actor_warmup: the
  # critic learns the DAgger actor's value and the actor is exported as DAgger left it
  # (fine-tuning past it never improved it: RESULTS, "Training recipe"); raise it to fine-tune.
  max_updates: 5000
  updates_per_frame: 0.03125   # 1 update per 32 stored transitions
  checkpoint_every: 5000
  learner_threads: 1
  progress: true
  max_frames: -1

hydra:
  searchpath:
    - file://${runway_rl_dir:}/sweeps   # multirun definitions: +sweep=NAME (from any directory)
  run:
    dir: ${new_dir:'outputs/${name}/${now:%Y-%m-%d_%H-%M-%S}'}  # a fresh directory (runway_rl/output_dirs.py)
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${name}_${hydra.job.num}
  job:
    chdir: false
