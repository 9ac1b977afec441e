"""Factories of a training run (as TorchRL's sota-implementations' ``utils.py``): the
networks and learner, the exploration policy, the replay, the demonstrations, and
``build_run`` that puts them together — fresh, or restored from the run's checkpoint."""

from __future__ import annotations

import dataclasses
import logging
import random
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from runway_rl.d4pg import (
    D4PGLearner,
    GaussianExploration,
    TransitionBuilder,
    make_critic,
    make_replay_buffer,
)
from runway_rl.demos import demonstration_transitions, make_demo_buffer
from runway_rl.envs import RunwayConfig, RunwayInspectionEnv
from runway_rl.training.artifacts import PolicyArtefact
from runway_rl.training.checkpoint import (
    load_checkpoint,
    load_counters,
    rng_state,
    save_checkpoint,
    set_rng_state,
)
from runway_rl.training.collector import n_workers
from runway_rl.training.devices import resolve_device
from runway_rl.training.run_state import RunState
from runway_rl.training.validate import support_bounds, validate_config

log = logging.getLogger("runway_rl.train")


@dataclass
class Run:
    """Everything a training run is made of (built fresh or restored from a checkpoint)."""

    cfg: DictConfig
    run_dir: Path
    env_cfg: RunwayConfig
    device: torch.device
    policy: PolicyArtefact
    actor: torch.nn.Module
    learner: D4PGLearner
    explore: GaussianExploration
    replay: object
    demos: object | None
    builder: TransitionBuilder
    state: RunState

    @property
    def counters(self) -> dict:
        return self.state.counters

    def checkpoint(self) -> None:
        """Write the run's checkpoint (networks, optimisers, replay, demos, state, RNG)."""
        self.state.counters["replay_size"] = len(self.replay)
        save_checkpoint(self.run_dir, {
            "learner": self.learner.state_dict(), "actor": self.actor.state_dict(),
            **self.state.state_dict(), "rng": rng_state(),
            "config": OmegaConf.to_container(self.cfg, resolve=True)},
            replay=self.replay if len(self.replay) else None, demos=self.demos)


def make_learner(cfg: DictConfig, env_cfg: RunwayConfig, device) -> tuple:
    """(actor, D4PGLearner) of ``cfg.algo`` (+ the BC settings of ``cfg.demos``)."""
    a, d = cfg.algo, cfg.demos
    proto = RunwayInspectionEnv(env_cfg, batch_size=1)
    actor = PolicyArtefact.of_config(cfg, env_cfg).build(final_init=a.final_init)
    critic = make_critic(proto.obs_dim, 2, n_atoms=a.n_atoms, hidden=tuple(a.hidden),
                         activation=a.activation, final_init=a.final_init,
                         layer_norm=a.critic_layer_norm)
    v_min, v_max = support_bounds(cfg, env_cfg)
    learner = D4PGLearner(
        actor, critic, v_min=v_min, v_max=v_max, n_atoms=a.n_atoms, lr_actor=a.lr_actor,
        lr_critic=a.lr_critic, target_eps=a.target_eps, device=device,
        lr_schedule=a.lr_schedule, lr_final=a.lr_final,
        lr_decay_updates=a.lr_decay_updates or cfg.trainer.max_updates,
        bc_weight=d.bc_weight, bc_weight_final=d.bc_weight_final,
        bc_anneal_updates=d.bc_anneal_updates, compile=a.compile, actor_warmup=a.actor_warmup,
        target_noise=a.target_noise, target_noise_clip=a.target_noise_clip,
        q_filter=d.q_filter)
    return actor, learner


def make_replay(cfg: DictConfig, run_dir: Path, resume: bool):
    r = cfg.replay
    return make_replay_buffer(capacity=r.capacity, batch_size=cfg.algo.batch_size,
                              prioritized=r.prioritized, alpha=r.alpha, beta=r.beta_start,
                              eps=r.eps, storage=r.storage,
                              scratch_dir=str(run_dir / "replay_scratch")
                              if r.storage == "memmap" else None,
                              clear_scratch=resume)  # a killed run's scratch is stale


def demonstrator_kwargs(d) -> dict:
    """Constructor arguments of the demonstrating guidance from the ``demos`` group (the
    planner's replanning mode, turn margin, fault tolerance, quad orders and axis hold; the
    rollout planner's base planner's margin, orders and axis hold; none for the others)."""
    if d.guidance == "rollout":  # its base planner replans every step and tolerates failures
        return {"margin": d.margin, "orders": d.orders, "axis_hold": d.axis_hold}
    return _planner_kwargs(d, d.replan) if d.guidance == "planner" else {}


