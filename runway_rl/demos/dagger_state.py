"""`DaggerState`: DAgger's progress on disk, one round at a time, so that a stopped run's
pre-training resumes after its last completed round instead of starting again.

Layout of ``state_dir`` (the train loop uses ``<run>/checkpoints/dagger/``):

    round_00.pt, round_01.pt, ...   the pairs each round added (observations in the
                                    dataset's dtype, labels float32 m/s², the labels'
                                    gains in steps), written once
    state.pt                        after round r's fit: r, the actor's MLP, Adam, the
                                    lr schedule, the sampling generator, the best actor
                                    so far, the history, the settings (atomic replace)

``state.pt`` is written after the round's pairs, so every round it names is on disk. A
resume checks the settings (rounds, worlds, fit steps, batch, lr, seed, bf16, teacher and
its options, the task): where they differ it starts again (logged) rather than mix two
schedules. Resumed, the rounds produce the same actor to the bit as an uninterrupted
run (tested): a round interrupted in its flights or its fit is flown again from the state
before it.
"""

from __future__ import annotations

import logging
import os
import shutil
from pathlib import Path
from typing import Any

import torch

log = logging.getLogger("runway_rl.demos")
STATE_FILE = "state.pt"


class DaggerState:
    """Round-by-round persistence of ``dagger_pretrain`` in ``state_dir`` (see module)."""

    def __init__(self, state_dir: str | Path, settings: dict[str, Any]):
        self.dir = Path(state_dir)
        self.settings = settings

    def load(self) -> dict[str, Any] | None:
        """The saved state with the pairs of its rounds (``"pairs"``: [(obs, labels,
        gains), ...]),
        or None: nothing saved, or saved with other settings (then removed)."""
        path = self.dir / STATE_FILE
        if not path.exists():
            return None
        state = torch.load(path, weights_only=False)
        saved = state.get("settings", {})
        if saved != self.settings:
            changed = sorted(k for k in saved.keys() | self.settings.keys()
                             if saved.get(k) != self.settings.get(k))
            log.warning("DAgger: the saved rounds in %s were made with other settings (%s): "
                        "starting again", self.dir, ", ".join(changed))
            self.clear()
            return None
        state["pairs"] = [self._read_round(r) for r in range(state["round"] + 1)]
        return state

    def save_round(self, r: int, obs: torch.Tensor, labels: torch.Tensor,
                   gains: torch.Tensor | None = None) -> None:
        """The pairs round r added (before its ``save_state``); gains [n] steps (None: 0)."""
        self.dir.mkdir(parents=True, exist_ok=True)
        g = torch.zeros(obs.shape[0]) if gains is None else gains
        _atomic_save({"obs": obs, "labels": labels, "gains": g}, self.dir / f"round_{r:02d}.pt")

    def save_state(self, state: dict[str, Any]) -> None:
        """Everything but the pairs, after round ``state["round"]``'s fit."""
        self.dir.mkdir(parents=True, exist_ok=True)
        _atomic_save({**state, "settings": self.settings}, self.dir / STATE_FILE)

    def clear(self) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)

    def _read_round(self, r: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        path = self.dir / f"round_{r:02d}.pt"
        if not path.exists():
            raise FileNotFoundError(f"DAgger state {self.dir} names round {r} but {path.name} "
                                    f"is missing: delete {self.dir} to pre-train again")
        d = torch.load(path, weights_only=True)
        return d["obs"], d["labels"], d.get("gains", torch.zeros(d["obs"].shape[0]))


def _atomic_save(obj: Any, path: Path) -> None:
    tmp = path.with_suffix(".tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)
