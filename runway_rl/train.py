"""Train D4PG guidance: ``python -m runway_rl.train [+experiment=NAME] [key=value ...]``.

The loop, top to bottom: collect a batch with K worker processes → n-step per-agent
transitions → replay → gradient updates (D4PG, shared actor and critic) → push weights
to the workers → evaluate in the dynamics env every ``eval.every_updates`` → log →
checkpoint every ``trainer.checkpoint_every``. ``resume=RUN_DIR`` continues a killed run.
With ``eval.select=best`` the exported policy is the best periodic evaluation's
(``training/best_policy.py``); eval.json also holds the last weights' results.
"""

from __future__ import annotations

import logging
import math
import random
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path

import hydra
import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from runway_rl.d4pg import (D4PGLearner, GaussianExploration, TransitionBuilder, make_actor,
                            make_critic, make_replay_buffer, set_beta)
from runway_rl.envs import RunwayConfig, RunwayInspectionEnv
from runway_rl.evaluation.harness import evaluate
from runway_rl.training import artifacts, schema  # noqa: F401  (schema registers base_train)
from runway_rl.training.best_policy import BestPolicy
from runway_rl.training.checkpoint import load_checkpoint, rng_state, save_checkpoint, set_rng_state
from runway_rl.training.collector import (dead_workers, default_workers, make_collector,
                                          shutdown_collector)
from runway_rl.training.devices import resolve_device
from runway_rl.training.interrupt import GracefulStop, StopRequested, workers_ignore_sigint
from runway_rl.training.loggers import RunLogger
from runway_rl.training.resume import prepare_run
from runway_rl.training.validate import eval_failure, support_bounds, validate_config

log = logging.getLogger("runway_rl.train")
CONF_DIR = str(Path(__file__).resolve().parents[1] / "conf")  # the repo's conf/


def run_evaluation(actor, env_cfg: RunwayConfig, cfg: DictConfig, n_worlds: int,
                   dynamics: str | None = None, failure="cfg", seed: int | None = None) -> dict:
    """Deterministic evaluation of ``actor`` on fixed seeded worlds (default ``eval.seed``)."""
    failure = eval_failure(cfg, env_cfg) if failure == "cfg" else failure
    return evaluate(env_cfg, actor, n_worlds=n_worlds,
                    seed=cfg.eval.seed if seed is None else seed,
                    dynamics=dynamics or cfg.eval.dynamics, failure=failure)


def final_evaluation(actor, env_cfg: RunwayConfig, cfg: DictConfig) -> dict:
    """The eval.json of a run, keyed as ``python -m runway_rl.evaluate`` keys its results:
    kinematics and dynamics without failures, with random failures as in training when
    the task has them, and for Q > 1 with quad 0 failing at 20 s (the paper's flights)."""
    from runway_rl.evaluate import mode_key

    n = cfg.eval.final_n_worlds
    cases = [(m, None) for m in ("kinematics", "dynamics")]
    if env_cfg.n_agents > 1 and env_cfg.failure_prob > 0:
        cases += [(m, "random") for m in ("kinematics", "dynamics")]
    if env_cfg.n_agents > 1:
        cases.append(("dynamics", (0, 20.0)))
    return {mode_key(m, f): run_evaluation(actor, env_cfg, cfg, n, m, f) for m, f in cases}


@dataclass
class Components:
    """Everything a training run is made of (built fresh or restored from a checkpoint)."""

    env_cfg: RunwayConfig
    device: torch.device
    actor: object
    learner: D4PGLearner
    explore: GaussianExploration
    replay: object
    builder: TransitionBuilder
    counters: dict
    credit: float = 0.0
    curve: list = field(default_factory=list)
    wandb_id: str | None = None


class CollectorFailure(RuntimeError):
    """A collector worker died; the run stopped after writing a checkpoint."""


