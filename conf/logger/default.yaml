# CSV always; wandb offline by default (no account, no network): logger.wandb.mode=online to sync
csv: true
tensorboard: false
wandb:
  enabled: true
  mode: offline
  project: runway_rl
log_every: 200
