"""Footstep geometry shared by the tasks' footstep calculators (Sec. 4.3)."""

import math

import numpy as np
import pytest
from shapely.geometry import Point, box

from m2v2.control.footsteps import keep_in_region, no_cross_over_region
from m2v2.model import Side


def test_step_is_kept_inside_the_capture_region_by_a_margin():
    region = box(0.2, -0.3, 0.5, -0.1)
    assert keep_in_region(np.array([0.3, -0.2]), region, 0.03) == pytest.approx([0.3, -0.2])
    moved = keep_in_region(np.array([0.3, 0.1]), region, 0.03)
    assert moved == pytest.approx([0.3, -0.13])
    assert region.buffer(-0.03 + 1e-9).covers(Point(moved))
    assert keep_in_region(np.array([1.0, 1.0]), box(0, 0, 0.1, 0.1).difference(box(0, 0, 0.1, 0.1)), 0.03) == \
        pytest.approx([1.0, 1.0])  # nothing capturable: leave it


def test_no_cross_over_region_is_on_the_swing_side():
    right_swing = no_cross_over_region(np.array([0.0, 0.1]), 0.0, Side.RIGHT, 0.15, 1.0)
    assert right_swing.covers(Point(0.2, -0.1)) and not right_swing.covers(Point(0.2, 0.0))
    left_swing = no_cross_over_region(np.array([0.0, -0.1]), math.pi / 2, Side.LEFT, 0.15, 1.0)
    assert left_swing.covers(Point(-0.2, -0.1)) and not left_swing.covers(Point(0.2, -0.1))


def test_allowable_regions_in_double_and_single_support():
    from m2v2.control.footsteps import allowable_cop_regions
    reference = np.array([[0.0, 0.1, 0.0], [0.0, -0.1, 0.0]])
    rotation = np.stack([np.eye(3), np.eye(3)])
    (ground,) = allowable_cop_regions(reference, rotation, None, 0.15, 1.0)
    assert ground.covers(Point(0.5, 0.5)) and ground.covers(Point(-0.5, -0.5))
    (right_swing,) = allowable_cop_regions(reference, rotation, Side.LEFT, 0.15, 1.0)
    assert right_swing.covers(Point(0.2, -0.1)) and not right_swing.covers(Point(0.2, 0.0))


def _keep_in_region_by_buffer(point, region, margin):
    """keep_in_region as it was, always through the inward buffer (the reference)."""
    from shapely.ops import nearest_points
    inner = region.buffer(-margin)
    target = inner if not inner.is_empty else region
    if target.covers(Point(point)):
        return np.asarray(point, dtype=float)
    return np.array(nearest_points(target, Point(point))[0].coords[0])


def test_keep_in_region_shortcut_gives_the_buffered_answer():
    """Capture-region-like shapes (a rounded, disk-cut polygon) and points all over and
    around them: the shortcut for points well inside returns what the buffer does, to the bit."""
    from shapely.geometry import Polygon
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(60):
        c = rng.normal(0.0, 0.3, 2)
        core = Polygon(c + rng.uniform(0.02, 0.25, (3, 2)) * [1, 1] + rng.normal(0, 0.01, (3, 2))).convex_hull
        if core.area <= 1e-6:
            continue
        region = core.buffer(0.123, quad_segs=8).intersection(Point(c).buffer(0.45, quad_segs=16))
        margin = rng.uniform(0.005, 0.05)
        x0, y0, x1, y1 = region.bounds
        for p in rng.uniform([x0 - 0.05, y0 - 0.05], [x1 + 0.05, y1 + 0.05], (40, 2)):
            assert np.array_equal(keep_in_region(p, region, margin), _keep_in_region_by_buffer(p, region, margin))
            checked += 1
    assert checked > 1000


def test_reference_offset_and_no_cross_over_region_equal_the_rotation_matrix_versions():
    """The z rotation built from cos and sin gives what RotationMatrix.MakeZRotation does,
    to the bit."""
    from pydrake.math import RotationMatrix
    from shapely.geometry import Polygon

    from m2v2.control.footsteps import reference_offset
    from m2v2.model import contact_reference_point_in_foot
    rng = np.random.default_rng(11)
    for yaw in [0.0, math.pi, -math.pi / 2, *rng.uniform(-7.0, 7.0, 300)]:
        R = RotationMatrix.MakeZRotation(yaw).matrix()
        assert np.array_equal(reference_offset(yaw), (R @ contact_reference_point_in_foot())[:2])
        ref = rng.normal(0.0, 1.0, 2)
        corners = np.array([[-1.0, 0.12], [1.0, 0.12], [1.0, 1.0], [-1.0, 1.0]])
        expected = Polygon(ref + corners @ R[:2, :2].T)
        assert list(no_cross_over_region(ref, yaw, Side.LEFT, 0.12, 1.0).exterior.coords) == \
            list(expected.exterior.coords)


