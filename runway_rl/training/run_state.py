"""`RunState`: the progress of one training run that a checkpoint saves besides the
networks, optimisers and replay: counters, training clock, update credit, curve."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

COUNTERS = ("updates", "frames", "transitions", "episodes", "batches", "replay_size", "demos",
            "pretrained")


def _zero_counters() -> dict:
    return {**dict.fromkeys(COUNTERS, 0), "wall_s": 0.0}


@dataclass
class RunState:
    """Counters (frames = world-steps, transitions = stored agent-steps, updates, …),
    ``wall_s`` (s of training, evaluations excluded only before the first batch), the
    fractional update ``credit`` not yet spent, the learning ``curve`` (one row per
    periodic evaluation) and the wandb run id (to resume its logging)."""

    counters: dict = field(default_factory=_zero_counters)
    credit: float = 0.0
    curve: list = field(default_factory=list)
    wandb_id: str | None = None
    pretraining: list = field(default_factory=list)  # one dict per DAgger round
    _clock: tuple[float, float] | None = field(default=None, repr=False)

    def start_clock(self) -> None:
        """Training time runs from now on, continuing ``wall_s``."""
        self._clock = (time.perf_counter(), self.counters["wall_s"])

    def tick(self) -> float:
        """Bring ``wall_s`` up to date; returns it (s)."""
        if self._clock is not None:
            t0, wall0 = self._clock
            self.counters["wall_s"] = wall0 + time.perf_counter() - t0
        return self.counters["wall_s"]

    def add_batch(self, frames: int, transitions: int, episodes: int) -> None:
        c = self.counters
        c["batches"] += 1
        c["frames"] += frames
        c["transitions"] += transitions
        c["episodes"] += episodes

    def state_dict(self) -> dict[str, Any]:
        self.tick()
        return {"counters": dict(self.counters), "credit": self.credit,
                "curve": list(self.curve), "wandb_id": self.wandb_id,
                "pretraining": list(self.pretraining)}

    @classmethod
    def from_state_dict(cls, state: dict[str, Any]) -> RunState:
        counters = {**_zero_counters(), **state["counters"]}
        return cls(counters, float(state.get("credit", 0.0)), list(state.get("curve", [])),
                   state.get("wandb_id"), list(state.get("pretraining", [])))
