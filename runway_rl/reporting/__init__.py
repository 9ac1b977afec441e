"""Everything that turns results into something to read: numbers of the paper, JSON
records, tables, figures and animations. No training, no evaluation logic.

* ``paper``      — the paper's Table 1 and reference points, which row a case compares with;
* ``records``    — the one JSON writer (strict: NaN → null);
* ``tables``     — the one table formatter (Markdown / CSV) and the rows of eval.md;
* ``table``      — CLI: Table 1 rebuilt from ``results/*/eval.json`` (``make table``);
* ``figures``    — CLI: learning curves and trajectory plots (``make figures``);
* ``animate``    — CLI: GIF of a flight (``make animation``);
* ``record``, ``trajectories``, ``learning_curves``, ``animation``, ``smoothing``,
  ``save`` — the plotting pieces.
"""
