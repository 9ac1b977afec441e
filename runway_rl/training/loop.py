"""The training loop behind ``python -m runway_rl.train`` (the CLI is ``runway_rl/train.py``).

Top to bottom: (demonstrations flown, optional pre-training on them) →
collect a batch with K worker processes → n-step per-agent transitions → replay →
gradient updates (``learner.step``: sample, with a share of demonstrations → update →
priorities) → push weights to the workers; evaluation in the dynamics env, logging and
checkpoints run as interval hooks on the update count. ``resume=RUN_DIR`` continues a
killed run. With ``eval.select=best`` the exported policy is the best periodic
evaluation's (``training/best_policy.py``); eval.json also holds the last weights'.
The parts are built by ``training/build.py``.
"""

from __future__ import annotations

import contextlib
import logging
import math
import shutil
import signal
from pathlib import Path

from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from runway_rl.d4pg import annealed_beta
from runway_rl.evaluation.harness import evaluate
from runway_rl.training import artifacts, schema  # noqa: F401  (schema registers base_train)
from runway_rl.training.best_policy import BestPolicy
from runway_rl.training.build import (
    Run,
    build_run,
    dagger_threads,
    demonstrator_kwargs,
    demos_env_config,
    warm_teacher_kwargs,
)
from runway_rl.training.collector import (
    dead_workers,
    make_collector,
    n_workers,
    push_weights,
    shutdown_collector,
)
from runway_rl.training.interrupt import GracefulStop, StopRequested, workers_ignore_sigint
from runway_rl.training.loggers import RunLogger
from runway_rl.training.validate import eval_failure

log = logging.getLogger("runway_rl.train")
build_components = build_run  # the name earlier sessions' scripts use


class CollectorFailure(RuntimeError):
    """A collector worker died; the run stopped after writing a checkpoint."""


def run_evaluation(actor, env_cfg, cfg: DictConfig, n_worlds: int, dynamics: str | None = None,
                   failure="cfg", seed: int | None = None) -> dict:
    """Deterministic evaluation of ``actor`` on fixed seeded worlds (default ``eval.seed``)."""
    failure = eval_failure(cfg, env_cfg) if failure == "cfg" else failure
    return evaluate(env_cfg, actor, n_worlds=n_worlds,
                    seed=cfg.eval.seed if seed is None else seed,
                    dynamics=dynamics or cfg.eval.dynamics, failure=failure)


def final_evaluation(actor, env_cfg, cfg: DictConfig) -> dict:
    """The eval.json of a run, keyed as ``python -m runway_rl.evaluate`` keys its results:
    kinematics and dynamics without failures, with random failures as in training when
    the task has them (and in dynamics a failure in every world, any quad, any time in the
    first 60 s: "any60"), and for Q > 1 with quad 0 failing at 20 s (the paper's flights)
    and at 10 s (the fast policies' 2-quad flights end near 20 s, so a failure then
    tells little about fault tolerance: even the failure-intolerant planner finishes 82 %
    of outdoor 2Q's with quad 0 failing at 20 s, 0 % at 10 s)."""
    return {key: run_evaluation(actor, env_cfg, cfg, cfg.eval.final_n_worlds, m, f)
            for key, (m, f) in final_cases(env_cfg).items()}


def final_cases(env_cfg) -> dict:
    """``final_evaluation``'s modes: {mode key: (dynamics, failure)}."""
    from runway_rl.evaluate import mode_key

    cases = [(m, None) for m in ("kinematics", "dynamics")]
    if env_cfg.n_agents > 1 and env_cfg.failure_prob > 0:
        cases += [(m, "random") for m in ("kinematics", "dynamics")]
        cases.append(("dynamics", ("any", 60.0)))
    if env_cfg.n_agents > 1:
        cases += [("dynamics", (0, 20.0)), ("dynamics", (0, 10.0))]
    return {mode_key(m, f): (m, f) for m, f in cases}


BASELINES = ("planner", "greedy", "zigzag")  # flown beside every trained result


