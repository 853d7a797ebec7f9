"""Property tests of Algorithm 1 over random convex feet, ICPs and times (hypothesis)."""

import math

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import MultiPoint, Point, Polygon, box
from shapely.ops import unary_union

from m2v2.capturability.capture_region import _minkowski, _twice_area, capture_polygons, capture_region, step_sole
from m2v2.capturability.geometry import clockwise_tuples, disk, polygons_of

OMEGA0 = 3.18
R_MAX, L_MAX = 0.12, 0.55
TOL = 1e-9

coord = st.floats(-0.2, 0.2, allow_nan=False, allow_subnormal=False)
points = st.lists(st.tuples(coord, coord), min_size=3, max_size=8)
icps = st.tuples(st.floats(-0.8, 0.8, allow_nan=False), st.floats(-0.8, 0.8, allow_nan=False))
times = st.floats(0.0, 0.8, allow_nan=False)
# No subnormal corners: GEOS's own union of the stones (in the checks below) throws or errs
# on them (m2v2 reads |coordinates| < 1e-100 m as zeros).
_f = {"allow_subnormal": False}
stones = st.lists(st.tuples(st.floats(-1, 1, **_f), st.floats(-1, 1, **_f), st.floats(0.05, 0.4, **_f),
                            st.floats(0.05, 0.4, **_f)), min_size=0, max_size=6)


def _foot(pts) -> Polygon:
    hull = MultiPoint(pts).convex_hull
    assume(isinstance(hull, Polygon) and hull.area > 1e-3)
    return hull


def _stones(spec) -> list[Polygon]:
    return [box(x, y, x + w, y + h) for x, y, w, h in spec] or [box(-5, -5, 5, 5)]


def _region(S, icp, A, t):
    ref = np.array(S.centroid.coords[0])
    cp = capture_polygons(S, np.array(icp), A, t, OMEGA0, R_MAX, L_MAX)
    return cp, capture_region(cp, ref), ref


@settings(max_examples=150, deadline=None)
@given(points, st.lists(st.floats(0.0, 1.0), min_size=8, max_size=8), stones, times)
def test_icp_inside_the_foot_leaves_A_whole(pts, weights, spec, t):
    S = _foot(pts)
    V = np.asarray(S.exterior.coords)[:-1]
    w = np.asarray(weights[:len(V)]) + 1e-3
    icp = (w / w.sum()) @ V  # a convex combination of the vertices: inside S
    A = _stones(spec)
    C_P = capture_polygons(S, np.array(icp), A, t, OMEGA0, R_MAX, L_MAX).C_P
    # The same polygons; |coordinates| < 1e-100 m come back as the zeros they stand for.
    assert len(C_P) == len(A) and all(c.equals_exact(a, tolerance=1e-100) for c, a in zip(C_P, A))


@settings(max_examples=150, deadline=None)
@given(points, icps, stones, times)
def test_region_lies_in_the_step_length_disk_and_C_P_in_A(pts, icp, spec, t):
    S = _foot(pts)
    A = _stones(spec)
    cp, C, ref = _region(S, icp, A, t)
    assert C.difference(disk(ref, L_MAX + TOL, quad_segs=64)).area < 1e-9
    union_A = unary_union(A)
    for c in cp.C_P:
        assert c.difference(union_A).area < 1e-9


@settings(max_examples=150, deadline=None)
@given(points, icps, stones, times, st.floats(0.0, 0.5))
def test_area_never_grows_as_the_step_gets_later(pts, icp, spec, t, dt):
    S = _foot(pts)
    assume(not S.buffer(1e-6).covers(Point(icp)))
    A = _stones(spec)
    _, early, _ = _region(S, icp, A, t)
    _, late, _ = _region(S, icp, A, t + dt)
    # Exact in C_P; the r_max offset's arcs are polygons whose vertices fall differently for
    # different C_P, which moves the area by ~1e-6 relative (seen 2.5e-6).
    assert late.area <= early.area * (1 + 1e-4) + 1e-12


@settings(max_examples=100, deadline=None)
@given(points, icps, times, st.integers(0, 7), st.booleans())
def test_result_does_not_depend_on_vertex_order_or_start(pts, icp, t, shift, reverse):
    S = _foot(pts)
    verts = list(S.exterior.coords)[:-1]
    if reverse:
        verts = verts[::-1]
    shift %= len(verts)
    S2 = Polygon(verts[shift:] + verts[:shift])
    A = [box(-5, -5, 5, 5)]
    _, C1, _ = _region(S, icp, A, t)
    _, C2, _ = _region(S2, icp, A, t)
    assert C1.symmetric_difference(C2).area < 1e-9


