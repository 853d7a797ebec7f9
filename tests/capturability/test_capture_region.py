"""Algorithm 1 and the capture region (Sec. 4.2, Figs. 5-6): hand-computed cases,
degenerate input, and the LeafSystem through its ports."""

import math
import warnings

import numpy as np
import pytest
import shapely
from pydrake.common.value import AbstractValue
from shapely.geometry import Polygon, box
from shapely.ops import unary_union

from m2v2.capturability.capture_region import (
    CaptureRegionCalculator,
    CaptureRegionParams,
    _clip_to_window,
    _clip_to_window_sides,
    _polygon_of,
    bound,
    capturability_margin,
    capture_polygons,
    capture_region,
    foot_support_polygon,
    instantaneous_capture_point,
    omega0_of,
    step_sole,
    vertices_vector,
    visible_vertices,
)
from m2v2.capturability.geometry import PolygonError, as_polygon, disk, max_distance_to_boundary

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
    S = foot_support_polygon(foot, stones)
    assert S.equals(foot)  # the convex hull bridges the gap between the two contacts
    assert foot_support_polygon(foot, [box(0.1, -1, 1, 1)]).equals(box(0.1, 0, 0.2, 0.1))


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


@pytest.mark.parametrize("max_vertices", [4, 13, 64])
@pytest.mark.parametrize("icp_x, l_max, stones", [
    (0.5, 1.5, None), (1.2, 1.5, None), (2.0, 100.0, [box(3, 0, 4, 1)]),
    (2.0, 100.0, [box(2.2, 0, 2.6, 1), box(2.5, 0.5, 3.5, 2)])])   # two overlapping pieces
@pytest.mark.parametrize("region_first", [False, True])
def test_vertex_record_port_equals_vertices_vector_of_the_region(max_vertices, icp_x, l_max, stones, region_first):
    """The logged record (built from the vertex lists, without shapely, for one piece) is
    vertices_vector of the `capture_region` port's geometry, to the bit, truncated or not,
    whether the record or the region port is read first."""
    calc = CaptureRegionCalculator(CaptureRegionParams(z0=9.81, r_max=0.1, l_max=l_max, max_vertices=max_vertices))
    context = _calculator_context(calc, [icp_x - 0.5, 0.5, 9.81], [0.5, 0.0, 0.0], UNIT_SQUARE,
                                  [0.5, 0.5], math.log(2.0))
    if stones is not None:
        calc.GetInputPort("allowable_cop_regions").FixValue(context, AbstractValue.Make(stones))
    if region_first:
        calc.GetOutputPort("capture_region").Eval(context)
    record = calc.GetOutputPort("capture_region_vertices").Eval(context)
    expected = vertices_vector(calc.GetOutputPort("capture_region").Eval(context), max_vertices)
    assert expected[0] > 0
    assert np.array_equal(record, expected, equal_nan=True)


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


# --- Bad input never gives a silent wrong answer -----------------------------------------

NAN = float("nan")
FOOT = box(-0.07, -0.055, 0.15, 0.055)


@pytest.mark.parametrize("kwargs,name", [
    ({"icp": np.array([NAN, 0.0])}, "icp"),
    ({"icp": np.array([np.inf, 0.0])}, "icp"),
    ({"icp": np.array([0.3])}, "icp"),
    ({"icp": "ab"}, "icp"),
    ({"time_to_step": NAN}, "time_to_step"),
    ({"time_to_step": None}, "time_to_step"),
    ({"omega0": 0.0}, "omega0"),
    ({"omega0": -1.0}, "omega0"),
    ({"r_max": -0.1}, "r_max"),
    ({"l_max": -0.1}, "l_max"),
    ({"l_max": NAN}, "l_max"),
    ({"S": Polygon([(0, 0), (0.2, 0), (0.1, 0.02), (0.2, 0.1), (0, 0.1)])}, "S"),  # non-convex
    ({"S": Polygon()}, "S"),
    ({"S": box(0, 0, 1, 1).union(box(2, 0, 3, 1))}, "S"),  # multi-part
    ({"S": Polygon([(0, 0), (NAN, 1), (1, 0)])}, "S"),
    ({"S": Polygon([(0, 0), (1e300 * 10, 1), (1, 0)])}, "S"),
    ({"A": [Polygon([(0, 0), (1, 1), (1, 0), (0, 1)])]}, r"A\[0\]"),  # bowtie
    ({"A": [box(0, 0, 1, 1).union(box(2, 0, 3, 1))]}, r"A\[0\]"),
    ({"A": box(0, 0, 1, 1)}, "A"),
    ({"A": [None]}, r"A\[0\]"),
    ({"keep_within": (np.array([NAN, 0.0]), 1.0)}, "keep_within"),
    ({"keep_within": (np.zeros(2), -1.0)}, "keep_within"),
])
def test_capture_polygons_names_the_bad_argument(kwargs, name):
    args = {"S": FOOT, "icp": np.array([0.3, 0.1]), "A": BIG, "time_to_step": 0.2, "omega0": 3.2,
                "r_max": 0.12, "l_max": 0.5}
    args.update(kwargs)
    with pytest.raises(ValueError, match=f"^{name}"):
        capture_polygons(**args)