def baseline_evaluation(env_cfg, cfg: DictConfig, guidances=BASELINES, modes=None) -> dict:
    """The classical baselines on ``final_evaluation``'s worlds and modes (or the mode
    keys ``modes``): {guidance: {mode key: statistics}}, {"error": "..."} for one that
    cannot fly the task (e.g. a zigzag undefined for a shape or a number of quads)."""
    from runway_rl.guidance import make_guidance

    cases = {k: v for k, v in final_cases(env_cfg).items() if modes is None or k in modes}
    out = {}
    for name in guidances:
        try:
            g = make_guidance(name, env_cfg)
            out[name] = {key: run_evaluation(g, env_cfg, cfg, cfg.eval.final_n_worlds, m, f)
                         for key, (m, f) in cases.items()}
        except Exception as err:  # noqa: BLE001  (a baseline that fails is recorded, not raised)
            log.warning("baseline %s on %s: %s: %s", name, cfg.name, type(err).__name__, err)
            out[name] = {"error": f"{type(err).__name__}: {err}"}
    return out


def evaluate_on_curve(run: Run) -> dict:
    """The run's actor (as it is now) on the ``eval.curve_seed`` worlds."""
    cfg = run.cfg
    return run_evaluation(run.actor, run.env_cfg, cfg, cfg.eval.n_worlds,
                          seed=cfg.eval.curve_seed)


def curve_row(run: Run) -> tuple[dict, dict]:
    """(A learning-curve row, the statistics): the counters, the wall-clock brought up to
    date before the evaluation, then the numbers of ``evaluate_on_curve``. The caller
    completes the row and appends it to ``run.state.curve``."""
    c = run.counters
    run.state.tick()
    row = {k: c[k] for k in ("updates", "frames", "episodes", "wall_s")}
    stats = evaluate_on_curve(run)
    row.update({k: v for k, v in stats.items() if isinstance(v, (int, float))})
    return row, stats


def periodic_evaluation(run: Run, best: BestPolicy, logger: RunLogger) -> dict:
    """Evaluate the online (and target) actor on the ``eval.curve_seed`` worlds, offer
    both to ``best``, append a curve row; returns the online actor's statistics."""
    cfg, c, u = run.cfg, run.counters, run.counters["updates"]
    row, stats = curve_row(run)
    best.offer(run.actor, stats, u, "online")
    if cfg.eval.target_policy:  # the Polyak-averaged actor, for comparison
        with run.learner.loss.target_actor_network_params.to_module(run.actor):
            tgt = evaluate_on_curve(run)
            best.offer(run.actor, tgt, u, "target")
        row.update({f"target_{k}": tgt[k] for k in ("success_rate", "solve_time_mean",
                                                     "mean_return")})
    run.state.curve.append(row)
    logger.log({f"eval/{k}": v for k, v in row.items() if k not in c}, u)
    return stats


def dagger_round_evaluation(run: Run, round_: int, logger: RunLogger) -> dict:
    """After DAgger round ``round_``'s fit: a curve row marked ``dagger_round`` (so that the
    curve and the time to target see DAgger learn, not a step at its end), logged as
    ``dagger/*`` against the round (TorchRL's loggers keep one step per metric group, so
    these rounds, all at update 0, do not collide with ``eval/*``). Not offered to the
    best-policy selection: DAgger keeps its own best actor, which the row after pre-training
    evaluates."""
    row, stats = curve_row(run)
    run.state.curve.append({**row, "dagger_round": round_})
    logger.log({f"dagger/{k}": v for k, v in row.items() if k not in run.counters
                or k == "wall_s"}, round_)
    return stats


def demo_share(cfg: DictConfig, updates: int) -> float:
    """Share of each batch drawn from the demonstrations at ``updates`` (linear anneal)."""
    d = cfg.demos
    if d.share_final is None or d.share_anneal_updates <= 0:
        return d.share
    return d.share + (d.share_final - d.share) * min(updates / d.share_anneal_updates, 1.0)


