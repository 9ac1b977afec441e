"""Package names that load their module on first use (PEP 562), so that importing a
package (e.g. for its config) does not pull in torch and TorchRL."""

from __future__ import annotations

import importlib


def lazy_names(package: str, table: dict[str, str]):
    """A module-level ``__getattr__`` for ``package``: ``table[name]`` is the module that
    defines ``name``, imported when the name is first read."""

    def __getattr__(name: str):
        if name in table:
            return getattr(importlib.import_module(table[name]), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__


__all__ = ["lazy_names"]
