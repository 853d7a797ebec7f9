"""Fuzz of the capture-region numerics (issue: bad input never gives a silent wrong answer).

Hypothesis throws everything at the public functions: NaN, inf, huge and tiny coordinates,
zero-area, collinear and duplicate-vertex polygons, non-convex and bowtie ones, empty and
multi-part geometry, wrong types. The ONLY allowed outcomes are a ValueError or a region
that passes the invariants checked by check_region (independently of the fast path: C_P
against the shadow-cone construction, the region against shapely's buffer and disk).
Inputs drawn from the clean strategies must not be refused.

benchmarks/fuzz_capture_region.py runs the same properties with many more examples.
"""

import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydrake.common.value import AbstractValue
from shapely.geometry import LineString, MultiPoint, MultiPolygon, Point, Polygon, box
from shapely.geometry.base import BaseGeometry
from shapely.ops import unary_union

from m2v2.capturability.capture_region import (
    CaptureRegionCalculator,
    CaptureRegionParams,
    capturability_margin,
    capture_polygons,
    capture_region,
    support_polygon,
    vertices_vector,
)
from m2v2.capturability.geometry import MIN_RESOLUTION, disk

NAN, INF = float("nan"), float("inf")

# Building the NaN polygons (and Drake copying them) makes shapely warn; that is the point.
pytestmark = pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")

# Every example lives in unit coordinates first and is then scaled and shifted, so that the
# same geometry is tried at 1e-7 m and at 1e3 m, at the origin and 1e7 m away.
scales = st.sampled_from([1.0, 1.0, 1.0, 1e-7, 1e-3, 10.0, 1e3])
shifts = st.sampled_from([0.0, 0.0, 0.0, 1e5, -3e4, 1e7, 123.456])
# No subnormals: GEOS's overlay, which the reference checks use, errs by ~1e-6 on them (m2v2
# flushes them to zero itself; tests/test_capture_region.py covers that).
unit = st.floats(-1.0, 1.0, allow_nan=False, allow_subnormal=False)
bad_numbers = st.sampled_from([NAN, INF, -INF, 1e300, -1e300, None, "0.1", True, [0.1], 1e200])


class Example:
    """One call's arguments, the world transform and whether they were drawn clean."""

    def __init__(self, **kw):
        self.__dict__.update(kw)

    def __repr__(self) -> str:
        def full(v):  # every digit, so that a failure can be replayed
            if isinstance(v, np.ndarray):
                return f"np.array({v.tolist()!r})"
            if isinstance(v, BaseGeometry):
                return f"shapely.from_wkt({shapely.to_wkt(v, rounding_precision=-1)!r})"
            if isinstance(v, list):
                return "[" + ", ".join(full(x) for x in v) + "]"
            return repr(v)
        return "Example(" + ", ".join(f"{k}={full(v)}" for k, v in self.__dict__.items()) + ")"


def one_in(n: int):
    """True about once in n draws. (Hypothesis favours 0 and the ends of integer ranges, so
    st.integers(0, n - 1) == 0 would fire far more often; index 0 here is False, which is
    also what shrinking goes to.)"""
    return st.sampled_from([False] * (n - 1) + [True])


def pick(n: int):
    """An index in range(n), n - 1 (the plain case) most of the time."""
    return st.sampled_from([n - 1] * (3 * n) + list(range(n - 1)))


def _map(pts, scale, shift):
    return [(shift + scale * x, shift + scale * y) for x, y in pts]


@st.composite
def convex_feet(draw):
    pts = [(0.3 * x, 0.2 * y) for x, y in draw(st.lists(st.tuples(unit, unit), min_size=3, max_size=9))]
    hull = MultiPoint(pts).convex_hull
    if not isinstance(hull, Polygon) or hull.area < 1e-3:
        hull = box(-0.3, -0.2, 0.4, 0.25)
    V = list(hull.exterior.coords)[:-1]
    if draw(st.booleans()):
        V = V[::-1]
    k = draw(st.integers(0, len(V) - 1))
    V = V[k:] + V[:k]
    if draw(one_in(5)):  # a duplicate or collinear extra vertex: still the same foot
        i = draw(st.integers(0, len(V) - 1))
        a, b = V[i], V[(i + 1) % len(V)]
        V.insert(i + 1, a if draw(st.booleans()) else ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2))
    return V