def train(cfg: DictConfig, run_dir: Path, resume: bool = False, parts: Run | None = None) -> dict:
    """Run (or continue) one training; returns the final counters and evaluation."""
    run = parts or build_run(cfg, run_dir, resume)
    c, t, st, learner, replay = run.counters, cfg.trainer, run.state, run.learner, run.replay
    workers = n_workers(cfg.collector.workers)
    n_worlds = workers * cfg.collector.envs_per_worker
    run.explore.set_episode(_noise_episodes(c["episodes"], n_worlds, cfg.algo.noise_episodes))
    logger = RunLogger(cfg, run_dir, cfg.name, resume_id=st.wandb_id)
    st.wandb_id = logger.wandb_id
    best = BestPolicy(run_dir, run.policy)
    last_eval: dict = {}

    def update_once() -> None:
        """One gradient update and the interval hooks that follow it."""
        u = c["updates"]
        metrics = learner.step(replay, run.demos, demo_share(cfg, u),
                               beta=annealed_beta(u / t.max_updates, cfg.replay.beta_start,
                                                  cfg.replay.beta_end))
        c["updates"] = u = u + 1
        if u % cfg.logger.log_every == 0:
            logger.log({**{f"train/{k}": float(v) for k, v in metrics.items()},
                        "train/sigma": run.explore.sigma, "train/replay": len(replay),
                        "train/frames": c["frames"], "train/wall_s": st.tick()}, u)
        if u % cfg.eval.every_updates == 0:
            last_eval.update(periodic_evaluation(run, best, logger))
        if u % t.checkpoint_every == 0:
            run.checkpoint()

    def stopped(err: Exception | None, why: str) -> CollectorFailure:
        run.checkpoint()  # keep the data: a worker's death loses at most the batch in flight
        return CollectorFailure(f"experience collection failed: {why}; a checkpoint was "
                                f"written to {run_dir}/checkpoints/latest — continue with "
                                f"resume={run_dir}")

    with contextlib.ExitStack() as stack:
        stop = stack.enter_context(GracefulStop())  # Ctrl-C / SIGTERM: update, checkpoint, exit
        with workers_ignore_sigint():  # the learner, not the terminal, stops the workers
            collector = make_collector(
                run.env_cfg, run.explore, workers=workers,
                envs_per_worker=cfg.collector.envs_per_worker,
                frames_per_batch=cfg.collector.frames_per_batch,
                threads_per_worker=cfg.collector.threads_per_worker, sync=cfg.collector.sync,
                seed=cfg.seed + 7919 * c["batches"], backend=cfg.collector.backend,
                ray=OmegaConf.to_container(cfg.collector.ray),
                init_random_frames=0 if resume else cfg.collector.init_random_frames)
        stack.callback(shutdown_collector, collector)
        bar = stack.enter_context(tqdm(total=t.max_updates, initial=c["updates"],
                                       disable=not t.progress, desc=cfg.name, unit="upd",
                                       dynamic_ncols=True))
        try:
            if cfg.collector.backend == "ray":  # remote actors start with the learner's weights
                collector.update_policy_weights_(run.explore)
            if c["updates"] == 0 and not st.curve:
                last_eval.update(periodic_evaluation(run, best, logger))
            st.start_clock()  # the first evaluation is not training time
            if pretrain(run, stop, bar, logger):  # the curve: where pre-training left the actor
                last_eval.update(periodic_evaluation(run, best, logger))
            batches = iter(collector)
            while not stop.requested and c["updates"] < t.max_updates:
                try:
                    batch = next(batches)
                except StopIteration:
                    break
                except Exception as err:  # a worker died or hung: keep the data, stop cleanly
                    raise stopped(err, f"{type(err).__name__}: {err}") from err
                trans = run.builder(batch)
                replay.extend(trans)
                st.add_batch(batch.numel(), trans.numel(), int(batch.get(("next", "done")).sum()))
                run.explore.set_episode(_noise_episodes(c["episodes"], n_worlds,
                                                        cfg.algo.noise_episodes))
                if len(replay) >= cfg.replay.warmup:
                    st.credit += trans.numel() * t.updates_per_frame
                n_updates = min(int(st.credit), t.max_updates - c["updates"])
                st.credit -= n_updates
                for done in range(n_updates):
                    if stop.requested:  # keep the credit of the updates not done: exact resume
                        st.credit += n_updates - done
                        break
                    update_once()
                dead = dead_workers(collector)
                if dead:  # pushing weights to a dead worker would wait for its ack forever
                    raise stopped(None, f"worker(s) {dead} died")
                try:
                    push_weights(collector)  # bounded: never waits on a dead worker's ack
                except Exception as err:  # e.g. a Ray actor that died, a push that timed out
                    raise stopped(err, f"weight push failed ({type(err).__name__}: {err})"
                                  ) from err
                bar.update(c["updates"] - bar.n)
                bar.set_postfix(frames=c["frames"], succ=_fmt(last_eval.get("success_rate")),
                                solve_s=_fmt(last_eval.get("solve_time_mean")), refresh=False)
                if t.max_frames > 0 and c["frames"] >= t.max_frames:
                    break
        except KeyboardInterrupt:
            log.warning("interrupted: writing a checkpoint before leaving")
            run.checkpoint()
            raise
    run.checkpoint()
    if stop.requested:
        logger.close()
        log.warning("stopped by %s at %d updates; checkpoint in %s/checkpoints/latest — "
                    "continue with resume=%s", signal.Signals(stop.requested).name,
                    c["updates"], run_dir, run_dir)
        raise StopRequested(stop.exit_code)
    return finish(run, best, logger)


