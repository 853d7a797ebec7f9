"""Footstep geometry shared by every task's footstep calculator (Sec. 4.3): keeping a step in
the capture region, the ankle-to-reference offset, the no-cross-over allowable region and the
capture region cut to the swing leg's own side."""

import math

import numpy as np
import shapely
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry

from m2v2.capturability.geometry import MAX_LENGTH, MIN_LENGTH, unbounded_ground
from m2v2.model import Side, contact_reference_point_in_foot

#: A point this many margins from the region's boundary is inside the region shrunk by
#: the margin, however GEOS approximates that shrinking (keep_in_region's shortcut).
_DEEP_INSIDE = 1.1


#: shapely's defaults, as its Python wrappers pass them to GEOS: HandleNaN.allow for rings and
#: points; a polygon without holes; a buffer's 16 segments a quarter circle, round caps and
#: joins, mitre limit 5, both sides.
_NAN_ALLOWED = np.intc(0)
_NO_HOLES = np.empty((0,), dtype=object)
_QUAD_SEGS, _ROUND, _MITRE, _BOTH_SIDES = np.intc(16), np.intc(1), 5.0, np.bool_(False)


def _point(point) -> Point:
    """Point(point) for a 2-vector: what Point() and shapely.points end in (lib.points with NaN
    allowed), without their argument dispatch (~1 instead of ~6 us)."""
    return shapely.lib.points(np.asarray(point, dtype=float), _NAN_ALLOWED)


def _inward(region: BaseGeometry, margin: float) -> BaseGeometry:
    """region.buffer(-margin) with its defaults: the same GEOS buffer call without the
    method's and shapely.buffer's argument checks (~10 us of ~40)."""
    return shapely.lib.buffer(region, -margin, _QUAD_SEGS, _ROUND, _ROUND, _MITRE, _BOTH_SIDES)


def keep_in_region(point: np.ndarray, region: BaseGeometry, margin: float) -> np.ndarray:
    """Sec. 4.3: `point` itself if it lies at least `margin` [m] inside `region`, else the
    nearest point that does (or, if the region is thinner than 2 margins, the nearest point
    of the region). An empty region (nothing capturable) leaves the point as it is."""
    if region.is_empty:
        return np.asarray(point, dtype=float)
    if margin > 0 and isinstance(region, Polygon) and not region.interiors:
        # Most ticks of a walking step the point is well inside: then it is its own answer,
        # and the (~60 us) inward buffer is not needed. "Well inside" leaves a tenth of the
        # margin for GEOS's buffer, which simplifies its input by ~1 % of the distance and
        # draws corners with chords (16 a quarter circle: 0.1 %), so the answer is the same.
        p = _point(point)
        if region.covers(p) and region.exterior.distance(p) >= _DEEP_INSIDE * margin:
            return np.asarray(point, dtype=float)
    else:
        p = _point(point)
    inner = _inward(region, margin) if margin > 0 else region
    target = inner if not inner.is_empty else region
    if target.covers(p):
        return np.asarray(point, dtype=float)
    # nearest_points(target, p)[0]'s coordinates: the first end of GEOS's shortest line, read
    # as an array instead of through a Point and its coordinate sequence.
    return shapely.get_coordinates(shapely.lib.shortest_line(target, p))[0]


_REFERENCE = contact_reference_point_in_foot()


def _z_rotation(yaw: float) -> np.ndarray:
    """RotationMatrix.MakeZRotation(yaw).matrix(), the same numbers (cos and sin of yaw),
    without building the pydrake object (~3 us; the footstep calculators ask every tick)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


#: reference_offset's results by yaw (and the sign of a zero yaw): a step's yaw stays the same
#: for the whole swing, and the footstep calculators ask for its offset several times a tick.
_OFFSETS: dict[tuple[float, float], np.ndarray] = {}


def reference_offset(yaw: float) -> np.ndarray:
    """World x-y offset from the ankle to the contact reference point of a level foot at yaw."""
    yaw = float(yaw)
    key = (yaw, math.copysign(1.0, yaw))
    offset = _OFFSETS.get(key)
    if offset is None:
        if len(_OFFSETS) >= 64:
            _OFFSETS.clear()
        offset = _OFFSETS[key] = (_z_rotation(yaw) @ _REFERENCE)[:2]
    return offset.copy()


#: no_cross_over_region's corners turned to the heading (before the stance reference point is
#: added), by yaw (and the sign of a zero yaw), side, width and size: the stance yaw is the same
#: all swing, and the state machines and footstep calculators ask every tick.
_ROTATED_CORNERS: dict[tuple, np.ndarray] = {}


def no_cross_over_region(stance_reference: np.ndarray, yaw: float, swing_side: Side,
                         min_width: float, size: float) -> Polygon:
    """Allowable CoP region that keeps the swing foot on its own side (Sec. 4.2: A avoids
    cross-over steps): the square of half-size `size` about the stance foot's reference point,
    cut to at least `min_width` [m] to the swing side (-y of the stance foot for a right swing
    leg, +y for a left one) in the stance foot's heading `yaw`."""
    # (0.0 and -0.0 are one key, and turn or offset the corners to different bits: their signs too)
    key = (float(yaw), math.copysign(1.0, yaw), int(swing_side), float(min_width), math.copysign(1.0, min_width),
           float(size), math.copysign(1.0, size))
    rotated = _ROTATED_CORNERS.get(key)
    if rotated is None:
        if len(_ROTATED_CORNERS) >= 64:
            _ROTATED_CORNERS.clear()
        R = _z_rotation(yaw)[:2, :2]
        sign = Side(swing_side).sign
        lo, hi = (min_width, size) if sign > 0 else (-size, -min_width)
        corners = np.array([[-size, lo], [size, lo], [size, hi], [-size, hi]])
        rotated = _ROTATED_CORNERS[key] = corners @ R.T
    # shapely.polygons(ring) without its Python wrappers: the same two GEOS calls (the ring
    # from the coordinates, NaN allowed as by default; a polygon without holes).
    return shapely.lib.polygons(shapely.lib.linearrings(stance_reference + rotated, _NAN_ALLOWED), _NO_HOLES)


