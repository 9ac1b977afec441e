"""`TransitionBuilder`: collector batches -> flat per-agent n-step transitions.

Input: a rollout of batch [*L, T] (time LAST; L = [B] for one [B]-batched env or
[K, B] for K workers), with the "agents" group of batch [*L, T, Q]:

    ("agents", "observation") [*L, T, Q, O], ("agents", "action") [*L, T, Q, A]
    ("next", "agents", "observation" | "reward" [.., 1] | "alive" [.., 1] bool)
    ("next", "done" | "terminated") [*L, T, 1] bool

Output: batch [N] (N = kept agent-steps), keeping the ("agents", ...) nesting so the
same actor / critic modules run on it:

    ("agents", "observation") [N, O], ("agents", "action") [N, A]
    ("next", "agents", "observation") [N, O]  observation after k steps
    ("next", "agents", "reward") [N, 1]       sum_{i<k} gamma^i r_{t+i}
    ("next", "terminated") [N, 1] bool        terminated at step t+k−1 (end of window)
    ("next", "done") [N, 1] bool              a done (terminated or truncated) at t+k−1
    "gamma" [N, 1]                            gamma^k
    "steps_to_next_obs" [N, 1] int64          k, 1 <= k <= n

The sums and the shift of the next observation are TorchRL's ``MultiStep`` applied
per agent (the agent dimension is moved before time, so every agent is a separate
trajectory). Hand-written around it: MultiStep leaves the done keys at the *start* of
the window and its "nonterminal" flag is wrong for windows that end in a truncation or
at the batch edge, so copies of "terminated" / "done" are stored under a non-done key,
("next", "window", ...), which MultiStep shifts to the window's end like the observation.

Windows end early (k < n) at a done (termination: no bootstrap; truncation: bootstrap),
at the last step before a quad fails (bootstrap from its last working observation:
failures are exogenous, the critic learns the value of a working quad), and at the end
of the batch: there the window bootstraps from the last available next observation with
gamma^k, k actually taken. That is a valid k-step Bellman target (same fixed point),
so no transition is dropped; only the effective n is smaller for the last n−1 steps of
a batch. (The alternative, MultiStepTransform inside the buffer, would store whole
trajectories per world and sample per agent later; not needed here.)

Transitions are kept only where the quad is still alive after the step
(("next", "agents", "alive")): a failed (parked) quad's steps never reach the buffer.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data.postprocs import MultiStep

OBS = ("agents", "observation")
ACTION = ("agents", "action")
REWARD = ("agents", "reward")
ALIVE = ("agents", "alive")


class TransitionBuilder:
    """Turn a [*L, T] multi-agent rollout into flat n-step transitions [N].

    Args:
        gamma: discount per step, in (0, 1].
        n_steps: maximum window length n >= 1 (paper: 5; authors' code: 2).
    """

    def __init__(self, gamma: float, n_steps: int):
        if not isinstance(gamma, (int, float)) or not 0.0 < gamma <= 1.0:
            raise ValueError(f"gamma must lie in (0, 1] (got {gamma!r})")
        if not isinstance(n_steps, int) or isinstance(n_steps, bool) or n_steps < 1:
            raise ValueError(f"n_steps must be an integer >= 1 (got {n_steps!r})")
        self.gamma, self.n_steps = float(gamma), n_steps
        self.multistep = MultiStep(gamma=self.gamma, n_steps=n_steps)
        self.multistep.reward_keys = [REWARD]
        self.multistep.mask_key = None

    def per_agent(self, rollout: TensorDictBase) -> TensorDictBase:
        """The keys D4PG needs, one trajectory per agent: batch [*L, Q, T].

        "done" here is the segment boundary for MultiStep: the world's done, or the
        quad failing at the next step (so no window runs into the failure).
        """
        if rollout.batch_dims < 1:
            raise ValueError("rollout must have a time dimension (batch [..., T])")
        for key in (OBS, ACTION, ("next", *OBS), ("next", *REWARD), ("next", *ALIVE),
                    ("next", "done"), ("next", "terminated")):
            if key not in rollout.keys(True):
                raise ValueError(f"rollout lacks the entry {key!r}")
        lead, t = rollout.batch_size[:-1], rollout.batch_size[-1]
        agents = rollout.get("agents")
        if agents.batch_dims != rollout.batch_dims + 1:
            raise ValueError(f"the 'agents' group must have batch [*L, T, Q]; got "
                             f"{list(agents.batch_size)} under a rollout of "
                             f"{list(rollout.batch_size)}")
        q = agents.batch_size[-1]
        nxt = rollout.get("next")

        def per_q(x: torch.Tensor) -> torch.Tensor:  # [*L, T, Q, ...] -> [*L, Q, T, ...]
            return x.transpose(len(lead), len(lead) + 1)

        def world(x: torch.Tensor) -> torch.Tensor:  # [*L, T, 1] -> [*L, Q, T, 1]
            return x.reshape(*lead, 1, t, 1).expand(*lead, q, t, 1)

        alive = per_q(nxt.get(ALIVE)).reshape(*lead, q, t, 1).bool()
        # the quad fails during step t+1: end its segment at t (the batch edge ends it anyway)
        fails_next = torch.zeros_like(alive)
        fails_next[..., :-1, :] = alive[..., :-1, :] & ~alive[..., 1:, :]
        world_done = world(nxt.get("done").bool())
        return TensorDict({
            "agents": {"observation": per_q(agents.get("observation")),
                       "action": per_q(agents.get("action"))},
            "next": {"agents": {"observation": per_q(nxt.get(OBS)),
                                "reward": per_q(nxt.get(REWARD))},
                     "done": world_done | fails_next,
                     # not done keys: MultiStep gathers these at the window's end
                     "window": {"terminated": world(nxt.get("terminated").bool()),
                                "done": world_done}},
            "alive": alive,
        }, batch_size=(*lead, q, t))

    def __call__(self, rollout: TensorDictBase) -> TensorDictBase:
        """Flat n-step transitions [N] of the quads that were alive after each step."""
        td = self.multistep(self.per_agent(rollout))  # sums rewards, shifts "next" by k−1
        nxt = td.get("next")
        out = TensorDict({
            "agents": td.get("agents"),
            "next": {"agents": nxt.get("agents").exclude("original_reward"),
                     "terminated": nxt.get(("window", "terminated")),
                     "done": nxt.get(("window", "done"))},
            "gamma": td.get("gamma").unsqueeze(-1).to(nxt.get(REWARD).dtype),
            "steps_to_next_obs": td.get("steps_to_next_obs").unsqueeze(-1),
        }, batch_size=td.batch_size)
        return out[td.get("alive").squeeze(-1)]