def dagger_dir(run_dir: Path) -> Path:
    """Where a run's DAgger rounds are kept until pre-training is done."""
    return Path(run_dir) / "checkpoints" / "dagger"


def pretrain(run: Run, stop: GracefulStop, bar, logger: RunLogger) -> bool:
    """Before collection, in a fresh run: ``demos.dagger_rounds`` DAgger rounds of the
    actor (``demos/dagger.py``), then ``demos.pretrain_updates`` D4PG updates on the
    demonstrations alone; a checkpoint after them. Returns whether it pre-trained.
    A stop request (Ctrl-C, SIGTERM) ends DAgger within one flight or fit step; its completed
    rounds are in ``<run>/checkpoints/dagger/`` (``demos/dagger_state.py``), and
    ``resume=`` continues after the last of them (removed once pre-training is done)."""
    d, c = run.cfg.demos, run.counters
    if c.get("pretrained") or (d.dagger_rounds == 0 and d.pretrain_updates == 0):
        return False
    if d.dagger_rounds:
        from runway_rl.demos.dagger import dagger_pretrain

        kwargs = demonstrator_kwargs(d)

        def after_fit(r: int) -> None:  # the fit's actor on the curve, and in the bar
            stats = dagger_round_evaluation(run, r, logger)
            _show(bar, stats, f"DAgger {r + 1}/{d.dagger_rounds} rounds")
        run.state.pretraining = dagger_pretrain(
            run.actor, demos_env_config(run.env_cfg, d), d.guidance, rounds=d.dagger_rounds,
            worlds=d.dagger_worlds, fit_steps=d.dagger_fit_steps, batch_size=d.dagger_batch,
            lr=d.dagger_lr, bf16=d.dagger_bf16, fit_threads=dagger_threads(run.cfg),
            should_stop=lambda: bool(stop.requested), seed=d.seed + run.cfg.seed + 1,
            state_dir=dagger_dir(run.run_dir), after_fit=after_fit,
            warm_rounds=d.dagger_warm_rounds, warm_guidance="planner" if d.dagger_warm_rounds else None,
            warm_kwargs=warm_teacher_kwargs(d), keep_warm_pairs=d.dagger_keep_warm_pairs,
            gain_weight=d.dagger_gain_weight, repeat_prob=d.dagger_repeat_prob, **kwargs)
        if d.improve_rounds:
            run.state.pretraining += improve_by_lookahead(run, stop, bar, logger)
        run.learner.target_updater.hard_update()  # the target actor starts from the result
    n = d.pretrain_updates if run.demos is not None else 0
    while c["updates"] < n and not stop.requested:
        run.learner.step(run.demos, run.demos, demo_share=1.0)  # demonstrations only
        c["updates"] += 1
        bar.update(1)
    if not stop.requested:
        c["pretrained"] = 1
        run.checkpoint()
        shutil.rmtree(dagger_dir(run.run_dir), ignore_errors=True)  # its rounds are done
        log.info("pre-training done: %d DAgger rounds, %d updates on demonstrations (%.0f s)",
                 d.dagger_rounds, n, run.state.tick())
    return not stop.requested