@st.composite
def bad_polygons(draw):
    """Things that are not a usable convex support polygon."""
    kind = draw(st.sampled_from(range(12)))
    if kind == 0:
        return Polygon()
    if kind == 1:
        return Polygon([(0, 0), (1, 1), (2, 2)])                       # collinear
    if kind == 2:
        return Polygon([(0, 0), (1, 1), (1, 0), (0, 1)])               # bowtie
    if kind == 3:
        return Polygon([(0, 0), (2, 0), (1, 0.2), (2, 1), (0, 1)])     # non-convex
    if kind == 4:
        return MultiPolygon([box(0, 0, 1, 1), box(2, 0, 3, 1)])        # multi-part
    if kind == 5:
        return LineString([(0, 0), (1, 1)])
    if kind == 6:
        return Point(0, 0)
    if kind == 7:
        x = draw(st.sampled_from([NAN, INF, -INF, 1e300]))
        return Polygon([(0, 0), (x, 1), (1, 0)])
    if kind == 8:
        return draw(st.sampled_from([None, "foot", 3.0, [(0, 0), (1, 0)], [[NAN, 0], [1, 0], [0, 1]]]))
    if kind == 9:
        return Polygon([(0, 0), (1, 0), (1, 1e-14), (0, 1e-14)])       # zero area at its scale
    if kind == 10:
        star = [(math.cos(4 * math.pi * k / 5), math.sin(4 * math.pi * k / 5)) for k in range(5)]
        return Polygon(star)                                            # pentagram
    return box(0, 0, 1, 1).buffer(-0.2).difference(box(0.3, 0.3, 0.5, 0.5))  # with a hole


@st.composite
def allowable(draw):
    """Unit-coordinate allowable regions (clean) or a bad A; returns (A_unit, clean)."""
    kind = draw(st.sampled_from([0] * 6 + [3] * 4 + [6, 7, 8, 9]))
    if kind == 0:
        return [box(-3, -3, 3, 3)], True
    if kind <= 5:
        spec = draw(st.lists(st.tuples(st.floats(-1.5, 1.5, allow_subnormal=False), st.floats(-1.5, 1.5, allow_subnormal=False),
                                       st.floats(0.05, 0.8, allow_subnormal=False), st.floats(0.05, 0.8, allow_subnormal=False)),
                            min_size=1, max_size=6))
        return [box(x, y, x + w, y + h) for x, y, w, h in spec], True
    if kind == 6:  # non-convex and with a hole: the shapely path
        u = Polygon([(-2, -2), (2, -2), (2, 2), (1, 2), (1, -1), (-1, -1), (-1, 2), (-2, 2)])
        holed = Polygon([(-3, -3), (3, -3), (3, 3), (-3, 3)], [[(0.2, 0.2), (0.6, 0.2), (0.6, 0.6)]])
        return [draw(st.sampled_from([u, holed]))], True
    if kind == 7:
        return [box(-1, -1, 1, 1), draw(bad_polygons())], False
    if kind == 8:
        return draw(st.sampled_from([None, box(0, 0, 1, 1), "A", 3, [[(0, 0)]]])), False
    return [], True  # kind 9: nowhere to step