@settings(max_examples=100, deadline=None)
@given(points, icps, times)
def test_every_point_of_C_P_is_reachable_by_some_cop_in_the_foot(pts, icp, t):
    """Spot check of the geometry itself: for a point c of C_P there is a CoP q in S with
    c = q + (r_ic - q) s for some s >= e^{omega0 t} (the ICP runs through c after t)."""
    S = _foot(pts)
    assume(not S.buffer(1e-6).covers(Point(icp)))
    cp = capture_polygons(S, np.array(icp), [box(-5, -5, 5, 5)], t, OMEGA0, R_MAX, L_MAX)
    growth = math.exp(OMEGA0 * t)
    r = np.array(icp)
    for c in cp.C_P:
        p = np.array(c.representative_point().coords[0])
        # c = q + (r - q) s  <=>  q = (c - s r) / (1 - s); scan s for a q inside S.
        ok = any(S.buffer(1e-7).covers(Point(*((p - s * r) / (1 - s))))
                 for s in np.geomspace(growth * (1 + 1e-9) + 1e-9, growth * 1e4 + 10, 4000))
        assert ok


def _hull_of_sums(P: Polygon, K: list[tuple[float, float]]) -> Polygon:
    return MultiPoint([(x + kx, y + ky) for x, y in P.exterior.coords[:-1] for kx, ky in K]).convex_hull


@settings(max_examples=200, deadline=None)
@given(points, points)
def test_minkowski_sum_of_convex_polygons_is_the_hull_of_their_vertex_sums(pts_a, pts_b):
    A, B = _foot(pts_a), _foot(pts_b)
    S = _minkowski(clockwise_tuples(A), clockwise_tuples(B))
    expected = _hull_of_sums(A, clockwise_tuples(B))
    assert _twice_area(S) < 0   # clockwise, as the rest of the fast path
    assert len(S) <= len(A.exterior.coords) + len(B.exterior.coords) - 2
    assert Polygon(S).is_valid
    assert Polygon(S).symmetric_difference(expected).area <= 1e-9 * (1.0 + expected.area)


@settings(max_examples=150, deadline=None)
@given(points, icps, stones, times, st.floats(-math.pi, math.pi, allow_nan=False))
def test_region_for_a_fixed_yaw_is_C_P_grown_by_minus_the_sole_then_cut(pts, icp, spec, t, yaw):
    """Every contact reference point p of the region puts the step's sole (p + K) over C_P,
    and every such p within the l_max disk is in it; and the region lies inside the r_max
    region when r_max is the sole's circumradius (the disk holds the sole at every yaw)."""
    S = _foot(pts)
    cp, _, ref = _region(S, icp, _stones(spec), t)
    K = step_sole(yaw, 0.015)
    C = capture_region(cp, ref, sole=np.array(K))
    minus = [(-x, -y) for x, y in K]
    grown = unary_union([_hull_of_sums(q, minus) for q in cp.C_P]) if cp.C_P else Polygon()
    expected = grown.intersection(disk(ref, L_MAX, quad_segs=16))
    assert C.symmetric_difference(expected).area <= 1e-9 * (1.0 + expected.area)
    # The offset's arcs are chords of at most 1.5 x (pi / 2) / quad_segs each, inside the circle.
    r = max(math.hypot(x, y) for x, y in K) / math.cos(0.75 * math.pi / 16) + 1e-9
    assert C.difference(capture_region(cp, ref, offset=r).buffer(1e-9)).area <= 1e-12


@pytest.mark.parametrize("A", [
    Polygon([(0.2, 0.0), (0.6, 0.0), (0.6, 0.1), (0.3, 0.1), (0.3, 0.4), (0.2, 0.4)]),     # an L
    Polygon([(0.2, -0.2), (0.7, -0.2), (0.7, 0.3), (0.2, 0.3)],
            [[(0.35, -0.05), (0.55, -0.05), (0.55, 0.15), (0.35, 0.15)]]),               # a hole
])
def test_region_for_a_fixed_yaw_of_a_non_convex_region_equals_its_triangles_sums(A):
    S = box(-0.1, -0.05, 0.1, 0.05)
    cp = capture_polygons(S, np.zeros(2), [A], 0.3, OMEGA0, R_MAX, L_MAX)   # ICP in S: C_P = A
    K = step_sole(0.4, 0.015)
    C = capture_region(cp, np.zeros(2), sole=np.array(K))
    minus = [(-x, -y) for x, y in K]
    triangles = shapely.get_parts(shapely.constrained_delaunay_triangles(A))
    expected = unary_union([_hull_of_sums(q, minus) for q in triangles]).intersection(
        disk((0.0, 0.0), L_MAX, quad_segs=16))
    assert C.symmetric_difference(expected).area <= 1e-9
    if A.interiors:   # the hole (0.2 m square) is narrower than the sole: filled
        assert not polygons_of(C)[0].interiors