def on_own_side(region: BaseGeometry, stance_reference: np.ndarray, yaw: float, swing_side: Side,
                min_width: float) -> BaseGeometry:
    """The capture region (of the step's contact reference point, shapely geometry) cut to
    the swing leg's own side: at least `min_width` [m] from the stance foot's reference point
    (2,) [m] to the `swing_side`, in the stance heading `yaw` [rad]. The no-cross-over
    allowable region A bounds the step's CoP, and Algorithm 1's region is A's part offset by
    r_max, which reaches r_max (0.12 m) back toward the stance foot (grown by the sole at the
    step's yaw instead, the sole's shrunk half width, 0.04 m): a step kept only in the region
    can come down 4 cm beside the stance foot's reference point, on its sole (walk_push.yaml
    with the estimator: the right foot landed on the left one and the robot fell;
    BUILD_NOTES.md, "The step on its own side; the yaw moment about the CoP")."""
    if region.is_empty:
        return region
    # region.intersection(A): the same GEOS overlay without the method's and shapely.intersection's
    # Python layers.
    return shapely.lib.intersection(region, no_cross_over_region(stance_reference, yaw, swing_side, min_width,
                                                                   _OWN_SIDE_SIZE))


#: on_own_side's cut reaches this far [m] from the stance reference point along the heading and
#: to the swing side (no_cross_over_region's size).
_OWN_SIDE_SIZE = 2.0
#: kept_on_own_side's allowance [m] for the rounding of its depths and of GEOS's cut.
_DEPTH_SLACK = 1e-9


def kept_on_own_side(point: np.ndarray, region: BaseGeometry, stance_reference: np.ndarray, yaw: float,
                     swing_side: Side, min_width: float, margin: float) -> bool:
    """True when `point` (2,) [m] lies at least 1.1 `margin`s (keep_in_region's shortcut
    depth) inside both `region` (a Polygon without holes) and the no-cross-over region of
    on_own_side(region, stance_reference, yaw, swing_side, min_width): then the cut is not
    empty and keep_in_region(point, cut, margin) is `point` itself (the cut's boundary is
    parts of the two boundaries, so the point is as deep in it), known without GEOS's
    intersection. False says nothing (margin 0, another shape, or not that deep)."""
    if not margin > 0 or not isinstance(region, Polygon) or region.is_empty or region.interiors:
        return False
    depth = _DEEP_INSIDE * margin + _DEPTH_SLACK
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = float(point[0]) - float(stance_reference[0]), float(point[1]) - float(stance_reference[1])
    ahead, lateral = c * dx + s * dy, Side(swing_side).sign * (-s * dx + c * dy)
    if not (lateral - min_width >= depth and _OWN_SIDE_SIZE - lateral >= depth
            and _OWN_SIDE_SIZE - abs(ahead) >= depth):
        return False
    p = _point(point)
    return bool(region.covers(p) and region.exterior.distance(p) >= depth)


def allowable_cop_regions(reference: np.ndarray, rotation: np.ndarray, stance: Side | None, width: float,
                          size: float) -> list[Polygon]:
    """The allowable CoP regions A of Sec. 4.2 for the state machines: in double support
    (`stance` None) the ground around the feet's mean reference point; on one foot, the
    no-cross-over region `width` [m] to the swing side of the stance foot, in its heading.
    reference (2, 3) [m] and rotation (2, 3, 3) are FeetState's."""
    if stance is None:
        # The state machines ask every tick: the mean of the two reference points as
        # (a + b) / 2 on floats (numpy's mean of two: one add, one divide) and unbounded_ground's
        # box, whose checks and snapping to 0 below MIN_LENGTH are left to it whenever they
        # could apply: the same polygon to the bit.
        (x0, y0, _), (x1, y1, _) = reference.tolist()
        cx, cy = (x0 + x1) / 2.0, (y0 + y1) / 2.0
        if (type(size) is float and 0.0 < size <= MAX_LENGTH and MIN_LENGTH <= abs(cx) <= MAX_LENGTH
                and MIN_LENGTH <= abs(cy) <= MAX_LENGTH):
            return [shapely.box(cx - size, cy - size, cx + size, cy + size)]
        return unbounded_ground(reference[:, :2].mean(axis=0), size)
    R = rotation[stance]
    yaw = math.atan2(R[1, 0], R[0, 0])
    return [no_cross_over_region(reference[stance, :2], yaw, stance.other, width, size)]
