# @package _global_
# Delay study, no action history in the observation: results/delay_d{D}_nohist
# (runway_rl/reporting/studies.py: delay_result)
env:
  action_history: false
name: delay_d${env.delay_steps}_nohist
export: results/${name}
