"""DAgger pre-training (Ross et al. 2011): the actor learns to command what a classical
guidance would command in the states the actor itself visits.

Each round flies B worlds of the training task (failures drawn as in training) under
a mixture policy — per world, the guidance with probability beta, else the actor
(beta: 1 in round 0, then max(0, 0.5 − 0.1·round)) — labels every visited state of a
working quad with the guidance's command, adds the pairs to one growing dataset and
fits the actor to it (squared error / a_max², Adam, learning rate decaying to a tenth over
all rounds on a cosine). A round's flights with beta = 0 score the actor of the round
before on fresh worlds; one last flight scores the last fit, and the actor ends with the
best-scoring weights: most flights solved, then the fastest (the fit's result oscillates
from round to round, as D4PG's does between evaluations; with two quads indoors several
rounds solve every flight and the later ones fly ~1 s faster). A failure-intolerant teacher's
actors are scored on the flights in which no quad failed. The guidance must be a function
of the state the policy observes (greedy, or the planner with ``replan="step"``); its
delay compensation reads the env's delay line (the commands actually sent), not its
own record: a label computed from the commands the guidance *would* have sent predicts
the wrong state whenever the actor flew (measured: the loss then stalls at 0.3–0.4).
Only the observation enters the dataset: the policy never sees the guidance.
"""

from __future__ import annotations

import copy
import logging
import time
from pathlib import Path

import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from runway_rl.demos.dagger_state import DaggerState
from runway_rl.envs import RunwayConfig, RunwayInspectionEnv
from runway_rl.guidance import Guidance, make_guidance
from runway_rl.guidance.rollout import GAIN_CAP  # steps (a decisive label's weight cap)

log = logging.getLogger("runway_rl.demos")
OBS, ACTION, ALIVE = ("agents", "observation"), ("agents", "action"), ("agents", "alive")


def label_with(guidance: Guidance, env: RunwayInspectionEnv, td: TensorDict) -> torch.Tensor:
    """The guidance's command [B, Q, 2] m/s² in the env's current state, with its delay
    compensation fed the env's delay line (the commands actually sent). With several quads
    the label of quad i also reads the others' delay lines, which its observation lacks;
    labelling each quad from its own view instead (the others' pending commands unknown)
    was measured no better on outdoor 2Q (97 % / 34 s against 99 % / 32 s) at twice the
    cost."""
    fresh = td.get("step_count").reshape(-1) == 0
    if not bool(fresh.all()) and guidance._batch is not None:
        guidance.history = env.history.clone()
    return guidance(td.clone()).get(ACTION)


