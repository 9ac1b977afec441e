"""End to end: D4PG learns to inspect a 1-quad, 2 x 2-tile area (collect -> n-step ->
prioritised replay -> update), judged by the deterministic policy on fixed starts."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.collectors import Collector
from torchrl.envs.utils import ExplorationType, set_exploration_type

from runway_rl.d4pg import (
    D4PGLearner,
    GaussianExploration,
    TransitionBuilder,
    make_actor,
    make_critic,
    make_replay_buffer,
    support_bounds,
)
from runway_rl.demos import demonstration_transitions, make_demo_buffer
from runway_rl.envs import RunwayInspectionEnv, preset

MAX_STEPS = 30  # 6 s
# collector batches of 160 frames, 12 updates each once the replay holds 500 transitions.
# Measured on seeds 0-5 (evaluation success at 300 / 400 / 500 batches): 0.53-1.0 /
# 0.91-1.0 / 0.97-1.0, so at 500 the bar of 0.8 holds with a margin whatever the seed.
ITERATIONS = 500
EARLY = 150  # where demonstrations have made the difference (test below)


def task(batch_size, seed):
    cfg = preset("indoor", tiles_long=2, tiles_wide=2, n_agents=1, delay_steps=0,
                 max_steps=MAX_STEPS)
    return RunwayInspectionEnv(cfg, batch_size=batch_size, seed=seed)


def evaluate(actor, n=32):
    """Deterministic episodes from n fixed starts: (success rate, mean tiles inspected)."""
    env = task(n, seed=123)
    g = torch.Generator().manual_seed(7)
    starts = (torch.rand(n, 1, 2, generator=g) * 2 - 1) * env.init_half_extent
    td = env.reset(TensorDict({"agents": TensorDict({"position": starts}, [n, 1])}, [n]))
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        ro = env.rollout(MAX_STEPS, actor, tensordict=td, auto_reset=False,
                         break_when_any_done=False, break_when_all_done=True)
    covered = ro["next", "inspected"].flatten(-2)  # [n, T, 4]
    success = covered.all(-1).any(-1).float().mean()
    tiles = covered[:, -1].float().sum(-1).mean()
    return float(success), float(tiles)


def train_two_by_two(seed: int, batches: tuple[int, ...], demos: str | None = None) -> dict:
    """D4PG on the 2 x 2 task: collector batches of 160 frames, 12 updates each once the
    replay holds 500 transitions (a quarter of each batch from ``demos``' flights, with
    Q-filtered behaviour cloning, when given). Returns {batch: (success, tiles)} at the
    given batch counts and "before" (the untrained policy)."""
    torch.manual_seed(seed)
    env = task(16, seed=seed)
    hidden = (64, 64)
    actor = make_actor(env.obs_dim, env.agent_action_spec, hidden=hidden)
    critic = make_critic(env.obs_dim, 2, n_atoms=51, hidden=hidden)
    v_min, v_max = support_bounds(env.n_tiles, v_margin=0.5)
    learner = D4PGLearner(actor, critic, v_min=v_min, v_max=v_max, lr_actor=1e-4,
                          lr_critic=1e-3, target_eps=0.005, bc_weight=1.0)
    policy = GaussianExploration(actor, env.agent_action_spec, decay=0.98)
    builder = TransitionBuilder(gamma=0.95, n_steps=3)
    replay = make_replay_buffer(capacity=100_000, batch_size=256,
                                generator=torch.Generator().manual_seed(seed))
    flights = None
    if demos is not None:
        flights = make_demo_buffer(
            demonstration_transitions(env.cfg, demos, worlds=32, steps=60, seed=seed,
                                      builder=builder),
            256, generator=torch.Generator().manual_seed(seed + 1))
    out = {"before": evaluate(actor)}
    collector = Collector(env, policy, frames_per_batch=16 * 10, total_frames=-1,
                          auto_register_policy_transforms=False)
    episodes = 0
    try:
        for i, batch in enumerate(collector):
            episodes += int(batch["next", "done"].sum())
            policy.set_episode(episodes // 16)  # episodes per world
            replay.extend(builder(batch))
            if len(replay) >= 500:
                for _ in range(12):
                    learner.step(replay, flights, 0.25)
            if i in batches:
                out[i] = evaluate(actor)
            if i == max(batches):
                break
    finally:
        collector.shutdown()
    return out


@pytest.fixture(scope="module")
def plain_run() -> dict:
    return train_two_by_two(0, (EARLY, ITERATIONS))


@pytest.mark.slow
def test_d4pg_learns_to_inspect_a_two_by_two_area(plain_run):
    before, (success, tiles) = plain_run["before"], plain_run[ITERATIONS]
    assert before[0] == 0.0 and before[1] < 2.0  # the untrained policy does not solve it
    assert success >= 0.8, (success, tiles)  # seeds 0-5 at 500 batches: 0.97-1.0
    assert tiles >= 3.75, (success, tiles)  # of 4 (the untrained policy: 1.3)


@pytest.mark.slow
def test_demonstrations_make_it_learn_in_fewer_updates(plain_run):
    """Greedy's flights in a quarter of each batch (+ Q-filtered BC): solved after EARLY
    batches, where plain D4PG is not yet (seeds 0-5 at 150 batches: with 0.97-1.0,
    without 0.0-0.56)."""
    with_demos = train_two_by_two(0, (EARLY,), demos="greedy")[EARLY][0]
    without = plain_run[EARLY][0]
    assert with_demos >= 0.8, with_demos
    assert with_demos - without >= 0.3, (with_demos, without)
