"""Coverage planning: split the pending tiles into stripes and lay out the sweeps.

Run at the start of an episode and whenever a quad fails (rare events); vectorised
over worlds all the same. Written by hand (no TorchRL counterpart).

Vocabulary. The *advance axis* (x or y) is cut into *lanes*, the tile rows across it;
each lane's pending tiles span an interval along the other, *oscillation* axis. A sweep
over lanes i0 … i1 is a boustrophedon whose *turning points* (TPs) sit on the lane
boundaries g_i0 … g_(i1+1) at alternating extremes: while the advance coordinate crosses
boundary g, the oscillation coordinate is past the extreme tiles of both lanes that
meet there, so each TP inspects the end tiles of two lanes and each leg between TPs
crosses one lane. The oscillation axis moves rest-to-rest between TPs while the advance
axis keeps its speed: the quad turns early, at the boundary, instead of braking at the
end of a lane.

Regions: every working quad gets a contiguous run of lanes. The split minimises the
largest estimated completion time (approach from the quad's predicted state + one leg
per lane) by dynamic programming over split points, for each order of the quads along
the stripes (all orders for Q <= 3, else sorted by position; or always by position),
both advance axes and, per region, both sweep directions and starting extremes.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import torch

from runway_rl.envs.motion import min_time_stop, min_time_touch, rest_to_rest

INF = float("inf")


@dataclass
class SweepPlan:
    """Turning points of each quad, padded to K = lanes + 1; shapes [B, Q] / [B, Q, K]."""

    axis: torch.Tensor  # [B] long: 0 = advance along x, 1 = along y
    sigma: torch.Tensor  # [B, Q] ±1: direction of advance
    n_tp: torch.Tensor  # [B, Q] long: number of TPs (0 = nothing to sweep)
    g: torch.Tensor  # [B, Q, K] m: advance coordinate of the boundary
    side: torch.Tensor  # [B, Q, K] ±1: extreme to reach (−1 low, +1 high)
    bounds: torch.Tensor  # [B, Q, K, 2] m: oscillation coordinate each lane needs passed
    target: torch.Tensor  # [B, Q, K] m: where the oscillation axis turns (past both)
    lanes: torch.Tensor  # [B, Q, K, 2] long: lane before / after the boundary, −1 none
    v_pass: torch.Tensor  # [B, Q, K] m/s: advance speed wanted when crossing
    width: torch.Tensor  # [B] m: lane width along the advance axis
    start: torch.Tensor  # [B, Q] long: the quad's region is lanes [start, end) ...
    end: torch.Tensor  # [B, Q] long: ... of the advance axis


@dataclass
class _Lanes:
    """Per-lane data for one choice of advance axis (shapes [B, n])."""

    axis: int
    n: int
    g: torch.Tensor  # [n + 1] m
    width: float
    nonempty: torch.Tensor
    kmin: torch.Tensor
    kmax: torch.Tensor
    lo_in: torch.Tensor  # m: a point below this touches the lowest pending tile
    hi_in: torch.Tensor  # m: a point above this touches the highest pending tile
    tgt_lo: torch.Tensor
    tgt_hi: torch.Tensor
    leg: torch.Tensor  # s: estimated time to sweep the lane


def _lanes(pending: torch.Tensor, axis: int, edges_x, edges_y, margin: float,
           a_max: float, v_max: float) -> _Lanes:
    p = pending if axis == 0 else pending.transpose(1, 2)  # [B, n, m]
    g, f = (edges_x, edges_y) if axis == 0 else (edges_y, edges_x)
    _, n, m = p.shape
    nonempty = p.any(-1)
    ar = torch.arange(m, device=p.device)
    kmin = torch.where(p, ar, m).amin(-1).clamp_max(m - 1)
    kmax = torch.where(p, ar, -1).amax(-1).clamp_min(0)
    lo_in, hi_in = f[kmin + 1], f[kmax]
    mo = margin * float(f[1] - f[0])
    tgt_lo, tgt_hi = lo_in - mo, hi_in + mo
    width = float(g[1] - g[0])
    cross = width / v_max
    leg = torch.maximum(rest_to_rest((tgt_hi - tgt_lo).abs(), a_max, v_max),
                        torch.full_like(tgt_lo, cross))
    leg = torch.where(nonempty, leg, torch.full_like(leg, cross))
    return _Lanes(axis, n, g, width, nonempty, kmin, kmax, lo_in, hi_in, tgt_lo, tgt_hi, leg)


def _region_costs(ln: _Lanes, pos_a, vel_a, pos_o, vel_o, a_max: float, v_max: float,
                  in_lane: bool = False):
    """Estimated time of every quad on every region [i0, i1] (inclusive).

    A region's time is the time to reach its first lane's start (the lane's entry boundary
    on the advance axis, the start extreme on the oscillation axis) plus its lanes' legs.
    ``in_lane``: a quad already inside the first lane owes nothing for its entry boundary,
    and nothing for the start extreme where it is already past that extreme's bound (as
    the controller judges a turning point done). Without it the entry boundary behind a
    quad that plans from inside a lane costs a turn back, the same for both extremes, and
    the tie picks the wrong one: replanning every step, the quad then held back in the lane
    instead of crossing into the next one at the turn (outdoor 1Q 32.71 s against 32.23 s
    with it; RESULTS, session 30).

    pos_a ... [B, Q]. Returns (cost [B, Q, n, n], variant [B, Q, n, n] in 0..3 =
    2·(direction is −) + (start at the high extreme), first [B, n, n], last [B, n, n]),
    where first/last are the trimmed region's first / last pending lane (first > last:
    nothing to do, cost 0).
    """
    b, n = ln.nonempty.shape
    dev = ln.nonempty.device
    ar = torch.arange(n, device=dev)
    # next pending lane at or after i, last pending lane at or before i
    nxt = torch.where(ln.nonempty, ar, n).flip(-1).cummin(-1).values.flip(-1)  # [B, n]
    prv = torch.where(ln.nonempty, ar, -1).cummax(-1).values
    first = nxt.unsqueeze(-1).expand(b, n, n)  # [B, i0, i1]
    last = prv.unsqueeze(-2).expand(b, n, n)
    valid = (ar.view(n, 1) <= ar.view(1, n)) & (first <= last)
    csum = torch.cat([torch.zeros_like(ln.leg[:, :1]), ln.leg.cumsum(-1)], dim=-1)
    fi, la = first.clamp_max(n - 1), last.clamp_min(0)
    sweep = csum.gather(1, (la + 1).flatten(1)).view(b, n, n) - csum.gather(
        1, fi.flatten(1)).view(b, n, n)
    costs = []
    pa, po = pos_a.view(b, -1, 1, 1), pos_o.view(b, -1, 1, 1)  # [B, Q, 1, 1]
    for rev in (False, True):
        lane = la if rev else fi  # the lane swept first
        g0 = ln.g[lane + 1] if rev else ln.g[lane]  # [B, n, n]
        t_a = min_time_touch(g0.unsqueeze(1) - pa,
                             vel_a.view(b, -1, 1, 1).expand(-1, -1, n, n), a_max, v_max)
        if in_lane:  # [B, Q, n, n]: inside the region's first lane
            inside = (pa >= ln.g[lane].unsqueeze(1)) & (pa <= ln.g[lane + 1].unsqueeze(1))
            t_a = torch.where(inside, 0.0, t_a)
        for hi in (False, True):
            tgt = (ln.tgt_hi if hi else ln.tgt_lo).gather(1, lane.flatten(1)).view(b, n, n)
            t_o = min_time_stop(tgt.unsqueeze(1) - po,
                                vel_o.view(b, -1, 1, 1).expand(-1, -1, n, n), a_max, v_max)
            if in_lane:  # and past the start extreme's bound: that turn is done already
                bound = (ln.hi_in if hi else ln.lo_in).gather(1, lane.flatten(1))
                bound = bound.view(b, 1, n, n)
                t_o = torch.where(inside & ((po >= bound) if hi else (po <= bound)), 0.0, t_o)
            costs.append(torch.maximum(t_a, t_o) + sweep.unsqueeze(1))
    cost = torch.stack(costs, dim=-1)  # [B, Q, n, n, 4]
    best, variant = cost.min(dim=-1)
    best = torch.where(valid.unsqueeze(1), best, torch.zeros_like(best))
    return best, variant, first, last


def _split(cost: torch.Tensor, alive: torch.Tensor, order: torch.Tensor):
    """Best contiguous split for one quad order. cost [B, Q, n, n] (inclusive regions,
    0 where empty), alive [B, Q], order [B, Q]. Returns (makespan [B], cuts [B, Q + 1])."""
    b, q, n, _ = cost.shape
    dev = cost.device
    # C[b, q, c, c'] for the half-open region [c, c'): 0 if c == c', inf if c > c'
    c = torch.full((b, q, n + 1, n + 1), INF, dtype=cost.dtype, device=dev)
    c[:, :, :n, 1:] = cost
    tri = torch.arange(n + 1, device=dev)
    c = torch.where((tri.view(-1, 1) > tri.view(1, -1)), INF, c)
    c = torch.where((tri.view(-1, 1) == tri.view(1, -1)), 0.0, c)
    # dead quads may only take empty-of-work regions (cost 0 there)
    c = torch.where(~alive.view(b, q, 1, 1) & (c > 0), INF, c)
    f = torch.full((b, n + 1), INF, dtype=cost.dtype, device=dev)
    f[:, 0] = 0.0
    args = []
    for j in range(q):  # DP stage per quad in the order (Q is small; one tensor op each)
        cq = c[torch.arange(b, device=dev), order[:, j]]  # [B, n+1, n+1]
        m = torch.maximum(f.unsqueeze(-1), cq)
        f, arg = m.min(dim=1)
        args.append(arg)
    cuts = torch.empty(b, q + 1, dtype=torch.long, device=dev)
    cuts[:, q] = n
    for j in range(q - 1, -1, -1):
        cuts[:, j] = args[j].gather(1, cuts[:, j + 1:j + 2]).squeeze(1)
    return f[:, n], cuts


ORDERS = ("all", "position")


def _orders(pos_a: torch.Tensor, orders: str = "all") -> list[torch.Tensor]:
    """Orders of the quads along the stripes to try: all for Q <= 3 (``orders="all"``),
    else the one of their positions along the advance axis."""
    b, q = pos_a.shape
    if q <= 3 and orders == "all":
        return [torch.tensor(p, device=pos_a.device).expand(b, q)
                for p in itertools.permutations(range(q))]
    return [pos_a.argsort(dim=1)]


def _best_split(cost: torch.Tensor, alive: torch.Tensor, pos_a: torch.Tensor,
                orders: str = "all"):
    """Best split over the quad orders. Returns (makespan [B], (start, end) [B, Q] each:
    quad q sweeps lanes [start, end))."""
    q = alive.shape[1]
    span = start = end = None
    for order in _orders(pos_a, orders):
        s, cu = _split(cost, alive, order)
        st = torch.empty_like(cu[:, :q]).scatter_(1, order, cu[:, :q])
        en = torch.empty_like(cu[:, :q]).scatter_(1, order, cu[:, 1:])
        if span is None:
            span, start, end = s, st, en
            continue
        better = (s < span).unsqueeze(1)
        span = torch.minimum(s, span)
        start, end = torch.where(better, st, start), torch.where(better, en, end)
    return span, (start, end)


def plan_sweeps(pending: torch.Tensor, pos: torch.Tensor, vel: torch.Tensor,
                alive: torch.Tensor, edges_x: torch.Tensor, edges_y: torch.Tensor, *,
                a_max: float, v_max: float, margin: float,
                orders: str = "all", axis_bias: float = 0.0,
                in_lane: bool = False) -> SweepPlan:
    """Plan every world's sweeps.

    pending [B, S_L, S_W] bool (tiles still to inspect); pos, vel [B, Q, 2] (m, m/s),
    the quads' predicted states; alive [B, Q]; margin: fraction of a tile by which the
    oscillation axis goes past the extreme tiles' inner edges. orders:
    "all" tries every order of the quads along the stripes (Q <= 3), "position" only the
    order of their positions along the advance axis (the quads' regions never swap while
    they keep their order: see ``CoveragePlanner``). axis_bias (s): advance along y
    unless x is estimated faster by more than this (negative: the other way round).
    in_lane: credit a quad with the lane it is in (``_region_costs``; what a plan made
    mid-flight, every step, needs).
    """
    if orders not in ORDERS:
        raise ValueError(f"orders must be one of {ORDERS}, got {orders!r}")
    q = alive.shape[1]
    cands = []
    for axis in (0, 1):
        ln = _lanes(pending, axis, edges_x, edges_y, margin, a_max, v_max)
        cost, variant, first, last = _region_costs(
            ln, pos[..., axis], vel[..., axis], pos[..., 1 - axis], vel[..., 1 - axis],
            a_max, v_max, in_lane)
        span, cuts = _best_split(cost, alive, pos[..., axis], orders)
        cands.append((span, ln, variant, first, last, cuts))
    use_y = cands[1][0] < cands[0][0] + axis_bias
    plans = [_turning_points(*c[1:], q, a_max, v_max) for c in cands]
    return _select(plans[0], plans[1], use_y)


def _turning_points(ln: _Lanes, variant, first, last, cuts, q: int, a_max: float,
                    v_max: float) -> SweepPlan:
    """Turning points of each quad's region for one advance axis."""
    start, end = cuts  # [B, Q] half-open lane ranges [start, end)
    b, n = ln.nonempty.shape
    dev = ln.nonempty.device
    i0, i1 = start.clamp_max(n - 1), (end - 1).clamp_min(0)
    bi = torch.arange(b, device=dev).view(b, 1)
    s, e = first[bi, i0, i1], last[bi, i0, i1]  # trimmed region: pending lanes s … e
    none = (end <= start) | (s > e)
    var = variant[bi, torch.arange(q, device=dev).view(1, q), i0, i1]
    rev, hi = var >= 2, (var % 2) == 1
    n_tp = torch.where(none, 0, e - s + 2)
    k = torch.arange(n + 1, device=dev).view(1, 1, -1)
    bnd = torch.where(rev.unsqueeze(-1), (e + 1).unsqueeze(-1) - k, s.unsqueeze(-1) + k)
    bnd = bnd.clamp(0, n)  # [B, Q, K] boundary index
    side = torch.where(hi.unsqueeze(-1), 1, -1) * torch.where(k % 2 == 0, 1, -1)
    low = side < 0

    def at(t: torch.Tensor, lane: torch.Tensor) -> torch.Tensor:
        return t.gather(1, lane.clamp(0, n - 1).flatten(1)).view(lane.shape)

    below, above = bnd - 1, bnd  # the lanes meeting at the boundary
    in_region = lambda lane: (lane >= s.unsqueeze(-1)) & (lane <= e.unsqueeze(-1))
    use_b = in_region(below) & at(ln.nonempty, below)
    use_a = in_region(above) & at(ln.nonempty, above)

    def extreme(lo_t: torch.Tensor, hi_t: torch.Tensor) -> torch.Tensor:
        vb = torch.where(low, at(lo_t, below), at(hi_t, below))
        va = torch.where(low, at(lo_t, above), at(hi_t, above))
        both = torch.where(low, torch.minimum(vb, va), torch.maximum(vb, va))
        return torch.where(use_b & use_a, both, torch.where(use_b, vb, va))

    target = extreme(ln.tgt_lo, ln.tgt_hi)
    bnd_b = torch.where(low, at(ln.lo_in, below), at(ln.hi_in, below))
    bnd_a = torch.where(low, at(ln.lo_in, above), at(ln.hi_in, above))
    r = rev.unsqueeze(-1)  # travel order: (lane before the boundary, lane after it)
    l_b, l_a = torch.where(use_b, below, -1), torch.where(use_a, above, -1)
    lanes = torch.stack([torch.where(r, l_a, l_b), torch.where(r, l_b, l_a)], dim=-1)
    bounds = torch.stack([torch.where(r, bnd_a, bnd_b), torch.where(r, bnd_b, bnd_a)], dim=-1)
    # advance speed at each TP: one lane per leg to the next TP
    leg = rest_to_rest((target[..., 1:] - target[..., :-1]).abs(), a_max, v_max)
    v_pass = (ln.width / leg.clamp_min(1e-6)).clamp_max(v_max)
    v_pass = torch.cat([v_pass, torch.zeros_like(v_pass[..., :1])], dim=-1)
    last_tp = k == (n_tp - 1).unsqueeze(-1)
    v_pass = torch.where(last_tp, 0.0, v_pass)
    return SweepPlan(axis=torch.full((b,), ln.axis, dtype=torch.long, device=dev),
                     sigma=torch.where(rev, -1.0, 1.0).to(ln.g.dtype), n_tp=n_tp,
                     g=ln.g[bnd], side=side.to(ln.g.dtype), bounds=bounds, target=target,
                     lanes=lanes, v_pass=v_pass,
                     width=torch.full((b,), ln.width, dtype=ln.g.dtype, device=dev),
                     start=start, end=end)


