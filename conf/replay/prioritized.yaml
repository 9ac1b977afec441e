capacity: 1000000
prioritized: true
alpha: 0.6
beta_start: 0.4
beta_end: 1.0
eps: 1.0e-5
storage: tensor
warmup: 10000
