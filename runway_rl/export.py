"""Export a trained actor for the ground station.

    python -m runway_rl.export run=results/outdoor2q format=onnx    # -> outputs/export/…/actor.onnx
    python -m runway_rl.export run=results/outdoor2q out=/tmp/actor.onnx check=0

Writes the actor as an ONNX model, observation [N, O] -> acceleration [N, 2] m/s², with
the task in its metadata (``runtime.onnx_actor``), then checks that onnxruntime and torch
agree on ``check`` observations sampled from the dynamics env: max |a_onnx − a_torch| /
accel_max <= ``tolerance``, else exit 1. Fly it with
``python -m runway_rl.guide policy=onnx onnx_file=...`` (or ``run=RUN policy=onnx``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig

import runway_rl.runtime.cli_config  # noqa: F401 - registers the config schemas

FORMATS = ("onnx",)


def run(cfg: DictConfig) -> int:
    import torch

    from runway_rl.envs.runway_env import RunwayInspectionEnv
    from runway_rl.runtime.onnx_actor import (
        OnnxActor,
        export_onnx,
        max_action_gap,
        sample_observations,
    )
    from runway_rl.training.artifacts import load_policy

    torch.set_num_threads(int(cfg.threads))
    if cfg.format not in FORMATS:
        raise ValueError(f"format must be one of {list(FORMATS)} (got {cfg.format!r})")
    src = cfg.checkpoint or cfg.run
    if src is None:
        raise ValueError("export needs run=<run directory> or checkpoint=<policy file>")
    if cfg.check < 0 or not cfg.tolerance > 0:
        raise ValueError(f"check must be >= 0 and tolerance > 0 (got check={cfg.check}, "
                         f"tolerance={cfg.tolerance})")
    actor, env_cfg = load_policy(src)
    src = Path(src)
    out = Path(cfg.out) if cfg.out else _output_dir() / "actor.onnx"  # never into a run
    dim = RunwayInspectionEnv(env_cfg, batch_size=1).obs_dim
    data = export_onnx(actor, env_cfg, dim, out, opset=cfg.opset)
    print(f"wrote {out} ({len(data) / 1e6:.2f} MB, observation [N, {dim}] -> action [N, 2])")
    if cfg.check:
        obs = sample_observations(env_cfg, cfg.check, seed=0)
        gap = max_action_gap(actor, OnnxActor(data, threads=cfg.threads), obs)
        rel = gap / env_cfg.accel_max
        verdict = "ok" if rel <= cfg.tolerance else "FAILED"
        print(f"check on {obs.shape[0]} observations: max |a_onnx - a_torch| = {gap:.3g} m/s² "
              f"= {rel:.3g} of accel_max (tolerance {cfg.tolerance:g}): {verdict}")
        if rel > cfg.tolerance:
            return 1
    return 0


def _output_dir() -> Path:
    """Hydra's output directory of this call (outputs/export/DATE_TIME)."""
    try:
        from hydra.core.hydra_config import HydraConfig

        return Path(HydraConfig.get().runtime.output_dir)
    except ValueError:  # not under Hydra
        return Path("outputs") / "export"


@hydra.main(config_path="../conf", config_name="export", version_base=None)
def main(cfg: DictConfig) -> None:
    try:
        code = run(cfg)
    except (ValueError, FileNotFoundError, ImportError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        code = 2
    sys.exit(code)


if __name__ == "__main__":
    from runway_rl.cli import run_hydra

    run_hydra(main)  # a configuration error: one line on stderr, exit status 2