def test_reference_offset_and_no_cross_over_region_equal_their_plain_forms_to_the_bit():
    # reference_offset is kept by yaw (a swing asks for the same yaw every tick) and
    # no_cross_over_region builds its polygon with shapely.polygons: the same numbers as
    # the matrix product and Polygon() each time, and a fresh array per call.
    import math

    import shapely
    from shapely.geometry import Polygon

    from m2v2.control.footsteps import _REFERENCE, _z_rotation, no_cross_over_region, reference_offset
    from m2v2.model import Side

    rng = np.random.default_rng(4)
    yaws = list(rng.uniform(-7.0, 7.0, 200)) + [0.0, -0.0, math.pi, 1e-300]
    for yaw in yaws + yaws[::-1]:
        for y in (yaw, np.float64(yaw)):
            a = reference_offset(y)
            assert a.tobytes() == (_z_rotation(y) @ _REFERENCE)[:2].tobytes()
            assert a is not reference_offset(y)
        side = Side(int(rng.integers(2)))
        ref, w, size = rng.normal(size=2), float(rng.uniform(0.0, 0.3)), float(rng.uniform(0.5, 3.0))
        R = _z_rotation(yaw)[:2, :2]
        lo, hi = (w, size) if side.sign > 0 else (-size, -w)
        plain = Polygon(ref + np.array([[-size, lo], [size, lo], [size, hi], [-size, hi]]) @ R.T)
        ours = no_cross_over_region(ref, yaw, side, w, size)
        assert shapely.get_coordinates(ours).tobytes() == shapely.get_coordinates(plain).tobytes()


def test_no_cross_over_region_kept_corners_equal_the_plain_polygon_to_the_bit():
    # The turned corners are kept by yaw, width and size (with their signs in the key, which
    # -0.0 and 0.0 share as a dict key): every kept answer is the plain polygon's, including
    # after the other signed zero was asked first. (Here the two zeros give the same bits, so
    # the test does not show that the signs are needed, only that keeping is safe.)
    import shapely
    from shapely.geometry import Polygon

    from m2v2.control.footsteps import _z_rotation
    ref = np.array([0.3, -0.2])
    for yaw in (0.0, -0.0, 0.4):
        for w in (0.0, -0.0, 0.1):
            for side in Side:
                R = _z_rotation(yaw)[:2, :2]
                lo, hi = (w, 1.0) if side.sign > 0 else (-1.0, -w)
                plain = Polygon(ref + np.array([[-1.0, lo], [1.0, lo], [1.0, hi], [-1.0, hi]]) @ R.T)
                ours = no_cross_over_region(ref, yaw, side, w, 1.0)
                assert shapely.get_coordinates(ours).tobytes() == shapely.get_coordinates(plain).tobytes()


def test_on_own_side_is_the_intersection_to_the_bit():
    import shapely
    from shapely.geometry import Polygon

    from m2v2.control.footsteps import on_own_side
    rng = np.random.default_rng(5)
    for _ in range(200):
        c = rng.normal(0.0, 0.2, 2)
        region = Polygon(c + rng.normal(0.0, 0.2, (8, 2))).convex_hull
        ref, yaw, side = rng.normal(0.0, 0.2, 2), float(rng.uniform(-3.0, 3.0)), Side(int(rng.integers(2)))
        plain = region.intersection(no_cross_over_region(ref, yaw, side, 0.15, 2.0))
        assert shapely.to_wkb(on_own_side(region, ref, yaw, side, 0.15)) == shapely.to_wkb(plain)


def test_kept_on_own_side_means_the_cut_keeps_the_point():
    """Where kept_on_own_side says so, the region cut to the swing side is not empty and
    keeps the point to the bit (what the footstep calculators then skip the cut for)."""
    from shapely.geometry import Polygon

    from m2v2.control.footsteps import kept_on_own_side, on_own_side
    rng = np.random.default_rng(9)
    kept = 0
    for _ in range(150):
        ref, yaw, side = rng.normal(0.0, 0.1, 2), float(rng.uniform(-3.2, 3.2)), Side(int(rng.integers(2)))
        c, s = math.cos(yaw), math.sin(yaw)
        centre = ref + side.sign * 0.2 * np.array([-s, c]) + rng.normal(0.0, 0.1, 2)
        core = Polygon(centre + rng.normal(0.0, 0.08, (5, 2))).convex_hull
        if core.area <= 1e-6:
            continue
        region = core.buffer(0.12, quad_segs=8).intersection(Point(ref).buffer(0.5, quad_segs=16))
        margin = float(rng.uniform(0.01, 0.04))
        x0, y0, x1, y1 = region.bounds
        for p in rng.uniform([x0, y0], [x1, y1], (30, 2)):
            if kept_on_own_side(p, region, ref, yaw, side, 0.15, margin):
                cut = on_own_side(region, ref, yaw, side, 0.15)
                assert not cut.is_empty
                assert keep_in_region(p, cut, margin).tobytes() == p.tobytes()
                assert _keep_in_region_by_buffer(p, cut, margin).tobytes() == p.tobytes()
                kept += 1
    assert kept > 300
    assert not kept_on_own_side(np.zeros(2), Polygon(), np.zeros(2), 0.0, Side.LEFT, 0.15, 0.03)
    assert not kept_on_own_side(np.array([0.0, 0.3]), box(-1, -1, 1, 1), np.zeros(2), 0.0, Side.LEFT, 0.15, 0.0)
