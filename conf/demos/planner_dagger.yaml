# The default: the coverage planner, replanning every step (its command is a function of the
# state the policy observes), teaches the actor by DAgger before training (12 rounds of 256
# worlds), then its flights fill a quarter of every batch and anchor the actor by behaviour
# cloning (weight 10, every demonstration: the Q-filter of a young critic let the actor drift).
# The teacher turns 0.3 of a tile past the extreme tiles (the planner's own default is 0.1):
# replanning every step it flies faster so (indoor 1Q 12.1 s against 12.9 s on worlds the
# evaluation does not use) and its clone held 99.6 % / 12.8 s; outdoors 0.2 (experiments).
defaults:
  - planner
  - _self_
margin: 0.3
dagger_rounds: 12
share: 0.25
bc_weight: 10.0
q_filter: false