def warm_teacher_kwargs(d) -> dict:
    """DAgger's warm-up teacher (``demos.dagger_warm_rounds``): the receding planner with the
    ``demos`` group's margin, fault tolerance, quad orders and axis hold."""
    return _planner_kwargs(d, "step")


def _planner_kwargs(d, replan: str) -> dict:
    return {"replan": replan, "margin": d.margin, "fault_tolerant": d.fault_tolerant,
            "orders": d.orders, "axis_hold": d.axis_hold}


def dagger_threads(cfg: DictConfig) -> int:
    """Torch threads of the DAgger fits: ``demos.dagger_threads``, or with 0 the cores
    the run computes on anyway, ``trainer.learner_threads`` + local workers × their
    threads (the synchronous collector's workers wait while DAgger runs, so their cores
    would idle; Ray workers run elsewhere and count nothing). The flights between the
    fits stay on ``trainer.learner_threads`` (``demos.dagger.dagger_pretrain``)."""
    if cfg.demos.dagger_threads > 0:
        return int(cfg.demos.dagger_threads)
    c = cfg.collector
    if c.backend != "local":
        return int(cfg.trainer.learner_threads)
    return int(cfg.trainer.learner_threads + n_workers(c.workers) * c.threads_per_worker)


def demos_env_config(env_cfg: RunwayConfig, d) -> RunwayConfig:
    """The task the demonstrator flies (demonstrations and DAgger rounds): the training
    task, with ``demos.failure_prob`` / ``demos.failure_window`` where they are set (a
    failure-intolerant teacher shows its clone what it does after a failure in a task
    trained without one)."""
    over = {k: d[k] for k in ("failure_prob", "failure_window") if d.get(k) is not None}
    return dataclasses.replace(env_cfg, **over) if over else env_cfg


def make_demos(cfg: DictConfig, env_cfg: RunwayConfig, builder: TransitionBuilder,
               size: int | None = None):
    """The demonstrations' buffer (None with ``demos.guidance=null``): flown now, or,
    with ``size`` (a resume), empty with room for the checkpoint's ``size`` items. A run
    resumed with demonstrations it did not have gets them flown then."""
    d = cfg.demos
    if d.guidance is None or (d.share <= 0 and d.pretrain_updates <= 0 and not size):
        return None  # no demonstrator, or nothing draws from its flights
    if size is not None:
        return make_demo_buffer(None, cfg.algo.batch_size, capacity=size)
    trans = demonstration_transitions(demos_env_config(env_cfg, d), d.guidance,
                                      worlds=d.worlds, steps=d.steps,
                                      seed=d.seed + cfg.seed, builder=builder,
                                      noise=d.noise, **demonstrator_kwargs(d))
    log.info("demonstrations: %s flew %d worlds x %d steps -> %d transitions",
             d.guidance, d.worlds, d.steps, trans.numel())
    return make_demo_buffer(trans, cfg.algo.batch_size)


def build_run(cfg: DictConfig, run_dir: Path, resume: bool = False) -> Run:
    """Networks, learner, exploration, replay, demonstrations and state; restored from
    ``run_dir``'s checkpoint when ``resume``."""
    env_cfg = validate_config(cfg)
    torch.set_num_threads(cfg.trainer.learner_threads)
    device = resolve_device(cfg.device)
    torch.manual_seed(cfg.seed)
    np.random.seed(cfg.seed)
    random.seed(cfg.seed)
    a = cfg.algo
    actor, learner = make_learner(cfg, env_cfg, device)
    spec = RunwayInspectionEnv(env_cfg, batch_size=1).agent_action_spec
    explore = GaussianExploration(actor, spec, sigma_scale=a.noise_scale, decay=a.noise_decay)
    builder = TransitionBuilder(gamma=a.gamma, n_steps=a.n_steps)
    replay = make_replay(cfg, run_dir, resume)
    policy = PolicyArtefact.of_config(cfg, env_cfg)
    if not resume:
        demos = make_demos(cfg, env_cfg, builder)
        state = RunState()
        state.counters["demos"] = 0 if demos is None else len(demos)
        return Run(cfg, Path(run_dir), env_cfg, device, policy, actor, learner, explore,
                   replay, demos, builder, state)
    saved = load_counters(run_dir).get("demos", 0)  # demonstrations in the checkpoint
    demos = make_demos(cfg, env_cfg, builder, size=saved or None)
    state = load_checkpoint(run_dir, replay=replay, demos=demos if saved else None)
    learner.load_state_dict(state["learner"])
    set_rng_state(state["rng"])
    run = Run(cfg, Path(run_dir), env_cfg, device, policy, actor, learner, explore, replay,
              demos, builder, RunState.from_state_dict(state))
    run.counters["demos"] = 0 if demos is None else len(demos)
    log.info("resumed %s at %s (replay %d)", run_dir, run.counters, len(replay))
    return run
