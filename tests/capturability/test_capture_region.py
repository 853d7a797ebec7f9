"""Algorithm 1 and the capture region (Sec. 4.2, Figs. 5-6): hand-computed cases,
degenerate input, and the LeafSystem through its ports."""

import math
import warnings

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from shapely.geometry import Polygon, box

from m2v2.capturability.capture_region import (CaptureRegionCalculator, CaptureRegionParams, bound,
                                 capturability_margin, capture_polygons, capture_region,
                                 instantaneous_capture_point, support_polygon, vertices_vector,
                                 visible_vertices)
from m2v2.capturability.geometry import PolygonError, as_polygon, max_distance_to_boundary

UNIT_SQUARE = Polygon([(0, 0), (0, 1), (1, 1), (1, 0)])  # clockwise
BIG = [box(-10, -10, 10, 10)]


def test_icp_definition():
    """Line 1: r_ic = P r + r_dot / omega0."""
    icp = instantaneous_capture_point(np.array([0.1, -0.2, 1.0]), np.array([0.5, 0.25, -3.0]), 2.0)
    assert np.allclose(icp, [0.35, -0.075])


def test_visible_vertices_rightmost_first():
    """From (2, 0.5), looking at the unit square in -x, the right hand is +y: the facing edge
    runs (1, 1) -> (1, 0) clockwise, so (1, 1) is the rightmost, (1, 0) the leftmost."""
    assert np.allclose(visible_vertices(UNIT_SQUARE, np.array([2.0, 0.5])), [[1, 1], [1, 0]])
    # From the front-left corner region two edges face the point: three vertices.
    assert np.allclose(visible_vertices(UNIT_SQUARE, np.array([2.0, 2.0])), [[0, 1], [1, 1], [1, 0]])
    # Counter-clockwise input gives the same clockwise answer.
    ccw = Polygon(list(UNIT_SQUARE.exterior.coords)[::-1])
    assert np.allclose(visible_vertices(ccw, np.array([2.0, 2.0])), [[0, 1], [1, 1], [1, 0]])
    with pytest.raises(ValueError, match="inside"):
        visible_vertices(UNIT_SQUARE, np.array([0.5, 0.5]))


def test_bound_keeps_the_right_half_plane():
    """Right of the directed line (0, 0.5) -> (1, 0.5) (pointing +x) is y <= 0.5."""
    (lower,) = bound([UNIT_SQUARE], np.array([0, 0.5]), np.array([1, 0.5]))
    assert lower.equals(box(0, 0, 1, 0.5))
    (whole,) = bound([UNIT_SQUARE], np.array([0, 2.0]), np.array([1, 2.0]))  # keep y <= 2
    assert whole.equals(UNIT_SQUARE)
    assert bound([UNIT_SQUARE], np.array([0, -1.0]), np.array([1, -1.0])) == []  # y <= -1
    (whole,) = bound([UNIT_SQUARE], np.array([1, -1.0]), np.array([0, -1.0]))  # y >= -1
    assert whole.equals(UNIT_SQUARE)
    # A non-convex polygon goes through shapely and may split in two.
    u_shape = Polygon([(0, 0), (3, 0), (3, 2), (2, 2), (2, 1), (1, 1), (1, 2), (0, 2)])
    pieces = bound([u_shape], np.array([0, 1.5]), np.array([-1, 1.5]))  # keep y >= 1.5
    assert len(pieces) == 2 and sum(p.area for p in pieces) == pytest.approx(1.0)


def test_hand_computed_capture_polygons():
    """Unit square S, ICP (2, 0.5), omega0 = 1, step possible in ln 2 s (growth e^{omega0 t} = 2).

    Visible q0 = (1, 1), q1 = (1, 0); p_i = (r_ic - q_i) 2 + q_i: p0 = (3, 0), p1 = (3, 1).
    Line 8 (through q0 and r_ic): keep y >= 1.5 - x/2. Line 9 (through q1 and r_ic): keep
    y <= x/2 - 1/2. Line 11 (p0 -> p1, pointing +y): keep x >= 3. Within A = [-10, 10]^2 this
    is the trapezoid x in [3, 10] whose y spans [0, 1] at x = 3 and [-3.5, 4.5] at x = 10:
    area (1 + 8) / 2 * 7 = 31.5.
    """
    cp = capture_polygons(UNIT_SQUARE, np.array([2.0, 0.5]), BIG, math.log(2.0), 1.0, 0.1, 100.0)
    assert np.allclose(cp.visible, [[1, 1], [1, 0]])
    assert np.allclose(cp.predicted, [[3, 0], [3, 1]])
    (C,) = cp.C_P
    assert C.area == pytest.approx(31.5)
    expected = Polygon([(3, 0), (3, 1), (10, 4.5), (10, -3.5)])
    assert C.symmetric_difference(expected).area < 1e-9


