"""Where a run writes, and how ``resume=RUN_DIR`` picks up a killed run.

A new run writes into Hydra's output dir and saves its resolved config there as
``config.yaml``. ``resume=RUN_DIR`` reloads that config, applies the command line's
other overrides on top (e.g. a larger ``trainer.max_updates``), checks that a complete
checkpoint exists *before* anything is written, and continues in the same directory.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig, OmegaConf, open_dict

from runway_rl.training.checkpoint import CheckpointError, find_checkpoint

CONFIG_FILE = "config.yaml"
_NOT_CARRIED = ("resume", "+experiment", "experiment", "hydra.")


def _task_overrides() -> list[str]:
    try:
        from hydra.core.hydra_config import HydraConfig

        return list(HydraConfig.get().overrides.task)
    except Exception:  # noqa: BLE001 - not running under Hydra
        return []


def _output_dir() -> Path:
    try:
        from hydra.core.hydra_config import HydraConfig

        return Path(HydraConfig.get().runtime.output_dir)
    except Exception:  # noqa: BLE001
        return Path("outputs") / "run"


def prepare_run(cfg: DictConfig, overrides: list[str] | None = None,
                run_dir: Path | None = None) -> tuple[DictConfig, Path, bool]:
    """Return (config to train with, run dir, whether this resumes a checkpoint)."""
    if cfg.resume:
        path = Path(cfg.resume)
        if not (path / CONFIG_FILE).is_file():
            raise CheckpointError(f"resume={cfg.resume}: not a run directory "
                                  f"(no {CONFIG_FILE} in {path})")
        find_checkpoint(path)  # raises before anything is written
        saved = OmegaConf.load(path / CONFIG_FILE)
        overrides = _task_overrides() if overrides is None else overrides
        kept = [o for o in overrides if not o.lstrip("~+").startswith(_NOT_CARRIED)]
        merged = OmegaConf.merge(cfg, saved, OmegaConf.from_dotlist(kept))
        with open_dict(merged):
            merged.resume = str(path)
        return merged, path, True
    run_dir = Path(run_dir) if run_dir is not None else _output_dir()
    run_dir.mkdir(parents=True, exist_ok=True)
    if (run_dir / "checkpoints").exists():
        raise CheckpointError(f"{run_dir} already holds a run; use resume={run_dir} "
                              "to continue it (nothing was overwritten)")
    OmegaConf.save(cfg, run_dir / CONFIG_FILE, resolve=True)
    return cfg, run_dir, False
