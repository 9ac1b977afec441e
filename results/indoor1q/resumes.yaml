- at: null
  updates: 45000
  changed:
    eval.select:
    - null
    - best
    eval.curve_seed:
    - null
    - 777
  note: recorded after the fact (session 3) from benchmarks/RESULTS.md; resumed on
    commit 1eb06bf, whose new eval.select / eval.curve_seed defaults applied
- at: null
  updates: 81165
  changed:
    trainer.max_updates:
    - 150000
    - 100000
    export:
    - null
    - results/indoor1q
  note: recorded after the fact (session 3) from benchmarks/RESULTS.md