def build_components(cfg: DictConfig, run_dir: Path, resume: bool = False) -> Components:
    """Networks, learner, exploration, replay and counters; restored when ``resume``."""
    env_cfg = validate_config(cfg)
    torch.set_num_threads(cfg.trainer.learner_threads)
    device = resolve_device(cfg.device)
    torch.manual_seed(cfg.seed)
    np.random.seed(cfg.seed)
    random.seed(cfg.seed)
    a, r = cfg.algo, cfg.replay
    proto = RunwayInspectionEnv(env_cfg, batch_size=1)
    actor = make_actor(proto.obs_dim, proto.agent_action_spec, hidden=tuple(a.hidden),
                       activation=a.activation, final_init=a.final_init)
    critic = make_critic(proto.obs_dim, 2, n_atoms=a.n_atoms, hidden=tuple(a.hidden),
                         activation=a.activation, final_init=a.final_init)
    v_min, v_max = support_bounds(cfg, env_cfg)
    learner = D4PGLearner(actor, critic, v_min=v_min, v_max=v_max, n_atoms=a.n_atoms,
                          lr_actor=a.lr_actor, lr_critic=a.lr_critic,
                          target_eps=a.target_eps, device=device)
    explore = GaussianExploration(actor, proto.agent_action_spec, sigma_scale=a.noise_scale,
                                  decay=a.noise_decay)
    replay = make_replay_buffer(capacity=r.capacity, batch_size=a.batch_size,
                                prioritized=r.prioritized, alpha=r.alpha, beta=r.beta_start,
                                eps=r.eps, storage=r.storage,
                                scratch_dir=str(run_dir / "replay_scratch")
                                if r.storage == "memmap" else None,
                                clear_scratch=resume)  # a killed run's scratch is stale
    parts = Components(env_cfg, device, actor, learner, explore, replay,
                       TransitionBuilder(gamma=a.gamma, n_steps=a.n_steps),
                       dict(updates=0, frames=0, transitions=0, episodes=0, batches=0,
                            replay_size=0, wall_s=0.0))
    if resume:
        state = load_checkpoint(run_dir, replay=replay)
        learner.load_state_dict(state["learner"])
        parts.counters, parts.credit = state["counters"], state["credit"]
        parts.curve, parts.wandb_id = state["curve"], state.get("wandb_id")
        set_rng_state(state["rng"])
        log.info("resumed %s at %s (replay %d)", run_dir, parts.counters, len(replay))
    return parts


