"""Rollout planner: one step of lookahead over the receding-horizon coverage planner.

A rollout policy in Bertsekas' sense: at every step, for every world, a few candidate
commands are each flown in a copy of the world — the candidate now, then the coverage
planner replanning every step (``replan="step"``) to the end — and the candidate that
finishes first is sent (the planner's own command wins ties). The base planner keeps no
state between steps, so the one-step lookahead can only be faster than it from any
state (the cost improvement of rollout policies), and the command is still a function of
the state: a DAgger teacher (``demos.guidance=rollout``).

Candidates per world: the planner's own command, then for each working quad in turn the
eight bang-bang directions (each axis −a_max, 0 or +a_max, not both 0) with the other
quads on the planner's command: 1 + 8·Q copies, each flown to the end at every step (a
few seconds per step for 256 worlds on one core, where the planner takes ~2 ms), or until it
is ``prune_slack`` steps behind its world's first finisher: it can no longer be chosen.

With ``policy`` (a trained actor built by ``make_actor``; the copies run its MLP) the base is
that policy instead of the planner: its own command is candidate 0, and it flies the copies
to the end (``python -m runway_rl.evaluate guidance=rollout run=RUN``): the same one-step
improvement, over a learned policy.

The copies start from what the guidance knows: the positions, velocities, tiles and alive
flags it reads, the commands it sent (the delay line; DAgger's labeller feeds it the env's)
and the integral controller's state recovered from the last velocity change, as the
planner's own prediction does. No failure is scheduled in the copies: the future is not
known.
"""

from __future__ import annotations

import math
from time import perf_counter

import torch
from tensordict import TensorDictBase

from runway_rl.envs.config import RunwayConfig
from runway_rl.guidance.base import ALIVE, Guidance
from runway_rl.guidance.planner import CoveragePlanner

ACTION = ("agents", "action")
# steps: the default prune_slack, so label_gain is exact up to it; DAgger's weight on a decisive
# label stops growing there (demos.dagger_gain_weight)
GAIN_CAP = 5
POS, VEL = ("agents", "position"), ("agents", "velocity")
OBS = ("agents", "observation")


def bang_bang_directions(a_max: float) -> torch.Tensor:
    """The eight commands [8, 2] m/s² with each axis in {−a_max, 0, +a_max}, not both 0."""
    d = [(x, y) for x in (-a_max, 0.0, a_max) for y in (-a_max, 0.0, a_max) if (x, y) != (0, 0)]
    return torch.tensor(d)