def test_icp_and_region_functions_name_the_bad_argument():
    with pytest.raises(ValueError, match="^com:"):
        instantaneous_capture_point([NAN, 0, 1], [0, 0, 0], 3.0)
    with pytest.raises(ValueError, match="^com_velocity:"):
        instantaneous_capture_point([0, 0, 1], [0, np.inf, 0], 3.0)
    with pytest.raises(ValueError, match="^omega0:"):
        instantaneous_capture_point([0, 0, 1], [0, 0, 0], 0.0)
    cp = capture_polygons(FOOT, np.array([0.3, 0.1]), BIG, 0.2, 3.2, 0.12, 0.5)
    with pytest.raises(ValueError, match="^reference_point:"):
        capture_region(cp, np.array([NAN, 0.0]))
    with pytest.raises(ValueError, match="^quad_segs:"):
        capture_region(cp, np.zeros(2), quad_segs=0)
    with pytest.raises(ValueError, match="^quad_segs:"):
        capture_region(cp, np.zeros(2), quad_segs=2.5)
    with pytest.raises(ValueError, match="^offset:"):
        capture_region(cp, np.zeros(2), offset=-1.0)
    cp.l_max = NAN
    with pytest.raises(ValueError, match="^cp.l_max:"):
        capture_region(cp, np.zeros(2))
    with pytest.raises(ValueError, match="^cp:"):
        capture_region(None, np.zeros(2))
    with pytest.raises(ValueError, match="^max_vertices:"):
        vertices_vector(box(0, 0, 1, 1), -1)
    with pytest.raises(ValueError, match="^p:"):
        visible_vertices(UNIT_SQUARE, np.array([NAN, 0.0]))
    with pytest.raises(ValueError, match="^r1:"):
        bound([UNIT_SQUARE], np.array([0.0, 0.5]), np.array([0.0, 0.5]))
    with pytest.raises(ValueError, match="^z0:"):
        omega0_of(NAN)


@pytest.mark.parametrize("shift", [0.0, 1e5, -3e7])
def test_inside_tolerance_is_relative_to_the_foot_not_to_the_world(shift):
    """The same foot and ICP give the same answer wherever they are: an ICP 5 cm outside is
    outside at 1e5 m too; on the edge is inside."""
    foot = Polygon([(x + shift, y + shift) for x, y in FOOT.exterior.coords])
    outside = capture_polygons(foot, np.array([0.20 + shift, shift]), BIG, 0.2, 3.2, 0.12, 0.5)
    assert len(outside.visible) == 2
    on_edge = capture_polygons(foot, np.array([0.15 + shift, 0.01 + shift]), BIG, 0.2, 3.2, 0.12, 0.5)
    assert len(on_edge.visible) == 0


def test_a_tiny_foot_does_not_contain_everything():
    s = 1e-7
    tiny = box(0, 0, s, s)
    cp = capture_polygons(tiny, np.array([2 * s, 0.5 * s]), [box(-1, -1, 1, 1)], 0.2, 3.2, 0.0, 1.0)
    assert len(cp.visible) == 2
    assert capture_polygons(tiny, np.array([0.5 * s, 0.5 * s]), [box(-1, -1, 1, 1)], 0.2, 3.2,
                            0.0, 1.0).C_P == [box(-1, -1, 1, 1)]


