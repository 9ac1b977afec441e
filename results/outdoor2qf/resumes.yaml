- at: '2026-12-13T21:58:33+00:00'
  updates: 43764
  changed:
    trainer.max_updates:
    - 300000
    - 240000
- at: '2026-12-13T22:43:07+00:00'
  updates: 127744
  changed:
    eval.failure:
    - - 0
      - 20.0
    - train