def improve_by_lookahead(run: Run, stop: GracefulStop, bar, logger: RunLogger) -> list[dict]:
    """Expert iteration after DAgger (``demos.improve_rounds``): DAgger rounds whose teacher
    is the one-step lookahead over the actor being fitted (``guidance=rollout`` with the
    actor as its base: each candidate first command, then the actor, flown to the end in
    copies of the world). Each label is the best one-step change to the current policy, so
    the teacher moves with every fit, and the fits take small steps (``demos.improve_lr``,
    ``improve_fit_steps``). Measured (RESULTS, "Session 19", "Session 23"): 0.5-0.7 s off
    indoor 1Q (two seeds), but the rounds drift, so the actor kept is the best of the start and
    each round on the ``eval.curve_seed`` worlds (success, then solve time). Its rounds
    are curve rows numbered after DAgger's; returns their history rows (``improve``: True)."""
    from runway_rl.demos.dagger import dagger_pretrain

    d, first = run.cfg.demos, run.cfg.demos.dagger_rounds

    def select(r: int | None) -> tuple[float, float]:
        if r is None:  # the starting actor (DAgger's pick): scored, not a curve row
            stats = evaluate_on_curve(run)
        else:
            stats = dagger_round_evaluation(run, first + r, logger)
            _show(bar, stats, f"improvement {r + 1}/{d.improve_rounds} rounds")
        solve = stats["solve_time_mean"]
        return float(stats["success_rate"]), -float("inf") if solve is None else -float(solve)

    rows = dagger_pretrain(
        run.actor, demos_env_config(run.env_cfg, d), "rollout", rounds=d.improve_rounds,
        worlds=d.improve_worlds, fit_steps=d.improve_fit_steps, batch_size=d.dagger_batch,
        lr=d.improve_lr, bf16=d.dagger_bf16, fit_threads=dagger_threads(run.cfg),
        should_stop=lambda: bool(stop.requested), seed=d.seed + run.cfg.seed + 2,
        state_dir=dagger_dir(run.run_dir) / "improve", select=select, policy=run.actor)
    return [{**h, "round": first + h["round"], "improve": True} for h in rows]


def finish(run: Run, best: BestPolicy, logger: RunLogger) -> dict:
    """Final evaluation of the exported policy (best periodic or last weights), artefacts."""
    cfg, run_dir = run.cfg, run.run_dir
    result = {"name": cfg.name, "counters": dict(run.counters)}
    if run.state.pretraining:
        result["pretraining"] = run.state.pretraining
    if cfg.eval.select == "best" and best.info is not None:
        result["final_weights_results"] = final_evaluation(run.actor, run.env_cfg, cfg)
        best.load_into(run.actor)  # the checkpoint keeps the last weights for a resume
        result["selected"] = {"policy": "best", **best.info}
    else:
        result["selected"] = {"policy": "final", "updates": run.counters["updates"]}
    result["results"] = final_evaluation(run.actor, run.env_cfg, cfg)
    result["baselines"] = baseline_evaluation(run.env_cfg, cfg)  # the same worlds and modes
    run.policy.save(run_dir / artifacts.POLICY_FILE, run.actor)
    artifacts.write_json(run_dir / "eval.json", result)
    artifacts.write_curve(run_dir / "learning_curve.csv", run.state.curve)
    logger.log({f"final/{k}": v for k, v in result["results"]["dynamics"].items()
                if isinstance(v, (int, float))}, run.counters["updates"])
    logger.close()
    if cfg.get("export"):
        artifacts.export(run_dir, Path(cfg.export))
        log.info("artefacts exported to %s", cfg.export)
    return result


def _noise_episodes(episodes: int, n_worlds: int, mode: str) -> float:
    """Episode index of the noise decay: per world (paper: per actor) or in total."""
    return episodes / max(1, n_worlds) if mode == "per_world" else float(episodes)


def _show(bar, stats: dict, stage: str) -> None:
    """The progress bar's postfix during pre-training: where it is, the last evaluation."""
    bar.set_postfix(stage=stage, succ=_fmt(stats.get("success_rate")),
                    solve_s=_fmt(stats.get("solve_time_mean")))


def _fmt(x) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.3g}"
