# The coverage planner, replanning every step (receding horizon: its command is a function of
# the state the policy observes), flies before training; see runway_rl/demos/.
guidance: planner
replan: step
