"""Fly a demonstrator and turn its flights into training transitions.

The demonstrator runs in the training env (same task, kinematics or whatever the run
trains in, failures drawn as in training) over B worlds for T steps each; worlds that
finish restart at once (TorchRL's ``rollout`` with partial resets), exactly like a
collector batch, and the run's own ``TransitionBuilder`` makes the n-step windows (a
failed quad's steps excluded). Only the env's observation enters the transitions: the
learned policy never sees the demonstrator.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from runway_rl.d4pg.replay import make_replay_buffer
from runway_rl.d4pg.transitions import TransitionBuilder
from runway_rl.envs import RunwayConfig, RunwayInspectionEnv
from runway_rl.guidance import make_guidance

ACTION = ("agents", "action")


class DemoGuidance(TensorDictModuleBase):
    """A classical guidance with optional Gaussian noise on its commands.

    noise: std as a fraction of a_max (0 = the guidance as is); the noisy command is
    clipped to ±a_max. Noise widens the states and actions the critic sees around the
    demonstration; the guidance itself replans from whatever state results.
    """

    def __init__(self, guidance: TensorDictModuleBase, accel_max: float, noise: float = 0.0,
                 generator: torch.Generator | None = None):
        super().__init__()
        if not noise >= 0:
            raise ValueError(f"demos.noise must be >= 0 (got {noise!r})")
        self.guidance, self.a_max, self.noise, self.generator = guidance, accel_max, noise, generator
        self.in_keys, self.out_keys = guidance.in_keys, guidance.out_keys

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        td = self.guidance(td)
        if self.noise > 0:
            a = td.get(ACTION)
            eps = torch.randn(a.shape, generator=self.generator, dtype=a.dtype) * (
                self.noise * self.a_max)
            td.set(ACTION, (a + eps).clamp(-self.a_max, self.a_max))
        return td


def demonstration_transitions(env_cfg: RunwayConfig, guidance: str, *, worlds: int,
                              steps: int, seed: int, builder: TransitionBuilder,
                              noise: float = 0.0, **guidance_kwargs) -> TensorDictBase:
    """n-step transitions [N] of ``guidance`` flying ``worlds`` worlds for ``steps`` steps
    each (episodes restart as they finish), in the format of ``TransitionBuilder``.

    guidance: a name of ``runway_rl.guidance.GUIDANCES`` (e.g. "planner", "greedy");
    guidance_kwargs go to its constructor (e.g. replan="step" for the planner)."""
    if worlds < 1 or steps < 1:
        raise ValueError(f"demos.worlds and demos.steps must be >= 1 (got {worlds}, {steps})")
    env = RunwayInspectionEnv(env_cfg, batch_size=worlds, seed=seed)
    pilot = DemoGuidance(make_guidance(guidance, env_cfg, **guidance_kwargs),
                         env_cfg.accel_max, noise, torch.Generator().manual_seed(seed))
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        rollout = env.rollout(steps, pilot, break_when_any_done=False,
                              break_when_all_done=False)
    return builder(rollout)


def make_demo_buffer(transitions: TensorDictBase | None, batch_size: int,
                     capacity: int | None = None, generator: torch.Generator | None = None):
    """A uniform TorchRL replay buffer holding exactly ``transitions`` (or, with
    ``transitions=None``, empty with room for ``capacity`` items, to ``loads`` into)."""
    size = capacity if transitions is None else transitions.numel()
    buffer = make_replay_buffer(capacity=max(1, size), batch_size=batch_size,
                                prioritized=False, generator=generator)
    if transitions is not None:
        buffer.extend(transitions)
    return buffer