def _pad(t: torch.Tensor, k: int, value) -> torch.Tensor:
    extra = k - t.shape[2]
    if extra <= 0:
        return t
    shape = list(t.shape)
    shape[2] = extra
    return torch.cat([t, t.new_full(shape, value)], dim=2)


def _select(p0: SweepPlan, p1: SweepPlan, use_1: torch.Tensor) -> SweepPlan:
    """Per world, plan p1 where use_1 [B] else p0 (padding the TP lists)."""
    k = max(p0.g.shape[2], p1.g.shape[2])
    u2, u3 = use_1.view(-1, 1), use_1.view(-1, 1, 1)
    pick = lambda a, b_, u, fill: torch.where(u, _pad(b_, k, fill) if b_.dim() > 2 else b_,
                                              _pad(a, k, fill) if a.dim() > 2 else a)
    return SweepPlan(
        axis=torch.where(use_1, p1.axis, p0.axis), sigma=pick(p0.sigma, p1.sigma, u2, 0),
        n_tp=pick(p0.n_tp, p1.n_tp, u2, 0), g=pick(p0.g, p1.g, u3, 0.0),
        side=pick(p0.side, p1.side, u3, 1.0),
        bounds=torch.where(u3.unsqueeze(-1), _pad(p1.bounds, k, 0.0), _pad(p0.bounds, k, 0.0)),
        target=pick(p0.target, p1.target, u3, 0.0),
        lanes=torch.where(u3.unsqueeze(-1), _pad(p1.lanes, k, -1), _pad(p0.lanes, k, -1)),
        v_pass=pick(p0.v_pass, p1.v_pass, u3, 0.0),
        width=torch.where(use_1, p1.width, p0.width), start=pick(p0.start, p1.start, u2, 0),
        end=pick(p0.end, p1.end, u2, 0))
