"""Everything that turns results into something to read: numbers of the paper, JSON
records, tables, figures and animations. No training and no evaluation logic of its
own (missing baseline numbers are computed by ``training.loop.baseline_evaluation``).

* ``paper``      — the paper's Table 1 and reference points, which row a case compares with;
* ``records``    — the one JSON writer (strict: NaN → null);
* ``tables``     — the one table formatter (Markdown / CSV) and the rows of eval.md;
* ``table``      — CLI: Table 1 rebuilt from ``results/*/eval.json`` (``make table``);
* ``figures``    — CLI: learning curves, trajectory plots and the ablation studies'
  figures (``make figures``);
* ``animate``    — CLI: GIF of a flight (``make animation``);
* ``studies``    — which ``results/NAME`` each ablation study reads (grid size, delay,
  swarm size, shapes); ``grid_size``, ``delay``, ``swarm`` — their figures;
* ``baselines``  — planner / greedy / zigzag numbers beside a result (its eval.json, else
  computed on its worlds and cached outside results/);
* ``coverage_pattern`` — how a team shares the area (the swarms' degenerate-sweep check);
* ``record``, ``trajectories``, ``learning_curves``, ``animation``, ``smoothing``,
  ``save`` — the plotting pieces.
"""
