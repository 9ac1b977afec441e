- at: null
  updates: 64232
  changed:
    trainer.max_updates:
    - 100000
    - 150000
    export:
    - null
    - results/indoor2q
  note: recorded after the fact (session 3) from benchmarks/RESULTS.md