def test_step_due_now_gives_the_wedge_beyond_the_icp():
    """time_to_step <= 0: p_i = r_ic, only lines 8 and 9 remain: the wedge with apex (2, 0.5)
    out to x = 10, y in [-3.5, 4.5] there: area 8 * 8 / 2 = 32. Negative times clamp to 0."""
    for t in (0.0, -0.3):
        (C,) = capture_polygons(UNIT_SQUARE, np.array([2.0, 0.5]), BIG, t, 1.0, 0.1, 100.0).C_P
        assert C.area == pytest.approx(32.0)


def test_capture_region_offsets_by_r_max_then_cuts_by_l_max():
    """A single stone [3, 4] x [0, 1] lies wholly inside C_P of the case above, so C_P is the
    stone; offset by r_max = 0.1 its area is 1 + 4 * 0.1 + (32-gon of radius 0.1). With l_max
    large nothing is cut; with l_max = 3 about (0.5, 0.5) only the part within 3 m is left."""
    stone = [box(3, 0, 4, 1)]
    cp = capture_polygons(UNIT_SQUARE, np.array([2.0, 0.5]), stone, math.log(2.0), 1.0, 0.1, 100.0)
    assert cp.C_P[0].equals(stone[0])
    C = capture_region(cp, np.array([0.5, 0.5]), quad_segs=8)
    corner = 16 * 0.1 ** 2 * math.sin(2 * math.pi / 32)
    assert capturability_margin(C) == pytest.approx(1 + 0.4 + corner, abs=1e-6)
    cp.l_max = 3.0
    C3 = capture_region(cp, np.array([0.5, 0.5]))
    assert C3.area < C.area
    assert max(np.hypot(x - 0.5, y - 0.5) for x, y in C3.exterior.coords) <= 3.0 + 1e-9


@pytest.mark.parametrize("icp", [(0.5, 0.5), (1.0, 0.5), (1.0, 1.0), (0.0, 0.0)])
def test_icp_inside_on_an_edge_or_on_a_vertex_leaves_A_whole(icp):
    cp = capture_polygons(UNIT_SQUARE, np.array(icp), BIG, 0.5, 3.0, 0.1, 1.0)
    assert cp.C_P == BIG
    assert len(cp.visible) == 0


def test_empty_allowable_regions_capture_nothing():
    cp = capture_polygons(UNIT_SQUARE, np.array([2.0, 0.5]), [], 0.5, 3.0, 0.1, 1.0)
    assert cp.C_P == []
    C = capture_region(cp, np.array([0.5, 0.5]))
    assert C.is_empty and capturability_margin(C) == 0.0


def test_hopeless_icp_gives_an_empty_region_without_overflow():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for t in (0.5, 1e3):
            cp = capture_polygons(UNIT_SQUARE, np.array([100.0, 0.5]), BIG, t, 3.18, 0.12, 0.55)
            C = capture_region(cp, np.array([0.5, 0.5]))
            assert C.is_empty and capturability_margin(C) == 0.0


def test_vertex_order_and_start_do_not_matter():
    foot = [(0.15, 0.055), (-0.07, 0.055), (-0.07, -0.055), (0.15, -0.055)]
    icp, ref = np.array([0.35, 0.12]), np.array([0.04, 0.0])
    regions = []
    for verts in (foot, foot[::-1], foot[2:] + foot[:2], (foot[::-1])[1:] + (foot[::-1])[:1]):
        cp = capture_polygons(Polygon(verts), icp, BIG, 0.3, 3.18, 0.123, 0.55)
        regions.append(capture_region(cp, ref))
    for r in regions[1:]:
        assert r.symmetric_difference(regions[0]).area < 1e-12


@pytest.mark.parametrize("bad,why", [
    ([(0, 0), (1, 1), (2, 2)], "zero area"),
    ([(0, 0), (1, 1), (1, 0), (0, 1)], "not a valid polygon"),
    ([(0, 0), (1, 0)], "n >= 3"),
    ([(0, 0), (1, 0), (np.nan, 1)], "finite"),
])
def test_unusable_polygons_are_named(bad, why):
    with pytest.raises(PolygonError, match=f"left foot.*{why}|{why}.*"):
        as_polygon(bad, "left foot")
    with pytest.raises(ValueError, match="left foot"):
        as_polygon(bad, "left foot")


