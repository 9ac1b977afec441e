"""The inspection rule: a closed segment touching a closed tile rectangle marks the tile."""

from fractions import Fraction

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from runway_rl.envs.coverage import over_area, segment_hits
from runway_rl.envs.geometry import tile_edges

# indoor geometry: 4 m x 4 m, tiles 0.5 m along x (8) and 1 m along y (4)
EX, EY = tile_edges(4.0, 4.0, 8, 4, dtype=torch.float32)


def hits_of(p0, p1):
    """Set of (j, k) touched by one segment p0 -> p1 (m) on the indoor grid."""
    h = segment_hits(torch.tensor([p0], dtype=torch.float32),
                     torch.tensor([p1], dtype=torch.float32), EX, EY)[0]
    return {tuple(ix) for ix in h.nonzero().tolist()}


def exact_touch(p0, p1, rect) -> bool:
    """Exact (rational) separating-axis test: closed segment vs closed rectangle."""
    (x0, y0), (x1, y1) = [(Fraction(a), Fraction(b)) for a, b in (p0, p1)]
    lx, hx, ly, hy = (Fraction(v) for v in rect)
    if max(x0, x1) < lx or min(x0, x1) > hx or max(y0, y1) < ly or min(y0, y1) > hy:
        return False
    side = [(x1 - x0) * (cy - y0) - (y1 - y0) * (cx - x0)
            for cx in (lx, hx) for cy in (ly, hy)]
    return not (all(s > 0 for s in side) or all(s < 0 for s in side))


def test_fast_diagonal_pass_through_a_tile_corner():
    # (-1.5, -1.5) -> (-0.5, -0.5) passes exactly through the corner (-1, -1) of 4 tiles
    assert hits_of((-1.5, -1.5), (-0.5, -0.5)) == {(0, 0), (1, 0), (1, 1), (2, 0), (2, 1), (3, 1)}


def test_fast_pass_marks_every_tile_it_flies_across():
    # 3.8 m in one step (much faster than one tile per step): nothing may be skipped
    got = hits_of((-1.9, -1.9), (1.9, 0.1))
    expected = {(j, k) for j in range(8) for k in range(4)
                if exact_touch((-1.9, -1.9), (1.9, 0.1),
                               (EX[j].item(), EX[j + 1].item(), EY[k].item(), EY[k + 1].item()))}
    assert got == expected and len(got) == 10  # 4 + 5 + 1 tiles in rows 0, 1, 2


def test_segment_along_tile_edges_marks_both_sides():
    # along the horizontal edge y = 0 (between rows 1 and 2)
    assert hits_of((-1.75, 0.0), (-0.25, 0.0)) == {(j, k) for j in range(4) for k in (1, 2)}
    # along the vertical edge x = -1 (between columns 1 and 2), y from -1.5 to 0.5
    assert hits_of((-1.0, -1.5), (-1.0, 0.5)) == {(j, k) for j in (1, 2) for k in (0, 1, 2)}


def test_stationary_points():
    assert hits_of((0.0, 0.0), (0.0, 0.0)) == {(3, 1), (3, 2), (4, 1), (4, 2)}  # a corner
    assert hits_of((0.3, 0.4), (0.3, 0.4)) == {(4, 2)}  # inside one tile
    assert hits_of((2.0, 2.0), (2.0, 2.0)) == {(7, 3)}  # the far corner of the grid
    assert hits_of((-3.0, -3.0), (-3.0, -3.0)) == set()  # parked outside the area


def test_segments_outside_or_grazing_the_area():
    assert hits_of((-3.0, -3.0), (-2.0, -2.0)) == {(0, 0)}  # ends on the grid corner
    assert hits_of((-3.0, 2.5), (3.0, 2.5)) == set()  # passes beside the area
    assert hits_of((-3.0, -2.0), (3.0, -2.0)) == {(j, 0) for j in range(8)}  # along the border
    assert hits_of((-2.5, 0.0), (-2.0, 0.5)) == {(0, 2)}  # ends on the outer edge
    assert hits_of((-2.5, 0.0), (-2.0, 1.0)) == {(0, 2), (0, 3)}  # ends on an outer corner


