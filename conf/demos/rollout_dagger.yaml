# DAgger from the rollout planner (runway_rl/guidance/rollout.py): at every step it flies each of
# 1 + 8·Q candidate commands to the end in copies of the world, the receding planner after the
# candidate, and sends the one that finishes first: a better teacher than the planner itself
# (indoor 1Q, 64 worlds: 11.1 s against the planner's 11.7 s), at seconds per step where the
# planner takes milliseconds. So the first 12 rounds are the default recipe's (the receding
# planner teaches), and the rollout planner teaches the last 6, an actor that already flies the
# task (a fresh actor's 300-step failures would each be labelled by rollouts). Its flights also
# fill the demonstration replay, over fewer worlds and steps than the planner's.
defaults:
  - planner_dagger
  - _self_
guidance: rollout
dagger_rounds: 18
dagger_warm_rounds: 12
worlds: 64
steps: 60