def test_support_polygon_of_a_foot_partly_on_stones():
    foot = box(0, 0, 0.2, 0.1)
    stones = [box(-1, -1, 0.05, 1), box(0.15, -1, 1, 1)]
    S = support_polygon(foot, stones)
    assert S.equals(foot)  # the convex hull bridges the gap between the two contacts
    assert support_polygon(foot, [box(0.1, -1, 1, 1)]).equals(box(0.1, 0, 0.2, 0.1))


def test_r_max_of_our_sole():
    sole = box(-0.07, -0.055, 0.15, 0.055)
    assert max_distance_to_boundary(sole, (0.04, 0.0)) == pytest.approx(math.hypot(0.11, 0.055))
    assert CaptureRegionParams().r_max == pytest.approx(math.hypot(0.11, 0.055), abs=1e-4)


def test_vertices_vector_layout():
    v = vertices_vector(box(0, 0, 1, 1), 8)
    assert v.shape == (17,) and v[0] == 5
    assert np.isnan(v[11:]).all()
    assert np.isnan(vertices_vector(Polygon(), 4)[1:]).all() and vertices_vector(Polygon(), 4)[0] == 0


def _calculator_context(calc, com, com_velocity, support, reference, time_to_step):
    context = calc.CreateDefaultContext()
    calc.GetInputPort("com").FixValue(context, com)
    calc.GetInputPort("com_velocity").FixValue(context, com_velocity)
    calc.GetInputPort("support_polygon").FixValue(context, AbstractValue.Make(support))
    calc.GetInputPort("contact_reference_point").FixValue(context, reference)
    calc.GetInputPort("time_to_step").FixValue(context, [time_to_step])
    return context


def test_calculator_through_its_ports():
    """z0 = g gives omega0 = 1: CoM (1.5, 0.5) moving (0.5, 0) has its ICP at (2, 0.5), the
    hand-computed case above; with stones [3, 4] x [0, 1] and r_max = 0.1, l_max = 100 the
    margin is the offset stone's area."""
    params = CaptureRegionParams(z0=9.81, r_max=0.1, l_max=100.0, max_vertices=64)
    calc = CaptureRegionCalculator(params)
    assert calc.omega0 == pytest.approx(1.0)
    context = _calculator_context(calc, [1.5, 0.5, 9.81], [0.5, 0.0, 0.0], UNIT_SQUARE,
                                  [0.5, 0.5], math.log(2.0))
    calc.GetInputPort("allowable_cop_regions").FixValue(context, AbstractValue.Make([box(3, 0, 4, 1)]))
    assert np.allclose(calc.GetOutputPort("icp").Eval(context), [2.0, 0.5])
    corner = 16 * 0.1 ** 2 * math.sin(2 * math.pi / 32)
    margin = calc.GetOutputPort("capturability_margin").Eval(context)[0]
    assert margin == pytest.approx(1.4 + corner, abs=1e-6)
    region = calc.GetOutputPort("capture_region").Eval(context)
    assert region.area == pytest.approx(margin)
    verts = calc.GetOutputPort("capture_region_vertices").Eval(context)
    assert verts.shape == (129,) and 8 < verts[0] <= 64


def test_calculator_defaults_to_unbounded_ground_and_validates_its_support_polygon():
    with pytest.raises(ValueError, match="z0"):
        CaptureRegionCalculator()   # no CoM height given: refuse rather than guess
    calc = CaptureRegionCalculator(CaptureRegionParams(z0=0.94))
    foot = box(-0.07, -0.055, 0.15, 0.055)
    inside = _calculator_context(calc, [0.0, 0.0, 0.97], [0.0, 0.0, 0.0], foot, [0.04, 0.0], 0.5)
    # ICP in the foot: C = disk(l_max) about the reference point (within the polygonal disk).
    margin = calc.GetOutputPort("capturability_margin").Eval(inside)[0]
    assert margin == pytest.approx(math.pi * CaptureRegionParams().l_max ** 2, rel=0.01)
    bad = _calculator_context(calc, [0.0, 0.0, 0.97], [0.0, 0.0, 0.0],
                              Polygon([(0, 0), (1, 1), (1, 0), (0, 1)]), [0.04, 0.0], 0.5)
    with pytest.raises(ValueError, match="support_polygon"):
        calc.GetOutputPort("capturability_margin").Eval(bad)