def test_support_polygon_is_always_a_polygon():
    foot = box(0, 0, 0.2, 0.1)
    assert isinstance(foot_support_polygon(foot, [box(0.2, -1, 1, 1)]), Polygon)   # touches along a line
    assert foot_support_polygon(foot, [box(0.2, -1, 1, 1)]).is_empty
    assert foot_support_polygon(foot, [box(0.2, 0.1, 1, 1)]).is_empty              # at a point
    assert foot_support_polygon(foot, [box(5, 5, 6, 6)]).is_empty                  # off A
    assert foot_support_polygon(foot, []).is_empty
    with pytest.raises(ValueError, match="foot"):
        foot_support_polygon(Polygon([(0, 0), (1, 1), (1, 0), (0, 1)]), None)
    with pytest.raises(ValueError, match=r"A\[0\]"):
        foot_support_polygon(foot, [Polygon([(0, 0), (1, 1), (1, 0), (0, 1)])])


def test_params_validate_names_the_field():
    CaptureRegionParams().validate()  # z0 = None is allowed (derived from the model)
    for field_name, value in [("z0", -1.0), ("z0", NAN), ("r_max", -0.1), ("l_max", np.inf),
                              ("max_vertices", -1), ("max_vertices", 2.0), ("quad_segs", 0)]:
        params = CaptureRegionParams(**{"z0": 0.9, field_name: value})
        with pytest.raises(ValueError, match=rf"^capture_region\.{field_name}: "):
            params.validate()
        with pytest.raises(ValueError, match=rf"^scenario\.c\.{field_name}: "):
            params.validate("scenario.c")
        with pytest.raises(ValueError, match=rf"^capture_region\.{field_name}: "):
            CaptureRegionCalculator(params)
    with pytest.raises(ValueError, match=r"^capture_region\.max_vertices: expected an integer >= 1, got -1$"):
        CaptureRegionParams(max_vertices=-1).validate()


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")  # NaN polygons
@pytest.mark.parametrize("port,value", [
    ("com", [NAN, 0.0, 0.97]), ("com", [0.0, np.inf, 0.97]), ("com_velocity", [NAN, 0.0, 0.0]),
    ("contact_reference_point", [0.04, NAN]), ("time_to_step", [NAN]), ("time_to_step", [np.inf]),
    ("support_polygon", Polygon([(0, 0), (0, 0.1), (NAN, 0.1), (0.2, 0)])),
])
def test_calculator_reports_a_non_finite_estimate_instead_of_a_region(port, value):
    """A NaN or infinite estimate gives estimate_valid = 0, an empty region, a NaN margin and
    (when the ICP itself is not finite) a NaN ICP, without raising in the callback."""
    calc = CaptureRegionCalculator(CaptureRegionParams(z0=0.94, max_vertices=16))
    context = _calculator_context(calc, [0.0, 0.0, 0.97], [0.3, 0.0, 0.0], FOOT, [0.04, 0.0], 0.2)
    assert calc.GetOutputPort("estimate_valid").Eval(context)[0] == 1.0
    assert calc.GetOutputPort("capturability_margin").Eval(context)[0] > 0
    if port == "support_polygon":
        calc.GetInputPort(port).FixValue(context, AbstractValue.Make(value))
    else:
        calc.GetInputPort(port).FixValue(context, value)
    assert calc.GetOutputPort("estimate_valid").Eval(context)[0] == 0.0
    assert calc.GetOutputPort("capture_region").Eval(context).is_empty
    assert math.isnan(calc.GetOutputPort("capturability_margin").Eval(context)[0])
    verts = calc.GetOutputPort("capture_region_vertices").Eval(context)
    assert verts[0] == 0 and np.isnan(verts[1:]).all()
    icp = calc.GetOutputPort("icp").Eval(context)
    assert np.isnan(icp).all() == (port in ("com", "com_velocity"))
    # Recovers when the estimate is finite again.
    fresh = _calculator_context(calc, [0.0, 0.0, 0.97], [0.3, 0.0, 0.0], FOOT, [0.04, 0.0], 0.2)
    assert calc.GetOutputPort("estimate_valid").Eval(fresh)[0] == 1.0


def test_calculator_keeps_raising_for_a_non_convex_support_polygon():
    calc = CaptureRegionCalculator(CaptureRegionParams(z0=0.94))
    concave = Polygon([(0, 0), (0.2, 0), (0.1, 0.02), (0.2, 0.1), (0, 0.1)])
    context = _calculator_context(calc, [0.0, 0.0, 0.97], [0.3, 0.0, 0.0], concave, [0.04, 0.0], 0.2)
    with pytest.raises(ValueError, match="support_polygon.*convex"):
        calc.GetOutputPort("capturability_margin").Eval(context)