def train(cfg: DictConfig, run_dir: Path, resume: bool = False,
          parts: Components | None = None) -> dict:
    """Run (or continue) one training; returns the final counters and evaluation."""
    parts = parts or build_components(cfg, run_dir, resume)
    env_cfg, device, actor, learner = parts.env_cfg, parts.device, parts.actor, parts.learner
    explore, replay, builder, counters = parts.explore, parts.replay, parts.builder, parts.counters
    credit, curve, a, r = parts.credit, parts.curve, cfg.algo, cfg.replay
    wandb_id = parts.wandb_id
    workers = cfg.collector.workers if cfg.collector.workers > 0 else default_workers()
    envs = cfg.collector.envs_per_worker
    explore.set_episode(_noise_episodes(counters["episodes"], workers * envs, a.noise_episodes))
    logger = RunLogger(cfg, run_dir, cfg.name, resume_id=wandb_id)
    best = BestPolicy(run_dir)
    t = cfg.trainer

    def checkpoint() -> None:
        counters["replay_size"] = len(replay)
        save_checkpoint(run_dir, {
            "learner": learner.state_dict(), "actor": actor.state_dict(),
            "counters": dict(counters), "credit": credit, "curve": list(curve),
            "rng": rng_state(), "config": OmegaConf.to_container(cfg, resolve=True),
            "wandb_id": logger.wandb_id}, replay=replay if len(replay) else None)

    def collection_failed(why: str, err: Exception | None = None):
        counters["wall_s"] = wall0 + time.perf_counter() - start
        checkpoint()
        raise CollectorFailure(f"experience collection failed: {why}; a checkpoint was written "
                               f"to {run_dir}/checkpoints/latest — continue with "
                               f"resume={run_dir}") from err

    def evaluate_now() -> dict:
        n, seed, u = cfg.eval.n_worlds, cfg.eval.curve_seed, counters["updates"]
        stats = run_evaluation(actor, env_cfg, cfg, n, seed=seed)
        row = {k: counters[k] for k in ("updates", "frames", "episodes", "wall_s")}
        row.update({k: v for k, v in stats.items() if isinstance(v, (int, float))})
        best.offer(actor, stats, u, "online", env_cfg, a.hidden, a.activation)
        if cfg.eval.target_policy:  # the Polyak-averaged actor, for comparison
            with target_actor_of(learner, actor):
                tgt = run_evaluation(actor, env_cfg, cfg, n, seed=seed)
                best.offer(actor, tgt, u, "target", env_cfg, a.hidden, a.activation)
            row.update({f"target_{k}": tgt[k] for k in ("success_rate", "solve_time_mean",
                                                         "mean_return")})
        curve.append(row)
        logger.log({f"eval/{k}": v for k, v in row.items() if k not in counters}, counters["updates"])
        return stats

    stop = GracefulStop().__enter__()  # Ctrl-C / SIGTERM: finish the update, checkpoint, exit
    try:
        with workers_ignore_sigint():  # the learner, not the terminal, stops the workers
            collector = make_collector(
                env_cfg, explore, workers=workers, envs_per_worker=envs,
                frames_per_batch=cfg.collector.frames_per_batch,
                threads_per_worker=cfg.collector.threads_per_worker, sync=cfg.collector.sync,
                seed=cfg.seed + 7919 * counters["batches"], backend=cfg.collector.backend,
                ray=OmegaConf.to_container(cfg.collector.ray),
                init_random_frames=0 if resume else cfg.collector.init_random_frames)
    except BaseException:
        stop.__exit__()
        raise
    bar = tqdm(total=t.max_updates, initial=counters["updates"], disable=not t.progress,
               desc=cfg.name, unit="upd", dynamic_ncols=True)
    start, wall0, u0 = time.perf_counter(), counters["wall_s"], counters["updates"]
    metrics = {}
    try:
        if cfg.collector.backend == "ray":  # remote actors start with the learner's weights
            collector.update_policy_weights_(explore)
        last_eval = evaluate_now() if counters["updates"] == 0 and not curve else {}
        start = time.perf_counter()  # the first evaluation is not training time
        batches = iter(collector)
        while not stop.requested:
            try:
                batch = next(batches)
            except StopIteration:
                break
            except Exception as err:  # a worker died or hung: keep the data, stop cleanly
                collection_failed(f"{type(err).__name__}: {err}", err)
            trans = builder(batch)
            replay.extend(trans)
            counters["batches"] += 1
            counters["frames"] += batch.numel()
            counters["transitions"] += trans.numel()
            counters["episodes"] += int(batch.get(("next", "done")).sum())
            explore.set_episode(_noise_episodes(counters["episodes"], workers * envs,
                                                a.noise_episodes))
            if len(replay) >= r.warmup:
                credit += trans.numel() * t.updates_per_frame
            n_updates = min(int(credit), t.max_updates - counters["updates"])
            credit -= n_updates
            for done in range(n_updates):
                if stop.requested:  # keep the credit of the updates not done: exact resume
                    credit += n_updates - done
                    break
                set_beta(replay, r.beta_start + (r.beta_end - r.beta_start)
                         * counters["updates"] / t.max_updates)
                sample = replay.sample().to(device)
                metrics = learner.update(sample)
                if r.prioritized:
                    replay.update_tensordict_priority(sample.to("cpu"))
                counters["updates"] += 1
                u = counters["updates"]
                if u % cfg.logger.log_every == 0:
                    counters["wall_s"] = wall0 + time.perf_counter() - start
                    logger.log({**{f"train/{k}": float(v) for k, v in metrics.items()},
                                "train/sigma": explore.sigma, "train/replay": len(replay),
                                "train/frames": counters["frames"],
                                "train/updates_per_s": (u - u0) / max(
                                    time.perf_counter() - start, 1e-9)}, u)
                if u % cfg.eval.every_updates == 0:
                    counters["wall_s"] = wall0 + time.perf_counter() - start
                    last_eval = evaluate_now()
                if u % t.checkpoint_every == 0:
                    counters["wall_s"] = wall0 + time.perf_counter() - start
                    checkpoint()
            dead = dead_workers(collector)
            if dead:  # pushing weights to a dead worker would wait for its ack forever
                collection_failed(f"worker(s) {dead} died")
            try:
                collector.update_policy_weights_()
            except Exception as err:  # noqa: BLE001 - e.g. a Ray actor that died
                collection_failed(f"weight push failed ({type(err).__name__}: {err})", err)
            bar.update(counters["updates"] - bar.n)
            bar.set_postfix(frames=counters["frames"], succ=_fmt(last_eval.get("success_rate")),
                            solve_s=_fmt(last_eval.get("solve_time_mean")), refresh=False)
            if counters["updates"] >= t.max_updates or (
                    t.max_frames > 0 and counters["frames"] >= t.max_frames):
                break
    except KeyboardInterrupt:
        log.warning("interrupted: writing a checkpoint before leaving")
        counters["wall_s"] = wall0 + time.perf_counter() - start
        checkpoint()
        raise
    finally:
        shutdown_collector(collector)
        bar.close()
        stop.__exit__()
    counters["wall_s"] = wall0 + time.perf_counter() - start
    checkpoint()
    if stop.requested:
        logger.close()
        log.warning("stopped by %s at %d updates; checkpoint in %s/checkpoints/latest — "
                    "continue with resume=%s", signal.Signals(stop.requested).name,
                    counters["updates"], run_dir, run_dir)
        raise StopRequested(stop.exit_code)
    result = {"name": cfg.name, "counters": dict(counters)}
    if cfg.eval.select == "best" and best.info is not None:
        result["final_weights_results"] = final_evaluation(actor, env_cfg, cfg)
        best.load_into(actor)  # the checkpoint above keeps the last weights for a resume
        result["selected"] = {"policy": "best", **best.info}
    else:
        result["selected"] = {"policy": "final", "updates": counters["updates"]}
    result["results"] = final_evaluation(actor, env_cfg, cfg)
    artifacts.save_policy(run_dir / artifacts.POLICY_FILE, actor, env_cfg, a.hidden, a.activation)
    artifacts.write_json(run_dir / "eval.json", result)
    artifacts.write_curve(run_dir / "learning_curve.csv", curve)
    logger.log({f"final/{k}": v for k, v in result["results"]["dynamics"].items()
                if isinstance(v, (int, float))}, counters["updates"])
    logger.close()
    if cfg.get("export"):
        artifacts.export(run_dir, Path(cfg.export))
        log.info("artefacts exported to %s", cfg.export)
    return result


def target_actor_of(learner: D4PGLearner, actor):
    """Context in which ``actor`` carries the learner's target (Polyak-averaged) weights."""
    return learner.loss.target_actor_network_params.to_module(actor)


def _noise_episodes(episodes: int, n_worlds: int, mode: str) -> float:
    """Episode index of the noise decay: per world (paper: per actor) or in total."""
    return episodes / max(1, n_worlds) if mode == "per_world" else float(episodes)


def _fmt(x) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.3g}"


@hydra.main(config_path=CONF_DIR, config_name="config", version_base=None)
def main(cfg: DictConfig) -> None:
    cfg, run_dir, resume = prepare_run(cfg)
    result = train(cfg, run_dir, resume=resume)
    d = result["results"]["dynamics"]
    print(f"done: {result['counters']['updates']} updates, {result['counters']['frames']} frames, "
          f"{result['counters']['wall_s']:.0f} s; eval (dynamics, {d.get('n_worlds')} worlds): "
          f"success {d.get('success_rate')}, solve time {d.get('solve_time_mean')} s; "
          f"run dir {run_dir}")


if __name__ == "__main__":
    main()
