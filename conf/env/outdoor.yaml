# Outdoor runway (paper Sec. 4): 124 m x 12.5 m, 8 x 4 tiles, ±2.5 m/s², ±5 m/s, 500 steps (100 s)
defaults:
  - indoor
  - _self_
length: 124.0
width: 12.5
max_steps: 500
accel_max: 2.5
vel_max: 5.0
proximity_c2: 4.3   # paper; the authors' code ships 2.15
park_offset: 10.0
