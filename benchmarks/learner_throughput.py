"""D4PG learner throughput on CPU: gradient updates per second vs the arithmetic floor.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/learner_throughput.py --threads 1
    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/learner_throughput.py --compile both --obs 42

For the paper's networks (actor and critic 400-300, 51 atoms, batch 256) at observation
sizes 42 and 296, with a uniform and a prioritised replay of 1e6 transitions, it measures
  * updates/s of the full step, ``D4PGLearner.step``: sample -> update -> priority
    update (best of 5 windows of 30 steps, and the average over all windows), eager and
    (``--compile``) with the loss compiled by ``torch.compile``;
  * the time split: sampling, loss forward, backward, Adam steps, target update, priorities;
  * the floor set by the arithmetic: FLOPs of one update of the paper's D4PG (counted layer
    by layer below) divided by a measured matmul rate (256x400 @ 400x300), and a
    shape-aware floor (the measured time of every GEMM, each at its own shape). Both are
    measured before and after each row; the faster reading counts, and a row whose rate
    moved by more than 10 % says so. The
    learner computes the critic's state part once for its two passes, so it does fewer
    FLOPs than the paper's update ("gflop_per_update_ours"); the floor stays the paper's.
Prints a table; writes JSON (``--out DIR``) only when asked.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import torch
from tensordict import TensorDict
from torchrl.data import Bounded

from runway_rl.d4pg import D4PGLearner, make_actor, make_critic, make_replay_buffer
from runway_rl.reporting.records import write_json

HIDDEN, ATOMS, ACT, BATCH = (400, 300), 51, 2, 256


# ------------------------------------------------------------------ arithmetic
def update_gemms(obs: int, n: int = BATCH, hidden=HIDDEN, atoms: int = ATOMS,
                 act: int = ACT, shared: bool = False) -> list[tuple[int, int, int]]:
    """Every (M, K, N) matmul of one D4PG update (forward and backward), batch n.

    Actor: obs -> h1 -> h2 -> act. Critic: obs -> h1, (h1 -> h2) + (act -> h2), -> atoms.
    A layer [n, k] -> [n, m] costs (n, k, m) forward; its backward costs (m, n, k) for the
    weight gradient and (n, m, k) for the input gradient (skipped where the input needs no
    gradient: the first layer, detached weights, data inputs).
    """
    h1, h2 = hidden
    actor = [(obs, h1), (h1, h2), (h2, act)]
    critic = [(obs, h1), (h1, h2), (act, h2), (h2, atoms)]
    fwd = lambda layers: [(n, k, m) for k, m in layers]
    wgrad = lambda layers: [(m, n, k) for k, m in layers]
    igrad = lambda layers: [(n, m, k) for k, m in layers]
    g = []
    g += fwd(actor) + fwd(critic)  # target actor and target critic on s'
    g += fwd(critic) + wgrad(critic) + igrad([(h1, h2), (h2, atoms)])  # critic loss
    # actor loss: mu(s), Z(s, mu(s)) with frozen critic (shared: the state's part reused)
    g += fwd(actor) + fwd(critic[2:] if shared else critic)
    g += igrad([(act, h2), (h2, atoms)])  # dZ/da through the frozen critic
    g += wgrad(actor) + igrad(actor[1:])  # back into the actor
    return g


def flops(gemms) -> float:
    return float(sum(2 * m * k * n for m, k, n in gemms))


def time_call(fn, reps: int, warmup: int = 5, trials: int = 1) -> float:
    """Seconds per call: the best of ``trials`` windows of ``reps`` calls (the machine is
    shared; the best window is the least disturbed one)."""
    for _ in range(warmup):
        fn()
    best = float("inf")
    for _ in range(trials):
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()
        best = min(best, (time.perf_counter() - t0) / reps)
    return best


def matmul_rate(reps: int = 100, trials: int = 5) -> float:
    """GFLOP/s of a [256, 400] @ [400, 300] matmul (the update's dominant shape)."""
    a, b = torch.randn(256, 400), torch.randn(400, 300)
    return 2 * 256 * 400 * 300 / time_call(lambda: a @ b, reps, trials=trials) / 1e9


def shape_floor(gemms, reps: int = 50, trials: int = 5) -> float:
    """Seconds: sum of each GEMM of one update timed alone at its own shape."""
    total, cache = 0.0, {}
    for shape in gemms:
        if shape not in cache:
            m, k, n = shape
            a, b = torch.randn(m, k), torch.randn(k, n)
            cache[shape] = time_call(lambda a=a, b=b: a @ b, reps, trials=trials)
        total += cache[shape]
    return total


# ------------------------------------------------------------------ the learner
def filled_buffer(obs: int, prioritized: bool, capacity: int) -> object:
    rb = make_replay_buffer(capacity=capacity, batch_size=BATCH, prioritized=prioritized,
                            generator=torch.Generator().manual_seed(0))
    chunk = 100_000
    for start in range(0, capacity, chunk):
        n = min(chunk, capacity - start)
        rb.extend(TensorDict({
            "agents": {"observation": torch.randn(n, obs), "action": torch.rand(n, ACT) * 4 - 2},
            "next": {"agents": {"observation": torch.randn(n, obs),
                                "reward": torch.rand(n, 1) * 3},
                     "terminated": torch.rand(n, 1) < 0.01, "done": torch.rand(n, 1) < 0.01},
            "gamma": torch.full((n, 1), 0.99 ** 5),
            "steps_to_next_obs": torch.full((n, 1), 5, dtype=torch.int64)}, [n]))
    return rb


def make_learner(obs: int, compile: bool = False) -> D4PGLearner:
    torch.manual_seed(0)
    actor = make_actor(obs, Bounded(-2.0, 2.0, (ACT,)), hidden=HIDDEN)
    critic = make_critic(obs, ACT, n_atoms=ATOMS, hidden=HIDDEN)
    return D4PGLearner(actor, critic, v_min=-1.0, v_max=32.0, n_atoms=ATOMS, compile=compile)


def full_step_rate(learner, rb, prioritized: bool, reps: int, trials: int) -> tuple[float, float]:
    """(best-window, whole-run) updates/s of sample -> update -> priority update."""
    def step():
        learner.step(rb)
    t0 = time.perf_counter()
    best = time_call(step, reps, trials=trials)
    mean = (time.perf_counter() - t0) / (5 + reps * trials)
    return 1.0 / best, 1.0 / mean


def split(learner, rb, prioritized: bool, reps: int) -> dict[str, float]:
    """Mean ms per phase of the same step as ``D4PGLearner.update``, timed phase by phase."""
    t = dict.fromkeys(["sample", "loss_forward", "backward", "adam", "target_update",
                       "priority_update"], 0.0)
    up = learner.target_updater
    for i in range(reps + 5):
        c0 = time.perf_counter()
        s = rb.sample()
        c1 = time.perf_counter()
        out = learner.losses(**learner.loss.tensors(s))
        s.set("td_error", out["td_error"])
        c2 = time.perf_counter()
        learner._actor_step.zero_grad()  # the learner's own path (FusedAdamStep)
        learner._critic_step.zero_grad()
        (out["loss_actor"] + out["loss_critic"]).backward()
        c3 = time.perf_counter()
        learner._critic_step.step()
        learner._actor_step.step()
        c4 = time.perf_counter()
        up.step()
        c5 = time.perf_counter()
        if prioritized:
            rb.update_tensordict_priority(s)
        c6 = time.perf_counter()
        if i >= 5:
            for k, (a, b) in zip(t, [(c0, c1), (c1, c2), (c2, c3), (c3, c4), (c4, c5), (c5, c6)]):
                t[k] += (b - a) * 1e3 / reps
    return t


def cpu_model() -> str:
    """The CPU's model name (/proc/cpuinfo), e.g. "Intel(R) Xeon(R) Processor"."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown CPU"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--capacity", type=int, default=1_000_000)
    p.add_argument("--reps", type=int, default=30)
    p.add_argument("--trials", type=int, default=5)
    p.add_argument("--obs", type=int, nargs="+", default=[42, 296])
    p.add_argument("--compile", choices=("off", "on", "both"), default="both",
                   help="torch.compile the loss: off, on, or both (rows for each)")
    p.add_argument("--out", type=Path, default=None,
                   help="write the JSON record into this directory (default: print only)")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    rows = []
    cpu = cpu_model()
    print(f"{cpu}, threads={args.threads}, load {os.getloadavg()[0]:.2f} (1-min average)")
    for obs in args.obs:
        gemms = update_gemms(obs)
        f, f_ours = flops(gemms), flops(update_gemms(obs, shared=True))
        variants = {"off": [False], "on": [True], "both": [False, True]}[args.compile]
        for prioritized, compiled in [(p, c) for p in (False, True) for c in variants]:
            learner = make_learner(obs, compiled)
            rb = filled_buffer(obs, prioritized, args.capacity)
            t0 = time.perf_counter()
            for _ in range(3):  # the compilation happens here (or is read from the cache)
                learner.step(rb)
            warm = time.perf_counter() - t0
            load = os.getloadavg()[0]
            # the matmul rate and the per-shape floor are measured before and after the run
            # (the neighbours come and go; this VM's speed drifts by 1.5x within minutes):
            # the faster reading sets the floor, the stricter of the two
            rate0, shapes0 = matmul_rate(), shape_floor(gemms)
            ups, ups_mean = full_step_rate(learner, rb, prioritized, args.reps, args.trials)
            phases = split(learner, rb, prioritized, args.reps)
            rate1, shapes1 = matmul_rate(), shape_floor(gemms)
            rate = max(rate0, rate1)
            floor_simple = rate * 1e9 / f
            floor_shapes = 1.0 / min(shapes0, shapes1)
            drift = abs(rate0 - rate1) / rate
            row = {"obs": obs, "replay": "prioritized" if prioritized else "uniform",
                   "compiled": compiled, "first_steps_s": warm, "cpu": cpu,
                   "gflop_per_update_ours": f_ours / 1e9,
                   "capacity": len(rb), "threads": args.threads, "updates_per_s": ups,
                   "updates_per_s_whole_run": ups_mean, "gflop_per_update": f / 1e9,
                   "floor_simple": floor_simple, "floor_shapes": floor_shapes,
                   "frac_simple": ups / floor_simple, "frac_shapes": ups / floor_shapes,
                   "matmul_gflops": rate, "matmul_gflops_before_after": [rate0, rate1],
                   "load": load, "split_ms": phases}
            rows.append(row)
            print(f"obs {obs:3d} {row['replay']:11s} {'compiled' if compiled else 'eager':8s}: "
                  f"{ups:6.1f} upd/s (whole run {ups_mean:5.1f}) "
                  f"| matmul {rate:4.1f} GFLOP/s, load {load:.1f} | floor {floor_simple:6.1f} "
                  f"(matmul rate) {floor_shapes:6.1f} (per-shape) -> "
                  f"{100 * ups / floor_simple:4.0f} % "
                  f"/ {100 * ups / floor_shapes:4.0f} % | " + " ".join(
                      f"{k} {v:.2f}" for k, v in phases.items()) + " ms"
                  + (f" | matmul rate moved {100 * drift:.0f} % during the row "
                     f"({rate0:.1f} -> {rate1:.1f}): the machine's speed changed"
                     if drift > 0.1 else ""), flush=True)
            del rb
    if args.out is not None:
        print("wrote", write_json(args.out / f"learner_throughput_{args.threads}t.json", rows))


if __name__ == "__main__":
    main()
