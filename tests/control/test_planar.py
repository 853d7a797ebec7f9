"""The closed forms of m2v2.control.planar and the stance controller's CoP and VTP functions
built on them, against the shapely computations they replaced (kept here as references)."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from shapely.affinity import rotate, translate
from shapely.geometry import LineString, Point, Polygon, box
from shapely.ops import nearest_points

from m2v2.capturability.geometry import clockwise_vertices
from m2v2.control import planar
from m2v2.control.stance_controller import icp_control_inside, icp_control_outside, virtual_toe_points


# ------------------------------------------------- the shapely versions (before the port)
def _ref_line_exit(poly, inside, outside):
    hit = poly.exterior.intersection(LineString([inside, outside]))
    pts = [np.array(g.coords[0]) for g in getattr(hit, "geoms", [hit]) if not g.is_empty]
    if not pts:
        return np.array(nearest_points(poly, Point(outside))[0].coords[0])
    return min(pts, key=lambda p: np.linalg.norm(p - outside))


def _ref_inside(icp, desired_icp, k_ic, polygon):
    tentative = icp + k_ic * (icp - desired_icp)
    if polygon.covers(Point(tentative)):
        return tentative
    if polygon.covers(Point(icp)):
        return _ref_line_exit(polygon, icp, tentative)
    return np.array(nearest_points(polygon, Point(tentative))[0].coords[0])


def _ref_outside(icp, guide_from, guide_to, k_guide, foot):
    d = guide_to - guide_from
    norm = np.linalg.norm(d)
    if norm < 1e-9:
        d, norm = icp - guide_from, np.linalg.norm(icp - guide_from)
    d = d / norm
    n = np.array([-d[1], d[0]])
    offset = k_guide * float(n @ (icp - guide_from))
    base = guide_from + offset * n
    reach = 10.0 * (1.0 + float(np.max(np.abs(np.asarray(foot.bounds)))) + np.linalg.norm(icp))
    hit = foot.intersection(LineString([base - reach * d, base + reach * d]))
    if not hit.is_empty:
        pts = [np.array(c) for g in getattr(hit, "geoms", [hit]) for c in g.coords]
        return min(pts, key=lambda p: np.linalg.norm(p - icp))
    V = clockwise_vertices(foot)
    return V[np.argmin(np.abs((V - base) @ n))]


def _ref_chord_midpoint(foot, point, direction, reach):
    line = LineString([point - reach * direction, point + reach * direction])
    chord = foot.intersection(line)
    if chord.is_empty:
        return np.array(nearest_points(foot, line)[0].coords[0])
    xs = np.array([c for g in getattr(chord, "geoms", [chord]) for c in g.coords])
    s = (xs - point) @ direction
    return point + 0.5 * (s.min() + s.max()) * direction


def _ref_connecting_edges(foot0, foot1):
    hull = clockwise_vertices(foot0.union(foot1).convex_hull)
    on0 = [foot0.buffer(1e-9).covers(Point(v)) for v in hull]
    return [(hull[i], hull[(i + 1) % len(hull)]) for i in range(len(hull))
            if on0[i] != on0[(i + 1) % len(hull)]]


def _ref_vtps(cop, foot0, foot1):
    edges = _ref_connecting_edges(foot0, foot1)
    if len(edges) != 2:
        c0, c1 = np.array(foot0.centroid.coords[0]), np.array(foot1.centroid.coords[0])
        joint = c1 - c0 if np.linalg.norm(c1 - c0) > 1e-9 else np.array([0.0, 1.0])
        edges = [(cop, cop + joint)] * 2
    (a1, b1), (a2, b2) = edges
    d1, d2 = b1 - a1, b2 - a2
    cross = d1[0] * d2[1] - d1[1] * d2[0]
    if abs(cross) < 1e-9 * np.linalg.norm(d1) * np.linalg.norm(d2):
        direction = d1 / np.linalg.norm(d1)
    else:
        t = ((a2 - a1)[0] * d2[1] - (a2 - a1)[1] * d2[0]) / cross
        direction = cop - (a1 + t * d1)
        norm = np.linalg.norm(direction)
        direction = d1 / np.linalg.norm(d1) if norm < 1e-12 else direction / norm
    reach = 10.0 * (1.0 + max(foot0.length, foot1.length) + float(np.linalg.norm(cop)))
    m0 = _ref_chord_midpoint(foot0, cop, direction, reach)
    m1 = _ref_chord_midpoint(foot1, cop, direction, reach)
    s0, s1 = float((m0 - cop) @ direction), float((m1 - cop) @ direction)
    if s0 > s1:
        s0, s1 = -s0, -s1
    if 0.0 <= s0:
        return np.array([cop, m1]), np.array([1.0, 0.0])
    if 0.0 >= s1:
        return np.array([m0, cop]), np.array([0.0, 1.0])
    w0 = np.linalg.norm(cop - m1) / np.linalg.norm(m0 - m1)
    return np.array([m0, m1]), np.array([w0, 1.0 - w0])


# ------------------------------------------------------------------- random feet
SOLE = box(-0.07, -0.055, 0.15, 0.055)
coord = st.floats(-0.3, 0.3)


@st.composite
def feet(draw):
    """Two soles, each moved and turned; sometimes overlapping."""
    out = []
    for side in (1, -1):
        x = draw(st.floats(-0.25, 0.25))
        y = side * draw(st.floats(0.0, 0.2))
        yaw = draw(st.floats(-0.6, 0.6))
        out.append(translate(rotate(SOLE, yaw, origin=(0, 0), use_radians=True), x, y))
    return out


def _hull(f0, f1):
    return f0.union(f1).convex_hull


@settings(max_examples=300, deadline=None)
@given(feet(), st.floats(1e-4, 0.04))  # shapely empties a buffer by -1e-200
def test_shrink_equals_shapely_buffer(fs, margin):
    for poly in (fs[0], _hull(*fs)):
        ours = planar.shrink(planar.ccw(poly), margin)
        theirs = poly.buffer(-margin)
        if theirs.is_empty:
            assert ours is None
            continue
        assert ours is not None
        # Exactly the polygon cut by every edge moved in by the margin ...
        exact = poly
        V = planar.ccw(poly)
        for i in range(len(V)):
            a, b = np.array(V[i]), np.array(V[(i + 1) % len(V)])
            u = (b - a) / np.linalg.norm(b - a)
            n = np.array([-u[1], u[0]])
            o = a + margin * n
            exact = exact.intersection(Polygon([o - 10 * u, o + 10 * u, o + 10 * u + 10 * n, o - 10 * u + 10 * n]))
        assert Polygon(ours).symmetric_difference(exact).area < 1e-12
        # ... which GEOS approximates: its buffer first simplifies the input by about 1 % of
        # the distance (two feet a milliradian apart: 50 um off for a 3 cm margin).
        assert Polygon(ours).hausdorff_distance(theirs) < 0.01 * margin + 1e-12


@settings(max_examples=300, deadline=None)
@given(feet(), coord, coord)
def test_convex_hull_and_covers_equal_shapely(fs, x, y):
    hull = planar.convex_hull(planar.ccw(fs[0]) + planar.ccw(fs[1]))
    assert Polygon(hull).symmetric_difference(_hull(*fs)).area < 1e-12
    theirs = _hull(*fs)
    if theirs.exterior.distance(Point(x, y)) > 1e-9:
        assert planar.covers(hull, x, y) == theirs.covers(Point(x, y))


@settings(max_examples=300, deadline=None)
@given(feet(), coord, coord, coord, coord, st.floats(0.0, 3.0))
def test_icp_control_inside_equals_the_shapely_version(fs, ix, iy, dx, dy, k):
    poly = _hull(*fs).buffer(-0.015)
    icp, desired = np.array([ix, iy]), np.array([dx, dy])
    # An ICP on the polygon's edge to rounding is a tie between the two branches (move back
    # along the line from inside / nearest point from outside); either answer is right.
    assume(poly.exterior.distance(Point(ix, iy)) > 1e-9)
    assert icp_control_inside(icp, desired, k, poly) == pytest.approx(
        _ref_inside(icp, desired, k, poly), abs=1e-9)


@settings(max_examples=300, deadline=None)
@given(feet(), coord, coord, coord, coord, st.floats(1.01, 3.0))
def test_icp_control_outside_equals_the_shapely_version(fs, ix, iy, gx, gy, k):
    foot = fs[0].buffer(-0.015)
    ref = np.array(foot.centroid.coords[0])
    icp, guide = np.array([ix, iy]), np.array([gx, gy])
    if np.linalg.norm(icp - ref) < 1e-6:
        return
    ours = icp_control_outside(icp, ref, guide, k, foot)
    theirs = _ref_outside(icp, ref, guide, k, foot)
    if ours == pytest.approx(theirs, abs=1e-9):
        return
    # A tie: L_c misses the foot and two vertices are equally close to it (the sole's edge
    # parallel to L_c); shapely's and our vertex order pick different ones.
    d = guide - ref if np.linalg.norm(guide - ref) >= 1e-9 else icp - ref
    n = np.array([-d[1], d[0]]) / np.linalg.norm(d)
    base = ref + k * float(n @ (icp - ref)) * n
    assert abs((ours - base) @ n) == pytest.approx(abs((theirs - base) @ n), abs=1e-9)
    assert not foot.buffer(-1e-9).covers(Point(ours))


@settings(max_examples=300, deadline=None)
@given(feet(), coord, coord)
def test_virtual_toe_points_equal_the_shapely_version(fs, x, y):
    # The CoP is in the support polygon (the stance controller puts it there). Outside it,
    # L_vtp may miss both feet (feet in line, the CoP beside them) and neither version's
    # answer means anything.
    assume(_hull(*fs).buffer(-1e-9).covers(Point(x, y)))
    cop = np.array([x, y])
    v = virtual_toe_points(cop, *fs)
    assert sum(v.fractions) == pytest.approx(1.0) and all(-1e-9 <= f <= 1 + 1e-9 for f in v.fractions)
    if fs[0].intersects(fs[1]):
        # Overlapping soles (which real feet never are): the chords along the centroid line
        # overlap too, and how the CoP is split between them is a matter of rounding in either
        # version (counterexamples found by random draws: fractions 0.2/0.8 against 1/0 for
        # near-coincident soles). The split still puts the CoP where it is asked for.
        assert v.fractions @ v.points == pytest.approx(cop, abs=1e-7)
        return
    points, fractions = _ref_vtps(cop, *fs)
    assert v.fractions == pytest.approx(fractions, abs=1e-7)
    assert v.points == pytest.approx(points, abs=1e-7)


def test_shrink_of_a_polygon_smaller_than_the_margin_is_none():
    assert planar.shrink(planar.ccw(box(0, 0, 0.02, 0.02)), 0.015) is None
    assert planar.shrink(planar.ccw(box(0, 0, 0.2, 0.02)), 0.015) is None
    assert math.isclose(Polygon(planar.shrink(planar.ccw(box(0, 0, 0.2, 0.1)), 0.01)).area, 0.18 * 0.08)


# ------------------------------------- GEOS's own hull and centroid, to the bit
@settings(max_examples=300, deadline=None)
@given(feet(), st.booleans())
def test_geos_convex_hull_and_centroid_equal_shapely_to_the_bit(fs, level):
    if level:   # axis-aligned soles side by side: ties for the lowest vertex
        fs = [translate(SOLE, 0.0, 0.1), translate(SOLE, 0.0, -0.1)]
    hull = fs[0].union(fs[1]).convex_hull
    ours = planar.geos_convex_hull(planar.ccw(fs[0]) + planar.ccw(fs[1]))
    assert ours == [tuple(c) for c in hull.exterior.coords[:-1]]
    assert planar.geos_centroid(ours) == hull.centroid.coords[0]
    for foot in fs:
        ring = [tuple(c) for c in foot.exterior.coords[:-1]]
        assert planar.geos_centroid(ring) == foot.centroid.coords[0]
        assert planar.geos_centroid(ring[::-1]) == pytest.approx(foot.centroid.coords[0], abs=1e-15)