def test_fast_path_matches_shapely_buffer_and_disk():
    """The closed-form offset and disk cut against shapely's buffer and intersection."""
    from m2v2.capturability.geometry import disk
    icp, ref = np.array([0.30, 0.12]), np.array([0.04, 0.0])
    for A in (BIG, [box(x, y, x + 0.12, y + 0.12) for x in (-0.4, 0.1, 0.35) for y in (-0.35, 0.05, 0.3)]):
        cp = capture_polygons(FOOT, icp, A, 0.25, 3.23, 0.123, 0.45)
        fast = capture_region(cp, ref)
        slow = unary_union([c.buffer(0.123, quad_segs=8) for c in cp.C_P]).intersection(
            disk(ref, 0.45, quad_segs=16))
        assert fast.symmetric_difference(slow).area < 1e-12 * max(1.0, slow.area)
        assert fast.area == pytest.approx(slow.area, rel=1e-12)


def test_subnormal_coordinates_are_zeros():
    """GEOS's overlay errs by ~1e-6 m on subnormal coordinates; they are flushed to zero."""
    stone = Polygon([(0.5, 2.225e-311), (0.5, 0.5), (0, 0.5), (0, 2.225e-311)])
    cp = capture_polygons(box(-0.3, -0.2, 0.4, 0.25), np.array([0.0, 0.0]), [stone], 0.0, 1.0, 0.0, 0.45)
    assert cp.C_P[0].equals(box(0, 0, 0.5, 0.5))
    C = capture_region(cp, np.array([0.0, 0.25]))
    assert C.area == pytest.approx(box(0, 0, 0.5, 0.5).intersection(disk((0, 0.25), 0.45, 16)).area, rel=1e-12)


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")  # NaN polygons
def test_calculator_reports_non_finite_allowable_regions_as_an_invalid_estimate():
    """The state machine centres the allowable regions on the estimated feet: NaN feet give
    NaN regions (or None, shapely.box's answer to NaN), reported, not raised."""
    import shapely

    from m2v2.capturability.geometry import unbounded_ground
    calc = CaptureRegionCalculator(CaptureRegionParams(z0=0.94))
    context = _calculator_context(calc, [0.0, 0.0, 0.97], [0.3, 0.0, 0.0], FOOT, [0.04, 0.0], 0.2)
    for regions in ([shapely.box(NAN, -1, 1, 1)], [Polygon([(-1, -1), (-1, NAN), (1, 1), (1, -1)])]):
        calc.GetInputPort("allowable_cop_regions").FixValue(context, AbstractValue.Make(regions))
        assert calc.GetOutputPort("estimate_valid").Eval(context)[0] == 0.0
        assert calc.GetOutputPort("capture_region").Eval(context).is_empty
    with pytest.raises(ValueError, match="^half_size"):
        unbounded_ground([0.0, 0.0], -1.0)
    with pytest.raises(ValueError, match="^center"):
        unbounded_ground([NAN, 0.0], 1.0)


def test_calculator_input_checks_read_each_polygon_once_with_the_same_answers():
    # The calculator reads an input polygon's coordinates once (_finite_ring) for the
    # finiteness test and as the ring the checks take: the same answer, error or refusal as
    # the general path (the finiteness test on numpy, then checked_polygon) on every kind.
    from m2v2.capturability import capture_region as cr
    from m2v2.capturability import geometry as g

    def general(S):
        if not S.is_empty and not (np.abs(shapely.get_coordinates(S)) <= g.MAX_LENGTH).all():
            return "non-finite"
        return g._checked_polygon(S, "S")

    def once(S):
        ring = cr._finite_ring(S)
        if ring is cr._NON_FINITE:
            return "non-finite"
        return g._checked_polygon(S, "S") if ring is None else g.checked_polygon_with_ring(S, ring, "S")

    def answer(f, S):
        g._CHECKED.clear()
        try:
            return f(S)
        except ValueError as e:
            return type(e), str(e)

    rng = np.random.default_rng(3)
    with np.errstate(invalid="ignore"):   # the NaN ring is meant: shapely warns as it builds it
        cases = [box(0, 0, 1, 1), Polygon(), Polygon([(0, 0), (1, 0), (1, 1), (0.5, 0.2), (0, 1)]),
                 Polygon([(0, 0), (2, 0), (2, 2), (0, 2)], [[(0.5, 0.5), (1, 0.5), (1, 1)]]),
                 Polygon([(0, 0), (2, 0), (2, 2), (0, 2)], [[(0.5, 0.5), (1, 0.5), (math.inf, 1)]]),
                 Polygon([(0, 0), (1, 0), (math.nan, 1)]), Polygon([(0, 0), (1.5e100, 0), (1.5e100, 1e99)]),
                 Polygon([(0, 0), (1, 1), (1, 0), (0, 1)]), Polygon([(0, 0), (1e-120, 0), (1, 1), (0, 1)]),
                 Polygon([(0, 0), (1, 0), (2, 0)])]
    cases += [shapely.polygons(rng.normal(size=(int(rng.integers(3, 8)), 2))) for _ in range(100)]
    cases += [shapely.convex_hull(shapely.multipoints(rng.normal(size=(8, 2)) * 10 ** rng.uniform(-8, 8)))
              for _ in range(100)]
    for S in cases:
        assert answer(once, S) == answer(general, S), S


