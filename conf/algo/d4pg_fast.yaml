# D4PG with the paper's networks, batch, N-step and soft update, plus two changes measured
# on indoor 1Q (benchmarks/RESULTS.md, "Training: indoor 1Q"): critic lr 3e-4 (paper 1e-4)
# and exploration noise decaying per episode of all worlds together (0.9997^episodes, sigma
# ~0.05 m/s^2 after ~9 k episodes; the paper's per-actor 0.99998 barely decays in a short run).
# algo=d4pg is the paper's Appendix A unchanged.
defaults:
  - d4pg
  - _self_
lr_critic: 3.0e-4
noise_decay: 0.9997
noise_episodes: total
