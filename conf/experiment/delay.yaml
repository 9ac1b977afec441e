# @package _global_
# Delay study base (paper Sec. 2.2): indoor 1Q; sweep env.delay_steps=0,1,3,5 and env.action_history=true,false
defaults:
  - override /env: indoor
name: delay_d${env.delay_steps}_h${env.action_history}
