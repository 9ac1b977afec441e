- at: '2026-12-13T21:58:33+00:00'
  updates: 43438
  changed:
    trainer.max_updates:
    - 300000
    - 240000
