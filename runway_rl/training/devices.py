"""Device selection: ``device=auto|cpu|cuda|cuda:N``. Never falls back silently."""

from __future__ import annotations

import torch


class DeviceUnavailable(RuntimeError):
    """``device=`` names a device this machine does not have (a configuration error)."""


def resolve_device(name: str) -> torch.device:
    """``auto`` picks CUDA when available, else CPU; an explicit ``cuda`` that is not
    available raises instead of running on the CPU."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    dev = torch.device(name)
    if dev.type == "cuda":
        if not torch.cuda.is_available():
            raise DeviceUnavailable(f"device={name!r} was requested but CUDA is not available "
                               "on this machine (use device=cpu or device=auto)")
        if dev.index is not None and dev.index >= torch.cuda.device_count():
            raise DeviceUnavailable(f"device={name!r}: only {torch.cuda.device_count()} CUDA "
                               "device(s) present")
    return dev
