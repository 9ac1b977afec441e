# D4PG that fine-tunes a pre-trained actor (the default with demos=planner_dagger), measured on
# indoor 1Q (benchmarks/RESULTS.md, "Training recipe"): d4pg_fast plus LayerNorm in the critic,
# 5000 critic-only updates first (the critic learns the pre-trained actor's value before its
# gradient moves the actor) and a 10x smaller actor learning rate (Adam's steps of 1e-4 undid a
# 97 % policy within 1000 updates of a young critic's gradient).
defaults:
  - d4pg_fast
  - _self_
critic_layer_norm: true
actor_warmup: 5000
lr_actor: 1.0e-5
# the actor is wider and deeper than the critic: DAgger's cloning of the planner reached 98 % /
# 13.4 s with 512-512-512 against 91-94 % / 15.3 s with the paper's 400-300 (indoor 1Q)
actor_hidden: [512, 512, 512]
