"""Scalar logging through TorchRL's loggers: CSV always, wandb (offline by default),
optionally TensorBoard. ``RunLogger.log(metrics, step)`` writes to all of them."""

from __future__ import annotations

import os
from pathlib import Path

from omegaconf import DictConfig, OmegaConf
from torchrl.record.loggers import CSVLogger


class RunLogger:
    """Fan-out of scalars to the configured TorchRL loggers of one run."""

    def __init__(self, cfg: DictConfig, run_dir: Path, exp_name: str, resume_id: str | None = None):
        self.loggers = []
        lc = cfg.logger
        if lc.csv:
            self.loggers.append(CSVLogger(exp_name=exp_name, log_dir=str(run_dir / "csv")))
        self.wandb_id = None
        if lc.wandb.enabled and lc.wandb.mode != "disabled":
            from torchrl.record.loggers.wandb import WandbLogger

            os.environ.setdefault("WANDB_MODE", lc.wandb.mode)
            os.environ.setdefault("WANDB_SILENT", "true")
            kw = {"id": resume_id, "resume": "allow"} if resume_id else {}
            wb = WandbLogger(exp_name=exp_name, offline=lc.wandb.mode == "offline",
                             save_dir=str(run_dir), project=lc.wandb.project,
                             config=OmegaConf.to_container(cfg, resolve=True), **kw)
            self.wandb_id = getattr(wb.experiment, "id", None)
            self.loggers.append(wb)
        if lc.tensorboard:
            from torchrl.record.loggers.tensorboard import TensorboardLogger

            self.loggers.append(TensorboardLogger(exp_name=exp_name, log_dir=str(run_dir / "tb")))

    def log(self, metrics: dict, step: int) -> None:
        for name, value in metrics.items():
            if value is None:
                continue
            for lg in self.loggers:
                lg.log_scalar(name, float(value), step=step)

    def close(self) -> None:
        for lg in self.loggers:
            exp = getattr(lg, "experiment", None)
            finish = getattr(exp, "finish", None)
            if callable(finish):
                finish()
