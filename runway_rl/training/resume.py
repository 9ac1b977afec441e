"""Where a run writes, and how ``resume=RUN_DIR`` picks up a killed run.

A new run writes into Hydra's output dir and saves its resolved config there as
``config.yaml``. ``resume=RUN_DIR`` reloads that config, applies the command line's
other overrides on top (e.g. a larger ``trainer.max_updates``), checks that a complete
checkpoint exists *before* anything is written, and continues in the same directory.
When the overrides change the config, the validated result replaces ``config.yaml`` (so
the run dir, and what ``export=`` copies, says what the run trained with) and the change
is appended to ``resumes.yaml`` (time, updates at the checkpoint, {key: [old, new]}).
"""

from __future__ import annotations

import os
from datetime import datetime, timezone
from pathlib import Path

import yaml
from omegaconf import DictConfig, OmegaConf, open_dict

from runway_rl.training.checkpoint_marker import CheckpointError, find_checkpoint, load_counters

CONFIG_FILE = "config.yaml"
RESUMES_FILE = "resumes.yaml"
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
        changed = _changes(saved, merged)
        if changed:
            from runway_rl.training.validate import validate_config

            validate_config(merged)  # a bad override must never reach the run's config.yaml
            _record_resume(path, merged, changed)
        with open_dict(merged):
            merged.resume = str(path)
        return merged, path, True
    from runway_rl.training.validate import validate_config

    validate_config(cfg)  # a bad value stops here, before a run directory is written
    run_dir = Path(run_dir) if run_dir is not None else _output_dir()
    run_dir.mkdir(parents=True, exist_ok=True)
    if (run_dir / "checkpoints").exists():
        raise CheckpointError(f"{run_dir} already holds a run; use resume={run_dir} "
                              "to continue it (nothing was overwritten)")
    OmegaConf.save(cfg, run_dir / CONFIG_FILE, resolve=True)
    return cfg, run_dir, False


def _flat(cfg) -> dict:
    return dict(_walk(OmegaConf.to_container(cfg, resolve=True)))


def _walk(node, prefix=""):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _walk(v, f"{prefix}{k}.")
    else:
        yield prefix[:-1], node


def _changes(saved: DictConfig, merged: DictConfig) -> dict:
    """{dotted key: [saved value, new value]} for every key the resume changes."""
    old, new = _flat(saved), _flat(merged)
    return {k: [old.get(k), v] for k, v in new.items()
            if k != "resume" and old.get(k) != v}


def _record_resume(run_dir: Path, merged: DictConfig, changed: dict) -> None:
    """Write the new config.yaml atomically and log the change in resumes.yaml."""
    to_save = merged.copy()
    with open_dict(to_save):
        to_save.resume = None
    tmp = run_dir / (CONFIG_FILE + ".tmp")
    OmegaConf.save(to_save, tmp, resolve=True)
    os.replace(tmp, run_dir / CONFIG_FILE)
    entry = {"at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
             "updates": load_counters(run_dir).get("updates"), "changed": changed}
    with open(run_dir / RESUMES_FILE, "a") as fh:
        yaml.safe_dump([entry], fh, sort_keys=False)
