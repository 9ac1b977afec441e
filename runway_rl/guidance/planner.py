"""Coverage planner with replanning: balanced stripes, boustrophedon sweeps that turn
early, and a new plan whenever a quad fails.

Planning (``partition.plan_sweeps``) happens when an episode starts and when a quad
fails, for those worlds only, from the tiles still pending and the working quads'
predicted states. Each quad then walks its list of turning points (TPs) with per-step
tensor control over [B, Q]:

* a TP is done once, for each of its (up to two) lanes, the oscillation coordinate has
  passed the lane's extreme while the advance coordinate was inside that lane, first for
  the lane before the boundary, then for the lane after it (judged on the predicted
  state, i.e. once the commands already sent make it happen); a lane with no pending
  tile left — inspected by anyone, counting what the sent commands will inspect —
  needs nothing, and TPs between two such lanes are skipped;
* the oscillation axis flies time-optimally to the TP's turning coordinate and stops
  there (``control.accel_to``);
* the advance axis is paced to cross the TP's boundary when the oscillation axis is
  at its turn (speed = distance / the oscillation axis's time to go), never faster than
  lets it cross at the planned speed, and backs up if it crossed too early;
* when its TPs are done, a quad helps with whatever is left, greedily
  (``targets.greedy_targets``), so that every tile is eventually inspected (the
  failure-intolerant variant, ``fault_tolerant=False``, holds its position instead).
"""

from __future__ import annotations

from dataclasses import fields

import torch
from tensordict import TensorDictBase

from runway_rl.envs.config import RunwayConfig
from runway_rl.guidance.base import ALIVE, Guidance
from runway_rl.guidance.control import accel_to, min_time_stop
from runway_rl.guidance.greedy import fly_to
from runway_rl.guidance.partition import ORDERS, SweepPlan, plan_sweeps
from runway_rl.guidance.targets import greedy_targets, tile_boxes