def test_batched_shapes():
    p0 = torch.zeros(3, 2, 2)
    p1 = torch.ones(3, 2, 2)
    assert segment_hits(p0, p1, EX, EY).shape == (3, 2, 8, 4)


coord = st.floats(-2.625, 2.625, allow_nan=False, width=32)
# points on the lattice of tile edges and half-tiles: exact touches of corners and edges
lattice = st.tuples(st.integers(-12, 12).map(lambda i: i * 0.25),
                    st.integers(-6, 6).map(lambda i: i * 0.5))


@settings(max_examples=150, deadline=None, derandomize=True)
@given(st.one_of(st.tuples(st.tuples(coord, coord), st.tuples(coord, coord)),
                 st.tuples(lattice, lattice)))
def test_matches_exact_rational_reference(seg):
    """Every tile the exact test sees touched (or not) with a 1e-5 m margin agrees."""
    p0, p1 = seg
    got = hits_of(p0, p1)
    for j in range(8):
        for k in range(4):
            r = (EX[j].item(), EX[j + 1].item(), EY[k].item(), EY[k + 1].item())
            e = 1e-5
            grown = (r[0] - e, r[1] + e, r[2] - e, r[3] + e)
            shrunk = (r[0] + e, r[1] - e, r[2] + e, r[3] - e)
            if exact_touch(p0, p1, shrunk):
                assert (j, k) in got, (p0, p1, j, k)
            if not exact_touch(p0, p1, grown):
                assert (j, k) not in got, (p0, p1, j, k)
    if all(float(v).is_integer() or (4 * v).is_integer() for v in (*p0, *p1)):
        # lattice points are exact in float32: no margin at all
        assert got == {(j, k) for j in range(8) for k in range(4) if exact_touch(
            p0, p1, (EX[j].item(), EX[j + 1].item(), EY[k].item(), EY[k + 1].item()))}


def test_over_area_is_the_closed_union_of_existing_tiles():
    mask = torch.ones(8, 4, dtype=torch.bool)
    mask[4:, 2:] = False  # L shape: the quadrant x > 0, y > 0 is cut
    pos = torch.tensor([[0.5, 0.5], [-0.5, 0.5], [0.5, -0.5], [2.0, -2.0], [2.01, 0.0],
                        [-2.0, 2.0], [0.0, 0.0], [1.0, 0.0], [1.0, 0.01], [0.0, 1.5],
                        [0.01, 1.5], [-2.0, -2.0001]])
    expected = [False, True, True, True, False, True, True, True, False, True, False, False]
    assert over_area(pos, EX, EY, mask).tolist() == expected
    assert over_area(pos.view(3, 4, 2), EX, EY, mask).flatten().tolist() == expected


