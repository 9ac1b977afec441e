env:
  length: 124.0
  width: 12.5
  tiles_long: 8
  tiles_wide: 4
  shape: rect
  n_agents: 2
  dt: 0.2
  max_steps: 500
  accel_max: 2.5
  vel_max: 5.0
  delay_steps: 3
  action_history: true
  others_history: false
  dynamics: kinematics
  mass: 0.5
  k_i: 0.5
  zero_overspeed_command: true
  proximity_c1: 1.0
  proximity_c2: 4.3
  offrunway_penalty: 0.0
  failure_prob: 0.5
  failure_window: 30.0
  park_offset: 10.0
  init_extent: 0.6666666666666666
algo:
  name: d4pg
  hidden:
  - 400
  - 300
  actor_hidden:
  - 256
  - 256
  activation: relu
  final_init: 0.003
  n_atoms: 51
  v_min: null
  v_max: null
  v_margin: 0.0
  lr_actor: 1.0e-05
  lr_critic: 0.0003
  gamma: 0.99
  n_steps: 5
  target_eps: 0.001
  batch_size: 256
  noise_scale: 0.3333333333333333
  noise_decay: 0.9997
  noise_episodes: total
  critic_layer_norm: true
  lr_schedule: constant
  lr_final: 0.1
  lr_decay_updates: null
  target_noise: 0.0
  target_noise_clip: 0.5
  compile: false
  actor_warmup: 5000
collector:
  backend: local
  workers: -1
  envs_per_worker: 64
  frames_per_batch: 2048
  threads_per_worker: 1
  sync: true
  init_random_frames: 0
  ray:
    address: null
    num_cpus_per_worker: 1.0
    num_gpus_per_worker: 0.0
replay:
  capacity: 1000000
  prioritized: false
  alpha: 0.6
  beta_start: 0.4
  beta_end: 1.0
  eps: 1.0e-05
  storage: tensor
  warmup: 10000
logger:
  csv: true
  tensorboard: false
  wandb:
    enabled: true
    mode: offline
    project: runway_rl
  log_every: 200
eval:
  every_updates: 2000
  n_worlds: 64
  seed: 12345
  dynamics: dynamics
  failure: train
  final_n_worlds: 256
  target_policy: true
  curve_seed: 777
  select: best
trainer:
  max_updates: 5000
  updates_per_frame: 0.03125
  checkpoint_every: 5000
  learner_threads: 1
  progress: false
  max_frames: -1
demos:
  guidance: planner
  replan: step
  worlds: 256
  steps: 600
  noise: 0.0
  seed: 4242
  share: 0.25
  share_final: null
  share_anneal_updates: 0
  bc_weight: 10.0
  bc_weight_final: null
  bc_anneal_updates: 0
  q_filter: false
  pretrain_updates: 0
  dagger_rounds: 12
  dagger_worlds: 256
  dagger_fit_steps: 2000
  dagger_batch: 512
  dagger_lr: 0.001
  dagger_bf16: auto
name: outdoor2q
seed: 0
device: auto
resume: null
export: null
