defaults:
  - prioritized
  - _self_
prioritized: false