@pytest.mark.parametrize("grid", [(124.0, 12.5, 24, 12), (4.0, 4.0, 8, 4), (10.0, 3.0, 5, 3)])
def test_windowed_and_dense_inspection_agree(grid, monkeypatch):
    """The windowed tile test marks exactly the dense test's tiles (same arithmetic)."""
    from runway_rl.envs import inspection

    length, width, s_l, s_w = grid
    ex, ey = tile_edges(length, width, s_l, s_w, dtype=torch.float32)
    g = torch.Generator().manual_seed(s_l)
    q, b = 3, 400
    half = torch.tensor([length, width]).view(2, 1, 1) / 2
    p0 = (torch.rand(2, q, b, generator=g) * 2.4 - 1.2) * half
    step = torch.randn(2, q, b, generator=g) * torch.tensor([1.0, 0.3]).view(2, 1, 1)
    p1 = p0 + step * (ex[1] - ex[0])
    # exact corner / edge contacts: snap a third of the points onto the edge lattice
    snap = torch.rand(q, b, generator=g) < 0.33
    lattice = torch.stack([ex[torch.randint(0, s_l + 1, (q, b), generator=g)],
                           ey[torch.randint(0, s_w + 1, (q, b), generator=g)]])
    p1 = torch.where(snap, lattice, p1)
    p0[:, 0, :50] = p1[:, 0, :50]  # some quads at rest
    tiles = (torch.rand(b, s_l * s_w, generator=g) < 0.2).float()
    monkeypatch.setattr(inspection, "_WINDOW_GAIN", 10**9)
    dense = inspection.inspect_tiles(tiles.clone(), p0, p1, ex, ey)
    monkeypatch.setattr(inspection, "_WINDOW_GAIN", 0)
    windowed = inspection.inspect_tiles(tiles.clone(), p0, p1, ex, ey)
    assert torch.equal(dense, windowed)
    assert (dense >= tiles).all() and dense.sum() > tiles.sum()
    # and both agree with the per-segment reference
    seg = segment_hits(p0.permute(1, 2, 0), p1.permute(1, 2, 0), ex, ey).any(0)  # [B, S_L, S_W]
    assert torch.equal(dense.bool(), tiles.bool() | seg.flatten(1))


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_the_scalar_rule_decides_as_touch_scores_to_the_bit(dtype):
    """``segment_touches_tile`` (the ground station's per-tile test) against
    ``touch_scores`` on 4000 segments of the outdoor-sized grid, tested against every
    tile: ends snapped to edges and corners half of the time, some of length 0, some
    along an edge, 500 on lines through a corner (the rounding decides their side). Same decision everywhere, and the boundary is exercised (scores of
    exactly 0 occur)."""
    from runway_rl.envs.coverage import segment_touches_tile, touch_scores

    ex, ey = tile_edges(60.0, 30.0, 8, 4, dtype=dtype)
    size = torch.tensor([7.5, 7.5], dtype=dtype)
    lo = torch.tensor([-30.0, -15.0], dtype=dtype) - size
    span = torch.tensor([10.0, 6.0], dtype=dtype) * size
    g = torch.Generator().manual_seed(5)
    p0 = lo + torch.rand(4000, 2, generator=g, dtype=dtype) * span
    p1 = p0 + (torch.rand(4000, 2, generator=g, dtype=dtype) - 0.5) * size * 3
    p1[::7] = p0[::7]  # length 0
    p1[1::11, 1] = p0[1::11, 1]  # horizontal
    for p in (p0, p1):
        snap = torch.rand(p.shape, generator=g) < 0.5
        p.copy_(torch.where(snap, lo + torch.round((p - lo) / size) * size, p))
    p1[2::13] = p0[2::13] + size  # diagonal through corners
    # lines through a corner at random slopes: after rounding the ends, the corner's side
    # is decided by the rounding of the products (float32's, not float64's)
    corner = lo + torch.randint(1, 9, (500, 2), generator=g).to(dtype) * size
    d = torch.rand(500, 2, generator=g, dtype=torch.float64) - 0.5
    p0[-500:] = (corner - d * 3.3).to(dtype)
    p1[-500:] = (corner + d * 7.1).to(dtype)
    score = touch_scores(p0.t().contiguous(), p1.t().contiguous(), ex, ey)  # [8, 4, N]
    expected = (score >= 0).tolist()
    exl, eyl = ex.tolist(), ey.tolist()
    got = [[[segment_touches_tile(*a, *b, exl[j], exl[j + 1], eyl[k], eyl[k + 1], dtype)
             for a, b in zip(p0.tolist(), p1.tolist())] for k in range(4)] for j in range(8)]
    assert got == expected
    assert int((score == 0).sum()) > 100 and 1000 < int((score >= 0).sum()) < score.numel() / 2
    with pytest.raises(TypeError, match="dtype must be float32 or float64"):
        segment_touches_tile(0, 0, 1, 1, 0, 1, 0, 1, torch.float16)