def test_hot_loops_equal_their_plain_index_loops_to_the_bit():
    # extent_and_floor and _twice_area run with carried differences; the same operations in
    # the same order as these plain loops. (clip_list_right_of is its own index loop again:
    # its clips are held by the window-clip and region tests.)
    import random

    from m2v2.capturability import capture_region as cr
    from m2v2.capturability import geometry as g

    def twice_area(W):
        s = 0.0
        for i in range(1, len(W) - 1):
            s += (W[i][0] - W[0][0]) * (W[i + 1][1] - W[0][1]) - (W[i + 1][0] - W[0][0]) * (W[i][1] - W[0][1])
        return s

    rng = random.Random(11)
    for _ in range(3000):
        scale, n = 10 ** rng.uniform(-4, 4), rng.randint(3, 30)
        V = [(rng.gauss(0, scale), rng.gauss(0, scale)) for _ in range(n)]
        xs, ys = [x for x, _ in V], [y for _, y in V]
        assert g.extent_and_floor(V) == (max(max(xs) - min(xs), max(ys) - min(ys)),
                                         8.0 * math.ulp(max(max(xs), max(ys), -min(xs), -min(ys))))
        assert repr(cr._twice_area(V)) == repr(twice_area(V))


def test_window_clip_equals_four_half_plane_clips_to_the_bit():
    """_clip_to_window drops the zero products of the axis-parallel sides: the same vertices,
    to the bit, as clip_list_right_of side by side, on random convex polygons and windows
    (vertices on the window's lines and corners among them), and the same refusal of a
    degenerate window."""
    rng = np.random.default_rng(7)
    for k in range(20000):
        n = int(rng.integers(3, 9))
        cx, cy = rng.uniform(-3, 3, 2)
        a = np.sort(rng.uniform(0, 2 * np.pi, n))[::-1]   # clockwise
        r = rng.uniform(0.05, 2.0, n) if k % 3 else np.full(n, rng.uniform(0.05, 2.0))
        V = [(float(cx + ri * math.cos(ai)), float(cy + ri * math.sin(ai))) for ri, ai in zip(r, a)]
        wx, wy, half = cx + rng.uniform(-1.5, 1.5), cy + rng.uniform(-1.5, 1.5), rng.uniform(0.01, 2.0)
        lo_x, lo_y, hi_x, hi_y = wx - half, wy - half, wx + half, wy + half
        if k % 5 == 0:   # a vertex exactly on a side, or at a corner
            i = int(rng.integers(n))
            V[i] = (lo_x if k % 2 else V[i][0], hi_y if k % 10 == 0 else V[i][1])
        assert _clip_to_window(V, lo_x, lo_y, hi_x, hi_y) == _clip_to_window_sides(V, lo_x, lo_y, hi_x, hi_y)
    square = [(0.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, 0.0)]
    with pytest.raises(ValueError, match="r1"):
        _clip_to_window(square, 0.5, 0.0, 0.5, 1.0)


def test_region_polygon_is_shapely_polygons_of_its_vertices():
    """_polygon_of (shapely's compiled core called directly) builds the polygon
    shapely.polygons does: the same type, ring, vertices to the bit and area."""
    rng = np.random.default_rng(3)
    for n in (3, 4, 17, 40):
        R = [(float(x), float(y)) for x, y in rng.uniform(-2, 2, (n, 2))]
        ours, theirs = _polygon_of(R), shapely.polygons(np.array(R))
        assert type(ours) is type(theirs) is Polygon
        assert shapely.get_coordinates(ours).tobytes() == shapely.get_coordinates(theirs).tobytes()
        assert len(ours.interiors) == 0 and ours.area == theirs.area and ours.equals_exact(theirs, 0.0)