def fly_round(actor, guidance: Guidance, env: RunwayInspectionEnv, beta: float,
              generator: torch.Generator, score_failed: bool = True, should_stop=None,
              labelled: bool = True, repeat_prob: float = 0.0
              ) -> tuple[torch.Tensor, torch.Tensor, float, float, torch.Tensor] | None:
    """One round: (observations [N, O], labels [N, 2], success rate of the round's
    episodes, their mean solve time s over the solved ones, inf if none, gains [N]). Each
    world flies one episode under the guidance (probability beta) or the actor. None when
    ``should_stop()`` (checked every step) turned true before the flights ended.

    gains: steps by which each label finishes before the base planner's own command, where
    the guidance says (the rollout planner's ``label_gain``, per world); else zeros.

    score_failed: False scores only the episodes in which every quad worked to the end
    (a failure-intolerant teacher is not meant to finish the others; their count varies
    from round to round by more than the actors differ).

    labelled: False flies the actor alone (beta must be 0) without asking the guidance
    (the last round only scores; a rollout teacher's labels cost seconds per step); the
    labels returned are then the actor's own commands.

    repeat_prob: each step after the first, each quad flies its previous command instead of
    the new one with this probability (a lost setpoint that the vehicle, and a ground station
    with ``no_new_state=keep``, answer by keeping the last command; it enters the delay line
    and so the observation). The states off the actor's own path get the teacher's labels:
    noise injection as in DART (Laskey et al. 2017). 0 draws nothing."""
    if not labelled and beta != 0.0:
        raise ValueError(f"an unlabelled round flies the actor alone (beta 0), got beta={beta}")
    b, q = env.n_worlds, env.n_agents
    expert = (torch.rand(b, generator=generator) < beta).view(b, 1, 1)
    guidance.reset()
    obs, labels, gains = [], [], []
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        td = env.reset()
        running = torch.ones(b, dtype=torch.bool)
        solved = torch.zeros(b, dtype=torch.bool)
        steps = torch.zeros(b)
        all_worked = torch.ones(b, dtype=torch.bool)
        last = None  # [B, Q, 2] m/s²: the commands of the last step
        for _ in range(env.cfg.max_steps):
            if should_stop is not None and should_stop():
                return None
            mine = actor(td.clone()).get(ACTION)
            label = label_with(guidance, env, td) if labelled else mine
            gain = getattr(guidance, "label_gain", None) if labelled else None
            alive = td.get(ALIVE).reshape(b, q)
            all_worked &= ~running | alive.all(-1)
            keep = running.view(b, 1) & alive
            obs.append(td.get(OBS)[keep])
            labels.append(label[keep])
            gains.append(torch.zeros(b, q)[keep] if gain is None
                         else gain.view(b, 1).expand(b, q).float()[keep])
            act = torch.where(expert, label, mine)
            if repeat_prob > 0:
                if last is not None:
                    lost = torch.rand(b, q, 1, generator=generator) < repeat_prob
                    act = torch.where(lost, last, act)
                last = act
            td.set(ACTION, act)
            nxt = env.step(td).get("next")
            steps += running.float()
            done = nxt.get("done").reshape(b)
            solved |= running & nxt.get("terminated").reshape(b)
            running &= ~done
            td = nxt
            if not bool(running.any()):
                break
    scored = torch.ones_like(all_worked) if score_failed else all_worked
    solved &= scored
    time_s = float(steps[solved].mean()) * env.cfg.dt if bool(solved.any()) else float("inf")
    success = float(solved.sum()) / max(1, int(scored.sum()))
    return torch.cat(obs), torch.cat(labels), success, time_s, torch.cat(gains)


