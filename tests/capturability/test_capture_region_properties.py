"""Property tests of Algorithm 1 over random convex feet, ICPs and times (hypothesis)."""

import math

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import MultiPoint, Point, Polygon, box
from shapely.ops import unary_union

from m2v2.capturability.capture_region import capture_polygons, capture_region
from m2v2.capturability.geometry import disk

OMEGA0 = 3.18
R_MAX, L_MAX = 0.12, 0.55
TOL = 1e-9

coord = st.floats(-0.2, 0.2, allow_nan=False)
points = st.lists(st.tuples(coord, coord), min_size=3, max_size=8)
icps = st.tuples(st.floats(-0.8, 0.8, allow_nan=False), st.floats(-0.8, 0.8, allow_nan=False))
times = st.floats(0.0, 0.8, allow_nan=False)
stones = st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(0.05, 0.4), st.floats(0.05, 0.4)),
                  min_size=0, max_size=6)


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
    # The same polygons; subnormal coordinates come back as the zeros they stand for.
    assert len(C_P) == len(A) and all(c.equals_exact(a, tolerance=1e-300) for c, a in zip(C_P, A))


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
