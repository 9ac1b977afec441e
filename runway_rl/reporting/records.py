"""The one JSON writer of the project: eval.json, best.json, benchmark records.

Strict JSON: NaN and ±inf become ``null`` (an undefined statistic, e.g. no successful
episode), tensors and tuples become lists, anything else unknown its ``str``. Keys are
sorted, the file ends with a newline and is replaced atomically (write, then rename).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any


def jsonable(obj: Any) -> Any:
    """A copy of ``obj`` made of JSON types only (see module docstring)."""
    if isinstance(obj, bool) or obj is None or isinstance(obj, (int, str)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    tolist = getattr(obj, "tolist", None)  # torch tensors, numpy arrays and scalars
    if callable(tolist):
        return jsonable(tolist())
    return str(obj)


def write_json(path: str | Path, obj: Any) -> Path:
    """Write ``obj`` to ``path`` as strict JSON (parents created); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(jsonable(obj), indent=2, sort_keys=True, allow_nan=False) + "\n")
    os.replace(tmp, path)
    return path


def read_json(path: str | Path) -> Any:
    return json.loads(Path(path).read_text())


__all__ = ["jsonable", "read_json", "write_json"]