@st.composite
def examples(draw):
    scale, shift = draw(scales), draw(shifts)
    # A foot too small to resolve at its distance from the origin (1e-7 m at 1e5 m) is
    # refused by design (geometry.MIN_RESOLUTION), so such a pair is not clean; most of
    # them are brought back to the origin to keep the refusals a minority.
    clean = 0.01 * scale > MIN_RESOLUTION * 8 * math.ulp(abs(shift) + 3 * scale)
    if not clean and not draw(one_in(4)):
        shift, clean = 0.0, True
    if draw(one_in(10)):
        S, clean = draw(bad_polygons()), False
    else:
        S = Polygon(_map(draw(convex_feet()), scale, shift))
    icp = _map([(draw(st.floats(-0.8, 0.8, allow_subnormal=False)), draw(st.floats(-0.8, 0.8, allow_subnormal=False)))], scale, shift)[0]
    if draw(one_in(10)) and isinstance(S, Polygon) and clean:  # on a vertex or an edge midpoint
        V = list(S.exterior.coords)[:-1]
        i = draw(st.integers(0, len(V) - 1))
        a, b = V[i], V[(i + 1) % len(V)]
        icp = a if draw(st.booleans()) else ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
    icp = np.array(icp)
    if draw(one_in(12)):
        icp, clean = draw(st.sampled_from([np.array([NAN, 0.0]), np.array([0.0, INF]), np.array([1.0]),
                                           None, "ab", np.zeros((2, 2)), [1e300, 0.0]])), False
    A_unit, a_clean = draw(allowable())
    clean &= a_clean
    A = ([Polygon(_map(a.exterior.coords, scale, shift), [_map(h.coords, scale, shift) for h in a.interiors])
          if isinstance(a, Polygon) and not a.is_empty else a for a in A_unit]
         if isinstance(A_unit, list) else A_unit)
    t = draw(st.floats(-0.1, 0.5, allow_subnormal=False))
    omega0 = draw(st.floats(1.0, 4.0, allow_subnormal=False)) / math.sqrt(scale)  # the same dynamics at every scale
    r_max = scale * draw(st.sampled_from([0.0, 0.05, 0.123, 0.3]))
    l_max = scale * draw(st.sampled_from([0.45, 0.2, 0.45, 1.0, 3.0, 0.45, 0.55, 0.0]))
    ref = np.array(_map([(draw(st.floats(-0.3, 0.3, allow_subnormal=False)), draw(st.floats(-0.3, 0.3, allow_subnormal=False)))], scale, shift)[0])
    quad_segs = draw(st.sampled_from([8, 8, 1, 3, 16]))
    keep = draw(st.booleans())
    bad = draw(st.sampled_from([6] * 24 + [0, 1, 2, 3, 4, 5]))  # one bad number in a fifth
    if bad == 0:
        t, clean = draw(bad_numbers), False
    elif bad == 1:
        omega0, clean = draw(st.sampled_from([0.0, -1.0, NAN, INF, None])), False
    elif bad == 2:
        r_max, clean = draw(st.sampled_from([-0.1, NAN, INF, None, "1"])), False
    elif bad == 3:
        l_max, clean = draw(st.sampled_from([-0.1, NAN, INF, 1e300, [1.0]])), False
    elif bad == 4:
        ref, clean = draw(st.sampled_from([np.array([NAN, 0.0]), np.array([INF, 1.0]), None, [0.0]])), False
    elif bad == 5:
        quad_segs, clean = draw(st.sampled_from([0, -1, 2.5, None, True, 10 ** 9])), False
    return Example(S=S, icp=icp, A=A, t=t, omega0=omega0, r_max=r_max, l_max=l_max, ref=ref,
                   quad_segs=quad_segs, keep=keep, scale=scale, shift=shift, clean=clean)


def _shadow_cone(S: Polygon, icp, growth: float, far: float) -> Polygon:
    """Where the ICP can be once the step can be taken, for some CoP in S held till then and
    after: {q + (icp - q) s : q in S, s >= growth}, cut where s reaches `far`. The union over
    s in [g, G] of icp + (1 - s)(S - icp) is the convex hull of its two ends."""
    p = np.asarray(S.exterior.coords)[:-1]
    r = np.asarray(icp, dtype=float)
    near = r * growth + p * (1 - growth)
    far_copy = r * far + p * (1 - far)
    return MultiPoint(np.vstack([near, far_copy])).convex_hull