def _take(t: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """t [B, Q, K, ...] at idx [B, Q] -> [B, Q, ...]."""
    shape = idx.shape + (1,) + t.shape[3:]
    return t.gather(2, idx.view(*idx.shape, 1, *([1] * (t.dim() - 3))).expand(shape)).squeeze(2)


_FIELDS = tuple(f.name for f in fields(SweepPlan))


class CoveragePlanner(Guidance):
    """Fault-tolerant coverage planner (see module docstring).

    Args:
        cfg: the task.
        margin: fraction of a tile by which the turns go past the extreme tiles' inner
            edges (slack for the turn's timing).
        backoff: fraction of a lane the advance axis backs up into when it crossed a
            boundary too early.
        replan: "event" plans when an episode starts and when a quad fails, then follows
            the plan; "step" replans every step from the current state (receding
            horizon: no state kept between steps but the delay line of sent commands,
            so the command is a function of what the quads' observations hold; 4x the
            compute per step; see ``orders`` for two quads). Its plans credit a quad with
            the lane it is in (``plan_sweeps(in_lane=True)``): as fast as "event" with one
            quad (256 worlds of seed 999, dynamics mode: indoor 11.58 / 11.58 s, outdoor
            32.23 / 32.31 s at margins 0.3 / 0.2) and within 0.1 s with two
            (``benchmarks/teacher_speed.py``; ``lane_credit``).
        fault_tolerant: False makes the failure-intolerant planner: it never splits the
            area anew after a quad fails — a world keeps the plan it had when the failure
            happened (with replan "event", the plan of the episode's start; with "step", the
            plan of the last step every quad worked) — and a quad done with its own region
            holds its position instead of helping, so the failed quad's tiles stay pending.
            (Replanning every step also after the failure re-splits what is left, so the
            working quad takes over the failed one's lanes bit by bit: 75 % of 16 outdoor
            2Q flights with quad 0 failing at 5 s finished.) While every quad works, "step"
            is a function of the state; after a failure the kept plan is state it is not.
        orders: "all" tries every order of the quads along the stripes (Q <= 3) and keeps
            the one of least estimated makespan; "position" keeps the quads' order along
            the advance axis. Replanning every step with "all", two quads swap regions back
            and forth mid-flight (near-equal estimates; each swap reverses both); with
            "position" they do not, and the plans are faster even once (64 worlds of seed
            999, dynamics mode, "step" / "event": indoor 2Q 7.2 / 6.8 s against 8.1 / 7.0 s
            at margin 0.1; outdoor 2Q 19.9 / 18.8 s against 20.2 / 19.0 s at 0.2).
        axis_hold: s by which the other advance axis must be estimated faster than the
            area's own (the axis a quad at rest at the area's centre would take) to be
            chosen. Replanning every step, near-equal estimates switch the axis back and
            forth (indoor 2Q: in 3.5 % of the steps; 0 with 1 s, at the same 6.9 s).
        lane_credit: plans credit a quad with the lane it is in (``plan_sweeps(in_lane=)``);
            None (default): when replanning every step. "event" keeps it off, so the
            baseline of every table stays as it was measured.
    """

    REPLAN = ("event", "step")

    def __init__(self, cfg: RunwayConfig, margin: float = 0.1, backoff: float = 0.05,
                 replan: str = "event", fault_tolerant: bool = True, orders: str = "all",
                 axis_hold: float = 0.0, lane_credit: bool | None = None):
        super().__init__(cfg)
        if not 0 <= margin < 0.5:
            raise ValueError(f"margin must lie in [0, 0.5), got {margin!r}")
        if not 0 <= backoff < 1:
            raise ValueError(f"backoff must lie in [0, 1), got {backoff!r}")
        if replan not in self.REPLAN:
            raise ValueError(f"replan must be one of {self.REPLAN}, got {replan!r}")
        self.margin, self.backoff, self.replan = float(margin), float(backoff), replan
        if orders not in ORDERS:
            raise ValueError(f"orders must be one of {ORDERS}, got {orders!r}")
        if not axis_hold >= 0:
            raise ValueError(f"axis_hold must be >= 0 s, got {axis_hold!r}")
        self.fault_tolerant, self.orders = bool(fault_tolerant), orders
        self.lane_credit = replan == "step" if lane_credit is None else bool(lane_credit)
        self.axis_bias = 0.0 if axis_hold == 0 else float(axis_hold) * (
            1.0 if self._area_axis() == 1 else -1.0)
        self._boxes = tile_boxes(self.edges_x, self.edges_y)
        self.plan: SweepPlan | None = None
        self.n_plans = 0  # planning events so far (worlds planned, summed)

    # ------------------------------------------------------------------ state
    def alloc_state(self, b, q, like) -> None:
        self.idx = torch.zeros(b, q, dtype=torch.long, device=like.device)
        self.done_before = torch.zeros(b, q, dtype=torch.bool, device=like.device)
        self.prev_alive = torch.ones(b, q, dtype=torch.bool, device=like.device)
        self.plan = None

    def _replan(self, worlds: torch.Tensor, pending: torch.Tensor, pos, vel, alive) -> None:
        """Plan the worlds where worlds [B] is True and splice them into the plan."""
        c = self.cfg
        sub = worlds.nonzero(as_tuple=True)[0]
        b = pending.shape[0]
        new = plan_sweeps(pending[sub].view(-1, c.tiles_long, c.tiles_wide), pos[sub],
                          vel[sub], alive[sub], self.edges_x.to(pos), self.edges_y.to(pos),
                          a_max=c.accel_max, v_max=c.vel_max, margin=self.margin,
                          orders=self.orders, axis_bias=self.axis_bias,
                          in_lane=self.lane_credit)
        self.n_plans += int(sub.numel())
        old = self.plan if self.plan is not None else _blank_like(new, b)
        for name in _FIELDS:
            getattr(old, name)[sub] = getattr(new, name)
        self.plan = old
        self.idx[sub] = 0
        self.done_before[sub] = False

    def _area_axis(self) -> int:
        """The advance axis of one quad at rest at the area's centre, all tiles pending."""
        c = self.cfg
        pending = self.mask.view(1, c.tiles_long, c.tiles_wide)
        centre = torch.zeros(1, 1, 2)
        plan = plan_sweeps(pending, centre, centre, torch.ones(1, 1, dtype=torch.bool),
                           self.edges_x, self.edges_y, a_max=c.accel_max, v_max=c.vel_max,
                           margin=self.margin)
        return int(plan.axis[0])

    # ---------------------------------------------------------------- control
    def control(self, td: TensorDictBase, pos, vel, path, fresh) -> torch.Tensor:
        c = self.cfg
        b, q = pos.shape[:2]
        alive = td.get(ALIVE).reshape(b, q)
        pending = self.pending_after(td.get("inspected"), path, alive)  # [B, T]
        failed = (self.prev_alive & ~alive).any(-1) & self.fault_tolerant
        self.prev_alive = alive.clone()
        replan = fresh | failed
        if self.plan is None:
            replan = torch.ones_like(replan)
        elif self.replan == "step":  # every step; intolerant: only while every quad works
            replan = torch.ones_like(replan) if self.fault_tolerant else replan | alive.all(-1)
        if replan.any():
            self._replan(replan, pending, pos, vel, alive)
        p = self.plan
        ax = p.axis.view(b, 1).expand(b, q)
        pa = torch.where(ax == 0, pos[..., 0], pos[..., 1])
        po = torch.where(ax == 0, pos[..., 1], pos[..., 0])
        va = torch.where(ax == 0, vel[..., 0], vel[..., 1])
        vo = torch.where(ax == 0, vel[..., 1], vel[..., 0])
        k_max = p.lanes.shape[2]
        k = torch.arange(k_max, device=pos.device).view(1, 1, -1)
        # lanes with pending tiles, along the world's advance axis: [B, max(S_L, S_W)]
        grid = pending.view(b, c.tiles_long, c.tiles_wide)
        n_l = max(c.tiles_long, c.tiles_wide)
        by_x = torch.nn.functional.pad(grid.any(-1), (0, n_l - c.tiles_long))
        by_y = torch.nn.functional.pad(grid.any(1), (0, n_l - c.tiles_wide))
        lane_open = torch.where(p.axis.view(b, 1) == 0, by_x, by_y)
        open_ = lane_open.gather(1, p.lanes.clamp_min(0).flatten(1)).view(p.lanes.shape)
        open_ = open_ & (p.lanes >= 0)  # [B, Q, K, 2]: the lane still has pending tiles
        for _ in range(2):  # the current TP may finish, then the scan skips done ones
            i = self.idx.clamp_max(k_max - 1)
            met_b, met_a = self._lane_met(p, i, pa, po)
            ob, oa = _take(open_, i).unbind(-1)
            self.done_before |= ~ob | met_b
            finished = self.done_before & (~oa | met_a) & (self.idx < p.n_tp)
            self.idx = self.idx + finished.long()
            self.done_before &= ~finished
            cand = open_.any(-1) & (k >= self.idx.unsqueeze(-1)) & (k < p.n_tp.unsqueeze(-1))
            nxt = torch.where(cand.any(-1), cand.to(torch.int8).argmax(-1), p.n_tp)
            self.done_before &= nxt == self.idx
            self.idx = nxt
        sweeping = (self.idx < p.n_tp) & alive
        i = self.idx.clamp_max(k_max - 1)
        ob, oa = _take(open_, i).unbind(-1)
        need_before, need_after = ob & ~self.done_before, oa

        target, side = _take(p.target, i), _take(p.side, i)
        acc_o, acc_a = self._sweep(p, i, pa, va, po, vo, target, side, need_before, need_after)
        acc = torch.stack([torch.where(ax == 0, acc_a, acc_o),
                           torch.where(ax == 0, acc_o, acc_a)], dim=-1)
        if not self.fault_tolerant:  # done with its region: stop and hold position
            return torch.where(sweeping.unsqueeze(-1), acc, fly_to(pos, pos, vel, 0.0, c))
        helping = alive & ~sweeping
        if helping.any():  # quads done with their sweep help greedily with what is left
            boxes = tuple(t.to(pos.device, pos.dtype) for t in self._boxes)
            aim, _, has = greedy_targets(pos, vel, alive, pending, boxes,
                                         0.1 * min(c.tile_size), c.accel_max, c.vel_max)
            aim = torch.where(has.unsqueeze(-1), aim, pos)
            acc_help = fly_to(aim, pos, vel, 0.5 * c.vel_max, c)
            acc = torch.where(sweeping.unsqueeze(-1), acc, acc_help)
        return acc

    def _lane_met(self, p: SweepPlan, i, pa, po):
        """Whether the predicted state meets the requirement of the lane before / after
        the current TP's boundary: inside the lane and past its extreme. [B, Q] each."""
        g, side, w = _take(p.g, i), _take(p.side, i), p.width.view(-1, 1)
        dist = p.sigma * (g - pa)
        past_b, past_a = (side.unsqueeze(-1) * (po.unsqueeze(-1) - _take(p.bounds, i))
                          >= 0).unbind(-1)
        return past_b & (dist >= 0) & (dist <= w), past_a & (dist <= 0) & (dist >= -w)

    def _sweep(self, p: SweepPlan, i, pa, va, po, vo, target, side, need_before,
               need_after):
        """Oscillation- and advance-axis commands [B, Q] m/s² (see module docstring)."""
        c = self.cfg
        a, vm, dt = c.accel_max, c.vel_max, c.dt
        sigma = p.sigma
        g, v_pass = _take(p.g, i), _take(p.v_pass, i)
        w = p.width.view(-1, 1)
        z, u = sigma * pa, sigma * va  # progress coordinate and speed along the advance
        dist = sigma * g - z  # m still to go to the boundary (< 0: crossed)
        t_turn = min_time_stop(target - po, vo, a, vm).clamp_min(dt)
        beyond = (side * (po - _take(p.bounds, i)[..., 1])) >= 0  # past the after-lane's
        # one call for the four time-optimal laws: the turn, and the advance to g (at
        # <= v_pass), back behind g (crossed too early), back into the lane after g
        zero = torch.zeros_like(u)
        acc_o, to_g, back, stay = accel_to(
            torch.stack([target - po, dist, dist - self.backoff * w,
                         dist + w * (1 - self.backoff)]),
            torch.stack([vo, u, u, u]), torch.stack([zero, v_pass, zero, zero]), a, vm, dt)
        pace = ((dist / t_turn - u) / dt).clamp(-a, a)  # cross when the turn happens
        keep = ((v_pass - u) / dt).clamp(-a, a)
        before = torch.where(dist >= 0, torch.minimum(pace, to_g), back)
        ahead = torch.where(beyond, to_g, torch.minimum(pace, to_g))  # lane still ahead
        inside = torch.where(beyond, keep, torch.minimum(stay, keep))  # in the lane
        after = torch.where(dist >= 0, ahead, torch.where(dist >= -w, inside, stay))
        acc = torch.where(need_before, before, torch.where(need_after, after, keep))
        acc = torch.minimum(acc, (vm - u) / dt).clamp(-a, a)
        return acc_o, sigma * torch.maximum(acc, (-vm - u) / dt)


def _blank_like(new: SweepPlan, b: int) -> SweepPlan:
    def blank(t: torch.Tensor) -> torch.Tensor:
        return t.new_zeros((b,) + tuple(t.shape[1:]))
    return SweepPlan(axis=blank(new.axis), sigma=blank(new.sigma) + 1, n_tp=blank(new.n_tp),
                     g=blank(new.g), side=blank(new.side) + 1, bounds=blank(new.bounds),
                     target=blank(new.target), lanes=blank(new.lanes) - 1,
                     v_pass=blank(new.v_pass), width=blank(new.width) + 1,
                     start=blank(new.start), end=blank(new.end))


__all__ = ["CoveragePlanner"]