class RolloutPlanner(Guidance):
    """One-step lookahead over ``CoveragePlanner(replan="step")`` (see module docstring).

    Args:
        cfg: the task.
        margin, backoff, orders, axis_hold: the base planner's (``CoveragePlanner``).
        compact_every: steps between droppings of the finished copies (their cost is known).
        policy: a trained actor (``make_actor``) as the base instead of the planner (None: the
            planner); the copies run its MLP, bit-equal to the TensorDict actor.
        prune_slack: steps: a copy still flying that many steps after its world's first
            finisher is stopped at the next compaction (it cannot be chosen; its cost then
            reads as not finished), so a candidate after which the base flies on to the end
            of the episode costs a few steps, not the rest of the episode. The choice is the
            same as without pruning, and ``label_gain`` exact up to the slack (above it:
            slack + 1). None: every copy flies to the end.
        budget_s: wall-clock seconds a decision may take (None: no limit; the ground station
            sets one, ``guide rollout_budget``). The copies fly in step, so a world with a
            finished copy when it runs out has its exact choice; a world none of whose copies
            has finished gets the base's own command (counted in ``fallbacks``). The flight
            then depends on the machine's speed: evaluations and lockstep runs set none.
    """

    def __init__(self, cfg: RunwayConfig, margin: float = 0.3, backoff: float = 0.05,
                 orders: str = "all", axis_hold: float = 0.0, compact_every: int = 4,
                 policy=None, prune_slack: int | None = GAIN_CAP,
                 budget_s: float | None = None):
        super().__init__(cfg)
        if budget_s is not None and (isinstance(budget_s, bool) or
                                     not isinstance(budget_s, (int, float)) or
                                     not math.isfinite(budget_s) or budget_s <= 0):
            raise ValueError(f"budget_s must be a number of seconds > 0 or None, got {budget_s!r}")
        self.budget_s = None if budget_s is None else float(budget_s)
        self.unset = 10 * cfg.max_steps  # steps: the cost of a copy that did not finish
        self.decisions = 0  # worlds decided since reset()
        self.fallbacks = 0  # of which the budget ran out before any of its copies finished
        self.last_fallbacks = 0  # of them, in the last decision
        self.out_of_time = False  # whether the last decision ran out of its budget
        if prune_slack is not None and (isinstance(prune_slack, bool) or
                                        not isinstance(prune_slack, int) or prune_slack < 0):
            raise ValueError(f"prune_slack must be an integer >= 0 or None, got {prune_slack!r}")
        self.prune_slack = prune_slack
        self.policy = policy
        # the actor as a tensor function, so the copies' steps skip the
        # TensorDict modules' dispatch (~0.5 ms of ~3 ms per step of 9 copies, indoor 1Q on one
        # core). torchrl only where a policy flies: the planner needs none.
        self._act = None  # obs [N, O] -> action [N, A] m/s²
        if policy is not None:
            from runway_rl.d4pg.networks import tensor_policy

            self._act = tensor_policy(policy)  # (a ValueError if not a trained actor)
        if compact_every < 1:
            raise ValueError(f"compact_every must be >= 1, got {compact_every!r}")
        self.base_kwargs = {"margin": margin, "backoff": backoff, "replan": "step",
                            "orders": orders, "axis_hold": axis_hold}
        self.base = CoveragePlanner(cfg, **self.base_kwargs)  # (checks the arguments)
        self.compact_every = int(compact_every)
        self.directions = bang_bang_directions(cfg.accel_max)
        self._envs: dict[int, object] = {}
        self.rollout_steps = 0  # copy-steps flown so far (a measure of the compute)
        # steps [B] by which the last command sent finishes before the planner's own (0 where
        # that is the planner's): DAgger weighs these decisive labels (demos.dagger_gain_weight)
        self.label_gain: torch.Tensor | None = None

    def reset(self) -> None:
        """Forget every world's state; the decision counters start again."""
        super().reset()
        self.decisions = self.fallbacks = self.last_fallbacks = 0

    def tick_record(self) -> dict:
        """The ground station's flight-log fields of the last decision (``runtime.loop``)."""
        return {"lookahead_cut": True} if self.last_fallbacks else {}

    def summary_record(self) -> dict:
        """The ground station's summary fields: decisions out of budget, with one."""
        return {} if self.budget_s is None else {"lookahead_cut": self.fallbacks}

    # --------------------------------------------------------------- copies
    def _env(self, n: int):
        from runway_rl.envs.runway_env import RunwayInspectionEnv

        if n not in self._envs:
            # one env per batch size: with one world at the ground station the compactions
            # ask for every size up to 1 + 8·Q; a bound of 8 rebuilt them every tick (~3 ms
            # each)
            if len(self._envs) >= 32:
                self._envs.clear()
            self._envs[n] = RunwayInspectionEnv(self.cfg, batch_size=n)
        return self._envs[n]

    def _copies(self, td: TensorDictBase, k: int):
        """An env of B·k worlds, each world of td repeated k times (consecutive)."""
        from runway_rl.envs.state import WorldState, transposed

        c = self.cfg
        pos, vel = td.get(POS), td.get(VEL)
        b, q = pos.shape[:2]
        acc_prev = (vel - self.last_vel) / c.dt
        tiles = (td.get("inspected") | ~self.mask).reshape(b, -1).to(pos.dtype)
        alive = td.get(ALIVE).reshape(b, q)
        known = WorldState(
            pos=pos, vel=vel, pos_t=transposed(pos), history=self.history,
            force=c.mass * acc_prev, acc_meas=acc_prev, tiles=tiles, tiles_sum=tiles.sum(1),
            inspected=td.get("inspected"), alive=alive,
            fail_step=torch.full((b, q), -1, dtype=torch.int64),
            steps=td.get("step_count").reshape(b), failures=not bool(alive.all()))
        env = self._env(b * k)
        env._s = known.rows(torch.arange(b).repeat_interleave(k))
        return env

    def _base(self, env, history, last_vel):
        """The base planner, its state set for env's worlds (it keeps none between steps
        but the delay line and the last velocity); or the policy (td -> td with the action)."""
        if self.policy is not None:
            return self._policy_step
        self.base._alloc(env.n_worlds, env.n_agents, env.pos)
        self.base.history, self.base.last_vel = history.clone(), last_vel.clone()
        return self.base

    def _policy_step(self, td: TensorDictBase) -> TensorDictBase:
        with torch.no_grad():
            td.set(ACTION, self._act(td.get(OBS)))
        return td

    def finish_steps(self, td: TensorDictBase, first: torch.Tensor) -> torch.Tensor:
        """Steps [B, K] until every tile is inspected, for each world of td and candidate
        first command first [B, K, Q, 2] m/s², the base planner flying after it (10 ×
        max_steps where it does not finish in the episode, or was pruned: ``prune_slack``)."""
        b, k, q = first.shape[:3]
        n = b * k
        deadline = None if self.budget_s is None else perf_counter() + self.budget_s
        self.out_of_time = False
        env = self._copies(td, k)
        last_vel, step0 = env.vel.clone(), env.steps.clone()
        unset = self.unset
        cost = torch.full((n,), unset, dtype=torch.long)
        out = env._output(reward=None)
        out.set(ACTION, first.reshape(n, q, 2))
        idx = torch.arange(n)  # the copies still in env
        planner, t = None, 0
        while True:
            nxt = env.step(out).get("next")
            self.rollout_steps += idx.numel()
            t += 1
            new = nxt.get("terminated").reshape(-1) & (cost[idx] == unset)
            cost[idx[new]] = env.steps[new] - step0[idx[new]]
            flying = cost[idx] == unset
            if self.prune_slack is not None:  # (every copy has flown t steps)
                first_done = cost.view(b, k).min(1).values  # [B] unset while none finished
                flying &= first_done[idx // k] + self.prune_slack >= t
            if not bool(flying.any()) or int(env.steps.max()) >= self.cfg.max_steps:
                break
            if deadline is not None and perf_counter() > deadline:
                self.out_of_time = True  # unfinished copies read as not finished
                break
            if planner is None:  # after the candidates: the base planner flies
                planner = self._base(env, env.history, last_vel)
            elif t % self.compact_every == 0 and not bool(flying.all()):
                # drop the finished copies; a fresh receding planner keeps no state but
                # the delay line and the last velocity
                keep = flying.nonzero().squeeze(-1)
                sub = self._env(keep.numel())
                sub._s = env._s.rows(keep)
                if self.policy is None:  # (a policy keeps no state at all)
                    planner = self._base(sub, planner.history[keep], planner.last_vel[keep])
                env, nxt, idx = sub, nxt[keep], idx[keep]
            out = planner(nxt)
        return cost.view(b, k)

    # -------------------------------------------------------------- control
    def control(self, td: TensorDictBase, pos, vel, path, fresh) -> torch.Tensor:
        b, q = pos.shape[:2]
        alive = td.get(ALIVE).reshape(b, q)
        own = self._copies(td, 1)
        base = self._base(own, self.history, self.last_vel)(own._output(reward=None)
                                                            ).get(ACTION)  # [B, Q, 2]
        # quad i on each of the 8 directions, the others on the base's command
        varied = torch.eye(q, dtype=torch.bool).view(1, q, 1, q, 1)  # [1, i, 1, Q, 1]
        turns = torch.where(varied, self.directions.to(base).view(1, 1, -1, 1, 2),
                            base.view(b, 1, 1, q, 2))  # [B, i, 8, Q, 2]
        first = torch.cat([base.unsqueeze(1), turns.reshape(b, -1, q, 2)], dim=1)  # [B, 1+8Q, Q, 2]
        # a failed quad's candidates are the base's: the env ignores its command anyway
        first = torch.where(alive.view(b, 1, q, 1), first, base.unsqueeze(1))
        cost = self.finish_steps(td, first)
        best = cost.argmin(1)  # the first minimum: the base's own command on ties
        fastest = cost.min(1).values
        self.decisions += b
        # no copy finished in time: argmin is 0, the base's own command
        self.last_fallbacks = int((fastest == self.unset).sum()) if self.out_of_time else 0
        self.fallbacks += self.last_fallbacks
        own_cost = cost[:, 0]
        if self.prune_slack is not None:  # a pruned base reads as slack + 1 steps behind
            own_cost = own_cost.clamp_max(fastest + self.prune_slack + 1)
        self.label_gain = (own_cost - fastest).float()
        return first[torch.arange(b), best]


__all__ = ["RolloutPlanner", "bang_bang_directions"]