def check_region(ex: Example) -> str:
    """Runs capture_polygons + capture_region on ex; returns the outcome ('refused', 'empty',
    'inside', 'region') or raises AssertionError for a wrong answer (any other exception
    propagates and fails the property too)."""
    keep = None
    if ex.keep:  # the window the LeafSystem uses; junk radii go in as they are
        both = all(isinstance(v, float) for v in (ex.l_max, ex.r_max))
        keep = (ex.ref, ex.l_max + ex.r_max if both else ex.l_max)
    try:
        cp = capture_polygons(ex.S, ex.icp, ex.A, ex.t, ex.omega0, ex.r_max, ex.l_max, keep_within=keep)
        C = capture_region(cp, ex.ref, quad_segs=ex.quad_segs)
    except ValueError:
        assert not ex.clean, "a clean input was refused"
        return "refused"
    S, A, ref = ex.S, ex.A, np.asarray(ex.ref, dtype=float)
    size = ex.scale
    # Rounding floor of the world coordinates, plus a size-relative allowance.
    tol = 1e-9 * size + 1e-13 * (abs(ex.shift) + size)
    area_tol = tol * size * 50

    assert isinstance(C, (Polygon, MultiPolygon)) and C.is_valid
    assert capturability_margin(C) == C.area
    # In the l_max disk about the reference point.
    if not C.is_empty:
        xy = np.vstack([np.asarray(g.exterior.coords) for g in ([C] if isinstance(C, Polygon) else C.geoms)])
        assert np.max(np.hypot(*(xy - ref).T)) <= ex.l_max + tol
    # C_P inside the allowable regions' union, and C inside that union grown by r_max.
    union_A = unary_union(A) if A else Polygon()
    for c in cp.C_P:
        assert c.difference(union_A).area <= area_tol
    if not C.is_empty:
        # (buffer's chords cut inside the true circle: grow to the circumscribed polygon)
        grown = union_A.buffer(ex.r_max / math.cos(math.pi / 128) + tol, quad_segs=32)
        assert C.difference(grown).area <= area_tol

    # Independent C_P: the ICP inside S leaves A whole, else A cut by the shadow cone.
    growth = math.exp(min(50.0, ex.omega0 * max(0.0, ex.t)))
    d = S.exterior.distance(Point(ex.icp)) if not S.contains(Point(ex.icp)) else 0.0
    window = box(ref[0] - ex.l_max - ex.r_max, ref[1] - ex.l_max - ex.r_max,
                 ref[0] + ex.l_max + ex.r_max, ref[1] + ex.l_max + ex.r_max)
    C_P = unary_union(cp.C_P).intersection(window) if cp.C_P else Polygon()
    if d <= 1e-10 * size:
        expected = union_A.intersection(window)
        outcome = "inside"
    elif d >= 1e-6 * size:
        reach = np.hypot(*(np.asarray(ex.icp) - ref)) + 2 * (ex.l_max + ex.r_max) + 4 * size
        far = growth + 4 * reach / d + 1.0
        expected = union_A.intersection(_shadow_cone(S, ex.icp, growth, far)).intersection(window)
        outcome = "region"
    else:
        expected = None  # within rounding of the boundary: either reading is right
        outcome = "region"
    if expected is not None:
        scale_area = max(window.area, size * size)
        assert C_P.symmetric_difference(expected).area <= 1e-7 * scale_area + area_tol, \
            (C_P.area, expected.area)
    # The region between what the exact offset and disk allow either way of the polygonal
    # arcs: outside the offset by r_max inside the circle l_max, and containing the offset by
    # r_max cos(0.75 quantum) (arc pieces are at most 1.5 quanta) inside the apothem circle.
    if cp.C_P and ex.l_max > 0:
        quantum = math.pi / 2 / ex.quad_segs
        union_C_P = unary_union(cp.C_P)
        outer = union_C_P.buffer(ex.r_max / math.cos(math.pi / 256) + tol, quad_segs=64).intersection(
            disk(ref, ex.l_max / math.cos(math.pi / 256) + tol, quad_segs=64))
        inner = union_C_P.buffer(max(0.0, ex.r_max * math.cos(0.75 * quantum) - tol), quad_segs=64).intersection(
            disk(ref, max(0.0, ex.l_max * math.cos(math.pi / (8 * ex.quad_segs)) - tol), quad_segs=64))
        assert C.difference(outer).area <= area_tol
        assert inner.difference(C).area <= area_tol
    # The region against shapely's own offset and disk of the same C_P (same polygonization).
    if cp.C_P and ex.l_max > 0:
        grown = unary_union([c.buffer(ex.r_max, quad_segs=ex.quad_segs) for c in cp.C_P])
        slow = grown.intersection(disk(ref, ex.l_max, quad_segs=2 * ex.quad_segs))
        assert C.symmetric_difference(slow).area <= 1e-7 * max(slow.area, size * size * 1e-6) + area_tol
        assert C.is_empty == (slow.area <= area_tol) or abs(C.area - slow.area) <= area_tol
    else:
        assert C.is_empty
    # Empty exactly when nothing is capturable.
    if C.is_empty:
        return "empty"
    return outcome


def check_helpers(ex: Example) -> str:
    """support_polygon and vertices_vector on the same inputs: a Polygon / a fixed-size
    vector, or ValueError."""
    try:
        S = support_polygon(ex.S, ex.A)
    except ValueError:
        return "refused"
    assert isinstance(S, Polygon) and (S.is_empty or S.area > 0)
    n = ex.quad_segs if isinstance(ex.quad_segs, int) else 4
    try:
        v = vertices_vector(S, n)
    except ValueError:
        assert isinstance(ex.quad_segs, bool) or not (0 <= n <= 1_000_000)
        return "refused"
    assert v.shape == (1 + 2 * n,)
    return "ok"


