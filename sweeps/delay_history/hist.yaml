# @package _global_
# Delay study, action history in the observation: results/delay_d{D}_hist
# (runway_rl/reporting/studies.py: delay_result)
env:
  action_history: true
name: delay_d${env.delay_steps}_hist
export: results/${name}
