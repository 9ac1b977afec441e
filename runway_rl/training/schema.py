"""Typed schema of the training configuration, registered in Hydra's ConfigStore.

`conf/config.yaml` starts its defaults list with ``base_train`` (this schema), so an
unknown key or a value of the wrong type fails at composition, naming the key.
Value ranges are checked by :func:`runway_rl.training.validate.validate_config`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf

from runway_rl.envs.config import RunwayConfig


@dataclass
class AlgoConfig:
    """D4PG hyper-parameters (paper Appendix A; authors' code values in comments)."""

    name: str = "d4pg"
    hidden: list[int] = field(default_factory=lambda: [400, 300])
    actor_hidden: list[int] | None = None  # the actor's own sizes; None: hidden
    activation: str = "relu"
    final_init: float | None = 3e-3  # output layers ~ U(±final_init) (DDPG paper); null: default
    n_atoms: int = 51
    v_min: float | None = None  # None: -v_margin
    v_max: float | None = None  # None: number of tiles of the area
    v_margin: float = 0.0  # support starts at -v_margin when v_min is None
    lr_actor: float = 1e-4
    lr_critic: float = 1e-4
    gamma: float = 0.99  # authors' code: 0.95 ** 0.5
    n_steps: int = 5  # authors' code: 2
    target_eps: float = 0.001  # soft target update factor per update
    batch_size: int = 256
    noise_scale: float = 1.0 / 3.0  # sigma = noise_scale · (a_max − a_min) · decay^episode
    noise_decay: float = 0.99998  # authors' code: 0.999986
    noise_episodes: str = "per_world"  # "per_world" (paper: per actor) | "total"
    critic_layer_norm: bool = False  # LayerNorm before every hidden activation of the critic
    lr_schedule: str = "constant"  # constant | linear | cosine (to lr_final × lr)
    lr_final: float = 0.1
    lr_decay_updates: int | None = None  # None: trainer.max_updates
    target_noise: float = 0.0  # TD3 target smoothing: std / a_max (0: off)
    target_noise_clip: float = 0.5  # noise clipped to ± this × a_max
    compile: bool = False  # torch.compile the loss (forward + backward)
    actor_warmup: int = 0  # first updates train the critic only (e.g. after pre-training)


@dataclass
class DemosConfig:
    """Demonstrations (DDPGfD / RLPD): a classical guidance flies before training, its
    transitions fill a replay the learner draws ``share`` of each batch from, and the
    actor clones it where the critic prefers it (Q-filter)."""

    guidance: str | None = None  # None: no demonstrations; planner | greedy | zigzag
    replan: str = "step"  # planner only: "step" (receding horizon) | "event"
    margin: float = 0.1  # planner only: fraction of a tile its turns go past the extreme tiles
    fault_tolerant: bool = True  # planner only: False = no new split after a failure, no helping
    failure_prob: float | None = None  # failures in the demonstrator's flights; None: as in training
    failure_window: float | None = None  # s; None: as in training
    orders: str = "all"  # planner only: quad orders along the stripes, "all" | "position"
    axis_hold: float = 0.0  # planner only: s the other advance axis must win by (CoveragePlanner)
    worlds: int = 256  # B worlds flown in parallel
    steps: int = 600  # world-steps per world (episodes restart as they finish)
    noise: float = 0.0  # Gaussian noise on the demonstrator's commands, std / a_max
    seed: int = 4242  # worlds of the demonstrations (offset by the run's seed)
    share: float = 0.25  # fraction of each batch drawn from the demonstrations
    share_final: float | None = None  # None: constant share; else linear anneal to it
    share_anneal_updates: int = 0  # updates over which share goes to share_final
    bc_weight: float = 1.0  # behaviour-cloning weight in the actor loss
    bc_weight_final: float | None = None  # None: constant
    bc_anneal_updates: int = 0
    q_filter: bool = True  # clone only where Q(s, a_demo) > Q(s, mu(s))
    pretrain_updates: int = 0  # updates on demonstrations alone before collection starts
    dagger_rounds: int = 0  # DAgger pre-training rounds of the actor (demos/dagger.py)
    dagger_warm_rounds: int = 0  # of dagger_rounds, the first taught by the planner (replan=step)
    dagger_keep_warm_pairs: bool = False  # the warm rounds' pairs stay in the dataset after them
    dagger_gain_weight: float = 0.0  # rollout labels that finish g steps sooner weigh 1 + w·min(g, 5)
    dagger_repeat_prob: float = 0.0  # per step and quad, the flights repeat its last command (DART)
    dagger_worlds: int = 256  # worlds flown per round
    dagger_fit_steps: int = 2000  # supervised steps per round
    dagger_batch: int = 512
    dagger_lr: float = 1e-3
    dagger_bf16: str = "auto"  # fit in bfloat16: auto (if the CPU has it natively) | on | off
    dagger_threads: int = 0  # torch threads of the DAgger fits; 0: the run's cores (build.py)
    # expert iteration after DAgger: the lookahead over the actor being fitted teaches it
    improve_rounds: int = 0  # rounds (0: none); the best on the eval.curve_seed worlds is kept
    improve_worlds: int = 64  # worlds flown per round
    improve_fit_steps: int = 500  # supervised steps per round
    improve_lr: float = 3e-5  # a small step: the labels move with the actor


@dataclass
class RayConfig:
    address: str | None = None  # None: start a local cluster; "auto" or "ray://host:port"
    num_cpus_per_worker: float = 1.0
    num_gpus_per_worker: float = 0.0


@dataclass
class CollectorConfig:
    backend: str = "local"  # local (multi-process) | ray
    workers: int = -1  # K worker processes; -1: cores − 1 (min 1)
    envs_per_worker: int = 64  # B worlds per worker
    frames_per_batch: int = 2048  # world-steps × agents per worker batch (multiple of B)
    threads_per_worker: int = 1
    sync: bool = True  # True: MultiSyncCollector (reproducible); False: MultiAsyncCollector
    init_random_frames: int = 0
    ray: RayConfig = field(default_factory=RayConfig)


@dataclass
class ReplayConfig:
    capacity: int = 1_000_000
    prioritized: bool = True
    alpha: float = 0.6
    beta_start: float = 0.4
    beta_end: float = 1.0
    eps: float = 1e-5
    storage: str = "tensor"  # tensor | memmap
    warmup: int = 10_000  # samples in the buffer before the first update


@dataclass
class WandbConfig:
    enabled: bool = True
    mode: str = "offline"  # offline | online | disabled
    project: str = "runway_rl"


@dataclass
class LoggerConfig:
    csv: bool = True
    tensorboard: bool = False
    wandb: WandbConfig = field(default_factory=WandbConfig)
    log_every: int = 200  # updates between scalar logs


@dataclass
class EvalConfig:
    every_updates: int = 2000
    n_worlds: int = 64
    seed: int = 12345
    dynamics: str = "dynamics"  # kinematics | dynamics
    failure: Any | None = "train"  # "train" (as in training) | null | [agent, time_s]
    final_n_worlds: int = 256
    target_policy: bool = True  # also evaluate the target (Polyak-averaged) actor
    curve_seed: int = 777  # worlds of the periodic evaluation (curves, best-policy selection)
    select: str = "best"  # exported policy: "best" periodic evaluation or "final" weights


@dataclass
class TrainerConfig:
    max_updates: int = 30_000
    updates_per_frame: float = 1.0 / 32.0  # gradient updates per stored transition
    checkpoint_every: int = 5000  # updates
    learner_threads: int = 1
    progress: bool = True
    max_frames: int = -1  # -1: unbounded (stop on max_updates)


@dataclass
class TrainConfig:
    env: RunwayConfig = field(default_factory=RunwayConfig)
    algo: AlgoConfig = field(default_factory=AlgoConfig)
    collector: CollectorConfig = field(default_factory=CollectorConfig)
    replay: ReplayConfig = field(default_factory=ReplayConfig)
    logger: LoggerConfig = field(default_factory=LoggerConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    trainer: TrainerConfig = field(default_factory=TrainerConfig)
    demos: DemosConfig = field(default_factory=DemosConfig)
    name: str = "indoor1q"
    seed: int = 0
    device: str = "auto"  # auto | cpu | cuda | cuda:N
    resume: str | None = None
    export: str | None = None  # copy the small artefacts here at the end (e.g. results/indoor1q)


REPO_DIR = Path(__file__).resolve().parents[2]  # conf/ and sweeps/ live here


def register_configs() -> None:
    """The schema as ``base_train`` (every CLI's schema extends it), and the resolvers of
    conf/: ``${runway_rl_dir:}``, the repository's directory, which puts ``sweeps/`` on
    config.yaml's search path by its absolute path (``-m +sweep=NAME`` from any working
    directory), ``${task_name:...}`` (``runway_rl.cli.task_name``), which names the
    output directories of evaluate and guide after a run's own task, and ``${new_dir:PATH}``
    (``runway_rl.output_dirs``): a directory no other process writes into."""
    from runway_rl.cli import task_name
    from runway_rl.output_dirs import new_dir

    ConfigStore.instance().store(name="base_train", node=TrainConfig)
    OmegaConf.register_new_resolver("runway_rl_dir", lambda: str(REPO_DIR), replace=True)
    OmegaConf.register_new_resolver("task_name", task_name, replace=True)
    OmegaConf.register_new_resolver("new_dir", new_dir, replace=True)


register_configs()