class RoundPairs:
    """DAgger's growing dataset: one (observations [n, O], labels [n, 2] m/s²) chunk per
    round, sampled as if concatenated: uniformly, or in proportion to per-pair weights where
    a round gave some other than 1 (``sample``).

    Chunks instead of one tensor re-concatenated every round: that doubled the peak memory
    at each round (24x12 tiles, 2 quads: ~1 GB per round of float32 observations). TorchRL's
    tensor storages need their capacity up front; a round's size is known only once
    flown. Up to ``concat_bytes`` of observations (default 256 MiB: every task but the large
    grids) the chunks are merged into one after each round (which then replaces them: no
    second copy) and ``take`` is one ``index_select`` per tensor (0.16 ms instead of 1.2-1.4
    ms for 512 rows of 12 chunks on the 2-core AMD EPYC, of a 16-19 ms fit step); both ways
    return the same rows (tested).
    obs_dtype: bfloat16 when the fit runs under bf16 autocast (its first layer rounds the
    input to bf16 anyway, so the stored copy loses nothing the fit sees).
    """

    def __init__(self, obs_dtype: torch.dtype = torch.float32, concat_bytes: int = 256 << 20):
        self.obs_dtype = obs_dtype
        self.concat_bytes = int(concat_bytes)
        self.obs: list[torch.Tensor] = []
        self.labels: list[torch.Tensor] = []
        self.offsets = torch.zeros(1, dtype=torch.long)  # [C + 1] first index of each chunk
        self.weights = torch.zeros(0)  # [N], one per pair
        self._cum: torch.Tensor | None = None  # cumulative weights [N], None: all 1

    def __len__(self) -> int:
        return int(self.offsets[-1])

    @property
    def _joined(self) -> tuple[torch.Tensor, torch.Tensor] | None:
        """(observations, labels) when the dataset is one chunk, else None."""
        return (self.obs[0], self.labels[0]) if len(self.obs) == 1 else None

    def add(self, obs: torch.Tensor, labels: torch.Tensor,
            weights: torch.Tensor | None = None) -> None:
        """One round's pairs; weights [n] > 0 (None: all 1)."""
        if obs.shape[0] != labels.shape[0]:
            raise ValueError(f"{obs.shape[0]} observations but {labels.shape[0]} labels")
        w = torch.ones(obs.shape[0]) if weights is None else weights.float()
        if w.shape != (obs.shape[0],) or not bool((w > 0).all()):
            raise ValueError(f"weights must be [{obs.shape[0]}] and > 0, got shape "
                             f"{tuple(w.shape)}")
        self.obs.append(obs.to(self.obs_dtype))
        self.labels.append(labels.float())
        self.weights = torch.cat([self.weights, w])
        self._cum = None if bool((self.weights == 1).all()) else self.weights.double().cumsum(0)
        if sum(o.numel() * o.element_size() for o in self.obs) <= self.concat_bytes:
            self.obs, self.labels = [torch.cat(self.obs)], [torch.cat(self.labels)]
        sizes = torch.tensor([0] + [o.shape[0] for o in self.obs])
        self.offsets = sizes.cumsum(0)

    def sample(self, n: int, generator: torch.Generator) -> torch.Tensor:
        """n global indices [n]: uniform (``torch.randint``, as before weights existed)
        when every weight is 1, else drawn with probability proportional to the weights."""
        if self._cum is None:
            return torch.randint(0, len(self), (n,), generator=generator)
        u = torch.rand(n, generator=generator, dtype=torch.float64) * self._cum[-1]
        return torch.searchsorted(self._cum, u, right=True).clamp_max(len(self) - 1)

    def take(self, idx: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Rows idx [N] (global indices) -> (observations [N, O] float32, labels [N, 2])."""
        if len(self.obs) == 1:
            return self.obs[0].index_select(0, idx).float(), self.labels[0].index_select(0, idx)
        chunk = torch.bucketize(idx, self.offsets[1:], right=True)
        obs = torch.empty(idx.shape[0], self.obs[0].shape[1])
        labels = torch.empty(idx.shape[0], self.labels[0].shape[1])
        for c in chunk.unique().tolist():
            rows = chunk == c
            local = idx[rows] - self.offsets[c]
            obs[rows] = self.obs[c][local].float()
            labels[rows] = self.labels[c][local]
        return obs, labels


def cpu_has_bf16() -> bool:
    """Whether this CPU multiplies bfloat16 natively (AMX or AVX-512 BF16 in
    /proc/cpuinfo); elsewhere bf16 matmuls are emulated and slower than float32."""
    try:
        flags = Path("/proc/cpuinfo").read_text()
    except OSError:
        return False
    return " amx_bf16" in flags or " avx512_bf16" in flags


def dagger_pretrain(actor, env_cfg: RunwayConfig, guidance: str, *, rounds: int,
                    worlds: int, fit_steps: int, batch_size: int = 512, lr: float = 1e-3,
                    seed: int = 0, bf16: str = "auto", fit_threads: int | None = None,
                    should_stop=None, state_dir: str | Path | None = None,
                    after_fit=None, warm_rounds: int = 0, warm_guidance: str | None = None,
                    warm_kwargs: dict | None = None, keep_warm_pairs: bool = False,
                    gain_weight: float = 0.0, repeat_prob: float = 0.0,
                    select=None, **guidance_kwargs) -> list[dict]:
    """Run ``rounds`` DAgger rounds on ``actor`` (trained in place); returns one dict
    per round (round, beta, data, loss, success of the round's flights, seconds).

    should_stop: a callable checked before each round, each flight step and each fit step
    (e.g. Ctrl-C seen): when it returns true the rounds end there (a round stopped in its
    flights or its fit is dropped) and the best actor so far is kept.

    after_fit: a callable given each completed round's index after its fit and its save,
    while ``actor`` holds that fit's weights (the run's curve evaluates it there); it must not
    change the actor.

    state_dir: where each completed round is saved (``dagger_state.DaggerState``); a call
    that finds a saved state with the same settings continues after its last round, to
    the same actor as an uninterrupted run. None: nothing is saved.

    warm_rounds: the first of the ``rounds`` are taught by ``warm_guidance`` (its
    ``warm_kwargs``) instead, e.g. the planner before the rollout planner, whose labels cost
    seconds per step: an actor that already flies the task well visits ~60 states per world
    where a fresh one flies 300-step failures. The dataset starts anew with the first round
    of ``guidance`` (two teachers' labels of the same state differ), and the rounds' beta
    schedule starts again there; the actor keeps its weights.

    keep_warm_pairs: the dataset does not start anew at the switch. For a warm teacher that
    is ``guidance``'s own base (the receding planner under the rollout planner, same knobs):
    the two label a state alike except where the rollout's choice finishes sooner.

    gain_weight: a pair whose label finishes ``g`` steps before the base planner's own command
    (the rollout planner's ``label_gain``; 0 for other teachers) is drawn into the fits with
    weight 1 + gain_weight·min(g, GAIN_CAP). Those decisive labels are a few percent of the
    rollout's; at weight 1 the regression averages them away with their neighbours'.
    Measured on indoor 1Q (RESULTS, "Session 18"): w = 10 and 40 made the clone slower round
    after round, as the share of overrides in its own flights grew (6.5 % to 25 %).

    repeat_prob: the labelled rounds' flights repeat a quad's last command with this
    probability per step (``fly_round``); the last round, which only scores, does not. The
    rounds' scores, and so the actor kept, are those of the disturbed flights.

    select: a callable that scores the actor as it is with a pair, compared as a tuple,
    higher better (e.g. (success, −solve time) on worlds kept for selection). It is called
    with None before the first round and with each completed round's index after its fit.
    The best-scoring weights, the starting ones included, are kept instead of the flights'
    choice (above). Expert iteration (``demos.improve_rounds``) uses it: its teacher moves
    with the actor, and a round can make the actor worse.

    bf16: "on" fits under ``torch.autocast`` to bfloat16 (weights stay float32), "off"
    in float32, "auto" on when the CPU has native bf16 (~3x faster fits on an AMX Xeon).

    fit_threads: torch threads of the fits (None: the caller's); the flights always run
    on the caller's. Measured on a 2-core AMD EPYC (RESULTS, "Session 10"): a 512-512-512
    fit step at batch 512 took 16 ms on 2 threads against 28 ms on 1, while a round's
    flights over 256 worlds (small tensor ops) took 8-29 s on 2 threads against 2.2 s on 1."""
    if fit_threads is not None and fit_threads < 1:
        raise ValueError(f"fit_threads must be >= 1 or None (got {fit_threads!r})")
    if bf16 not in ("auto", "on", "off"):
        raise ValueError(f"bf16 must be 'auto', 'on' or 'off' (got {bf16!r})")
    use_bf16 = bf16 == "on" or (bf16 == "auto" and cpu_has_bf16())
    if not 0 <= repeat_prob < 1:
        raise ValueError(f"repeat_prob must lie in [0, 1) (got {repeat_prob!r})")
    if not gain_weight >= 0:
        raise ValueError(f"gain_weight must be >= 0 (got {gain_weight!r})")
    if not 0 <= warm_rounds <= rounds or (warm_rounds and warm_guidance is None):
        raise ValueError(f"warm_rounds must lie in [0, rounds={rounds}] and need a warm_guidance "
                         f"(got {warm_rounds}, {warm_guidance!r})")
    if rounds < 0 or worlds < 1 or fit_steps < 1 or batch_size < 1 or not lr > 0:
        raise ValueError(f"DAgger needs rounds >= 0, worlds, fit_steps, batch_size >= 1 and "
                         f"lr > 0 (got {rounds}, {worlds}, {fit_steps}, {batch_size}, {lr})")
    from runway_rl.d4pg.networks import policy_parts, squash

    mlp, low, high = policy_parts(actor)
    half = (high - low) / 2
    params = [p for p in mlp.parameters() if p.requires_grad]
    optim = torch.optim.Adam(params, lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(optim, T_max=max(1, rounds * fit_steps),
                                                       eta_min=0.1 * lr)
    gen = torch.Generator().manual_seed(seed)
    teacher = make_guidance(guidance, env_cfg, **guidance_kwargs)
    warm = None if not warm_rounds else make_guidance(warm_guidance, env_cfg, **(warm_kwargs or {}))
    # a failure-intolerant teacher's flights count only where every quad worked
    score_failed = bool(guidance_kwargs.get("fault_tolerant", True))
    data = RoundPairs(torch.bfloat16 if use_bf16 else torch.float32)
    history = []
    # (flight success, −solve time, weights) of the best actor flown alone: the most
    # successful, the fastest among equally successful ones (several rounds often solve
    # every flight; the later fits flew 1 s faster indoors with two quads)
    best = (-1.0, -float("inf"), None)
    t0 = time.perf_counter()
    start = 0
    store = None if state_dir is None else DaggerState(state_dir, {
        "rounds": rounds, "worlds": worlds, "fit_steps": fit_steps, "batch_size": batch_size,
        "lr": lr, "seed": seed, "bf16": use_bf16, "guidance": guidance,
        "guidance_kwargs": repr(sorted(guidance_kwargs.items())), "task": repr(env_cfg),
        **({"warm": [warm_rounds, warm_guidance, repr(sorted((warm_kwargs or {}).items()))]}
           if warm_rounds else {}),
        **({"keep_warm_pairs": True} if keep_warm_pairs else {}),
        **({"gain_weight": float(gain_weight)} if gain_weight else {}),
        **({"repeat_prob": float(repeat_prob)} if repeat_prob else {})})

    def weights(gains: torch.Tensor) -> torch.Tensor | None:
        return 1.0 + gain_weight * gains.clamp(0, GAIN_CAP) if gain_weight else None

    saved = None if store is None else store.load()
    if saved is not None:
        mlp.load_state_dict(saved["mlp"])
        optim.load_state_dict(saved["optim"])
        sched.load_state_dict(saved["sched"])
        gen.set_state(saved["gen"])
        best, history = saved["best"], saved["history"]
        for r_saved, (o, a, g) in enumerate(saved.pop("pairs")):
            # the current teacher's pairs (all, if the warm ones are kept)
            if keep_warm_pairs or r_saved >= warm_rounds or saved["round"] < warm_rounds:
                data.add(o, a, weights(g))
        start, t0 = saved["round"] + 1, t0 - saved["elapsed"]
        log.info("DAgger resumes after round %d of %d (%d pairs, from %s)", saved["round"],
                 rounds, len(data), store.dir)
    if select is not None and saved is None:  # the starting weights compete too
        best = (*select(None), copy.deepcopy(mlp.state_dict()))
        log.info("DAgger: the starting weights score %s on the selection",
                 [round(float(x), 4) for x in best[:2]])
    stop = should_stop if should_stop is not None else (lambda: False)
    for r in range(start, rounds + 1):
        if stop():
            log.warning("DAgger stopped before round %d of %d", r, rounds)
            break
        j = r if r < warm_rounds else r - warm_rounds  # rounds since the teacher's first
        beta = 1.0 if j == 0 else 0.0 if r == rounds else max(0.0, 0.5 - 0.1 * j)
        if warm_rounds and r == warm_rounds and not keep_warm_pairs:
            data = RoundPairs(data.obs_dtype)  # a new teacher: its labels only
            log.info("DAgger round %d: %s teaches from here (the dataset starts anew)", r,
                     guidance)
        pilot = warm if r < warm_rounds else teacher
        env = RunwayInspectionEnv(env_cfg, batch_size=worlds, seed=seed + 1000 * r)
        flown = fly_round(actor, pilot, env, beta, gen, score_failed=score_failed,
                          should_stop=stop, labelled=r < rounds,
                          repeat_prob=repeat_prob if r < rounds else 0.0)
        if flown is None:
            log.warning("DAgger stopped during round %d of %d (its flights are dropped)", r,
                        rounds)
            break
        o, a, success, solve_s, g = flown
        decisive = int((g > 0).sum())  # labels where the teacher overrode its base
        if select is None and beta == 0.0 and (success, -solve_s) > best[:2]:
            best = (success, -solve_s, copy.deepcopy(mlp.state_dict()))
        if r == rounds:  # the last flight only scores the last fit
            history.append({"round": r, "beta": beta, "flight_success": success,
                            "flight_solve_s": solve_s, "seconds": time.perf_counter() - t0})
            break
        o, a = o.to(data.obs_dtype), a.float()  # as the dataset keeps them (once)
        data.add(o, a, weights(g))
        if store is not None:
            store.save_round(r, o, a, g)
        del o, a, g
        flight_threads = torch.get_num_threads()
        torch.set_num_threads(fit_threads or flight_threads)
        stopped = False
        try:
            for _ in range(fit_steps):
                if stop():
                    stopped = True
                    break
                x, y = data.take(data.sample(batch_size, gen))
                with torch.autocast("cpu", dtype=torch.bfloat16, enabled=use_bf16):
                    raw = mlp(x)
                pred = squash(raw.float(), low, high)
                loss = (((pred - y) / half) ** 2).mean()
                optim.zero_grad(set_to_none=True)
                loss.backward()
                optim.step()
                sched.step()
        finally:
            torch.set_num_threads(flight_threads)
        if stopped:
            log.warning("DAgger stopped during round %d of %d (its fit is dropped)", r, rounds)
            break
        history.append({"round": r, "beta": beta, "data": len(data), "bf16": use_bf16,
                        "decisive": decisive,
                        "loss": float(loss.detach()), "flight_success": success,
                        "flight_solve_s": solve_s, "seconds": time.perf_counter() - t0})
        log.info("DAgger round %d (beta %.1f): %d pairs, loss %.4f, round's flights %.1f %% "
                 "solved in %.2f s, %.0f s", r, beta, len(data), history[-1]["loss"],
                 100 * success, solve_s, history[-1]["seconds"])
        if select is not None:
            score = tuple(select(r))
            history[-1]["selection_score"] = list(score)
            if score > best[:2]:
                best = (*score, copy.deepcopy(mlp.state_dict()))
        if store is not None:
            store.save_state({"round": r, "mlp": mlp.state_dict(), "optim": optim.state_dict(),
                              "sched": sched.state_dict(), "gen": gen.get_state(),
                              "best": best, "history": history,
                              "elapsed": time.perf_counter() - t0})
        if after_fit is not None:
            after_fit(r)
    if best[2] is not None:
        mlp.load_state_dict(best[2])
        if select is not None:
            log.info("DAgger: kept the weights that scored %s on the selection (last fit: %s)",
                     [round(float(x), 4) for x in best[:2]],
                     next((h["selection_score"] for h in reversed(history)
                           if "selection_score" in h), None))
        else:
            log.info("DAgger: kept the actor whose flights solved %.1f %% in %.2f s (last fit: "
                     "%.1f %%)", 100 * best[0], -best[1], 100 * history[-1]["flight_success"])
    return history