def check_calculator(ex: Example, calc: CaptureRegionCalculator) -> str:
    """The LeafSystem on the same inputs through its ports: estimate_valid 0 with an empty
    region and NaN margin for non-finite estimates, the plain functions' region otherwise,
    or ValueError (an unusable polygon, a configuration error)."""
    p = calc._params
    context = calc.CreateDefaultContext()
    w = calc.omega0

    def vec(v, n):
        try:
            a = np.asarray(v, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            return None
        return a[:n] if a.size >= n else None

    icp = vec(ex.icp, 2)
    ref = vec(ex.ref, 2)
    t = ex.t if isinstance(ex.t, float) else None
    if icp is None or ref is None or t is None or not isinstance(ex.S, Polygon):
        return "skipped"  # the ports' own types would refuse these
    com = [icp[0] - 0.1, icp[1] + 0.05, 1.0]
    vel = [0.1 * w, -0.05 * w, 0.0]
    calc.GetInputPort("com").FixValue(context, com)
    calc.GetInputPort("com_velocity").FixValue(context, vel)
    calc.GetInputPort("support_polygon").FixValue(context, AbstractValue.Make(ex.S))
    calc.GetInputPort("contact_reference_point").FixValue(context, ref)
    calc.GetInputPort("time_to_step").FixValue(context, [t])
    if isinstance(ex.A, list):
        calc.GetInputPort("allowable_cop_regions").FixValue(context, AbstractValue.Make(ex.A))
    else:
        return "skipped"
    try:
        valid = calc.GetOutputPort("estimate_valid").Eval(context)[0]
    except ValueError:
        return "refused"
    margin = calc.GetOutputPort("capturability_margin").Eval(context)[0]
    region = calc.GetOutputPort("capture_region").Eval(context)
    out_icp = calc.GetOutputPort("icp").Eval(context)
    if valid == 0.0:
        assert region.is_empty and math.isnan(margin)
        finite = np.isfinite(out_icp).all()
        assert finite == bool(np.isfinite(com).all() and np.isfinite(vel).all() and np.isfinite(out_icp).all())
        return "invalid"
    assert valid == 1.0
    assert np.isfinite([*com, *vel, *ref, t]).all()
    cp = capture_polygons(ex.S, out_icp, ex.A, t, w, p.r_max, p.l_max, keep_within=(ref, p.l_max + p.r_max))
    expected = capture_region(cp, ref, p.quad_segs)
    # The port's margin is summed from the vertices (no shapely on that path): GEOS's area
    # of the same polygon agrees to rounding.
    assert abs(margin - region.area) <= 1e-12 * max(1.0, region.area)
    assert region.symmetric_difference(expected).area <= 1e-9 * max(1.0, expected.area)
    return "valid"


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(examples())
def test_capture_region_is_right_or_refused(ex):
    check_region(ex)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(examples())
def test_support_polygon_and_vertices_vector_are_right_or_refused(ex):
    check_helpers(ex)


CALCULATOR = CaptureRegionCalculator(CaptureRegionParams(z0=0.94, r_max=0.123, l_max=0.45, max_vertices=32))


def poison(ex: Example, value, where: int) -> None:
    """A failed estimate on one port: value (NaN, inf or None for none) into the ICP, the
    reference point, time_to_step or a support polygon vertex (where = 0..3; 4: nowhere)."""
    if value is None:
        return
    if where == 0:
        ex.icp = np.array([value, 0.0])
    elif where == 1:
        ex.ref = np.array([0.0, value])
    elif where == 2:
        ex.t = value
    elif where == 3 and isinstance(ex.S, Polygon) and not ex.S.is_empty:
        V = list(ex.S.exterior.coords)[:-1]
        ex.S = Polygon([V[0], (value, V[1][1])] + V[2:])  # not the first: the ring must close


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(examples(), st.sampled_from([None, NAN, INF]), st.integers(0, 4))
def test_calculator_is_right_invalid_or_refused(ex, value, where):
    poison(ex, value, where)
    check_calculator(ex, CALCULATOR)
