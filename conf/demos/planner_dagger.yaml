# The default: the coverage planner, replanning every step (its command is a function of the
# state the policy observes), teaches the actor by DAgger before training (12 rounds of 256
# worlds), then its flights fill a quarter of every batch and anchor the actor by behaviour
# cloning (weight 10, every demonstration: the Q-filter of a young critic let the actor drift).
defaults:
  - planner
  - _self_
dagger_rounds: 12
share: 0.25
bc_weight: 10.0
q_filter: false