def test_step_sole_is_the_shrunk_sole_about_its_reference_point_at_the_yaw():
    """0.22 x 0.11 m about the centroid, 0.015 m inset: +-0.095 x +-0.040 m; at 90 deg the
    long side runs along y. Clockwise, as the region's fast path takes it."""
    assert np.allclose(sorted(step_sole(0.0, 0.015)), sorted([(-0.095, -0.04), (-0.095, 0.04), (0.095, 0.04),
                                                               (0.095, -0.04)]))
    assert np.allclose(sorted(step_sole(math.pi / 2, 0.015)), sorted([(0.04, -0.095), (-0.04, -0.095),
                                                                      (-0.04, 0.095), (0.04, 0.095)]))
    assert Polygon(step_sole(0.3)).exterior.is_ccw is False
    with pytest.raises(ValueError, match=r"^inset: 0.06 m leaves nothing of the sole$"):
        step_sole(0.0, 0.06)


def test_region_for_a_fixed_yaw_is_the_stone_grown_by_the_sole_hand_computed():
    """The ICP in the support polygon leaves C_P = A, a stone [0.5, 0.7] x [0, 0.2]; a step at
    yaw 0 with the sole's 0.015 inset reaches 0.095 along and 0.040 across: the region is
    [0.405, 0.795] x [-0.04, 0.24], the r_max disk's 0.123 all round cut to 0.040 across."""
    stone = box(0.5, 0.0, 0.7, 0.2)
    cp = capture_polygons(UNIT_SQUARE, np.array([0.5, 0.5]), [stone], 0.3, 3.0, 0.123, 5.0)
    C = capture_region(cp, np.array([0.5, 0.5]), sole=np.array(step_sole(0.0, 0.015)))
    assert C.symmetric_difference(box(0.405, -0.04, 0.795, 0.24)).area < 1e-12
    with pytest.raises(ValueError, match=r"^sole: give either offset or sole, not both$"):
        capture_region(cp, np.array([0.5, 0.5]), offset=0.1, sole=np.array(step_sole(0.0)))
    with pytest.raises(ValueError, match=r"^sole has zero area"):
        capture_region(cp, np.array([0.5, 0.5]), sole=np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0]]))


def test_calculator_with_the_sole_offset_follows_the_step_yaw_through_its_port():
    """foot_offset "sole" adds the step_target input: with a step planned the region is C_P
    grown by the sole at the step's yaw (shrunk by cop_inset); with none (x NaN) it is the
    r_max disk's, as foot_offset "r_max" gives; without foot_offset "sole" there is no such
    port."""
    params = CaptureRegionParams(z0=9.81, r_max=0.123, l_max=100.0, max_vertices=64, foot_offset="sole")
    calc = CaptureRegionCalculator(params, cop_inset=0.015)
    assert not CaptureRegionCalculator(CaptureRegionParams(z0=9.81)).HasInputPort("step_target")
    context = _calculator_context(calc, [1.5, 0.5, 9.81], [0.5, 0.0, 0.0], UNIT_SQUARE,
                                  [0.5, 0.5], math.log(2.0))
    stone = box(3, 0, 4, 1)
    calc.GetInputPort("allowable_cop_regions").FixValue(context, AbstractValue.Make([stone]))
    calc.GetInputPort("step_target").FixValue(context, [NAN, NAN, 0.0])
    disk_margin = 1.0 + 4 * 0.123 + 16 * 0.123 ** 2 * math.sin(2 * math.pi / 32)
    assert calc.GetOutputPort("capturability_margin").Eval(context)[0] == pytest.approx(disk_margin, abs=1e-6)
    calc.GetInputPort("step_target").FixValue(context, [3.4, 0.5, math.pi / 2])   # long side along y
    region = calc.GetOutputPort("capture_region").Eval(context)
    assert region.symmetric_difference(box(2.96, -0.095, 4.04, 1.095)).area < 1e-12
    assert calc.GetOutputPort("capturability_margin").Eval(context)[0] == pytest.approx(1.08 * 1.19)
    with pytest.raises(ValueError, match=r"^capture_region\.foot_offset: expected one of r_max, sole, got 'disc'$"):
        CaptureRegionCalculator(CaptureRegionParams(z0=0.9, foot_offset="disc"))
    with pytest.raises(ValueError, match=r"^cop_inset: "):
        CaptureRegionCalculator(CaptureRegionParams(z0=0.9), cop_inset=-0.01)
