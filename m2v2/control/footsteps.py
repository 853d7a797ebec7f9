"""Footstep geometry shared by every task's footstep calculator (Sec. 4.3): keeping a step in
the capture region, the ankle-to-reference offset, the no-cross-over allowable region and the
capture region cut to the swing leg's own side."""

import math

import numpy as np
import shapely
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.ops import nearest_points

from m2v2.capturability.geometry import unbounded_ground
from m2v2.model import Side, contact_reference_point_in_foot

#: A point this many margins from the region's boundary is inside the region shrunk by
#: the margin, however GEOS approximates that shrinking (keep_in_region's shortcut).
_DEEP_INSIDE = 1.1


def _point(point) -> Point:
    """Point(point) for a 2-vector, through shapely.points (Point()'s own last step, without
    its argument dispatch: ~2.5 instead of ~6 us)."""
    return shapely.points(np.asarray(point, dtype=float))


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
        # draws corners with chords (quad_segs 8: 0.5 %), so the answer is the same.
        p = _point(point)
        if region.covers(p) and region.exterior.distance(p) >= _DEEP_INSIDE * margin:
            return np.asarray(point, dtype=float)
    inner = region.buffer(-margin) if margin > 0 else region
    target = inner if not inner.is_empty else region
    p = _point(point)
    if target.covers(p):
        return np.asarray(point, dtype=float)
    return np.array(nearest_points(target, p)[0].coords[0])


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


def no_cross_over_region(stance_reference: np.ndarray, yaw: float, swing_side: Side,
                         min_width: float, size: float) -> Polygon:
    """Allowable CoP region that keeps the swing foot on its own side (Sec. 4.2: A avoids
    cross-over steps): the square of half-size `size` about the stance foot's reference point,
    cut to at least `min_width` [m] to the swing side (-y of the stance foot for a right swing
    leg, +y for a left one) in the stance foot's heading `yaw`."""
    R = _z_rotation(yaw)[:2, :2]
    sign = Side(swing_side).sign
    lo, hi = (min_width, size) if sign > 0 else (-size, -min_width)
    corners = np.array([[-size, lo], [size, lo], [size, hi], [-size, hi]])
    # shapely.polygons: Polygon() of an array without its per-call type dispatch (the same ring).
    return shapely.polygons(stance_reference + corners @ R.T)


def on_own_side(region: BaseGeometry, stance_reference: np.ndarray, yaw: float, swing_side: Side,
                min_width: float) -> BaseGeometry:
    """The capture region (of the step's contact reference point, shapely geometry) cut to
    the swing leg's own side: at least `min_width` [m] from the stance foot's reference point
    (2,) [m] to the `swing_side`, in the stance heading `yaw` [rad]. The no-cross-over
    allowable region A bounds the step's CoP, and Algorithm 1's region is A's part offset by
    r_max, which reaches r_max (0.12 m) back toward the stance foot: a step kept only in the
    region can come down 4 cm beside the stance foot's reference point, on its sole
    (walk_push.yaml with the estimator: the right foot landed on the left one and the robot
    fell; BUILD_NOTES.md, "The step on its own side; the yaw moment about the CoP")."""
    if region.is_empty:
        return region
    return region.intersection(no_cross_over_region(stance_reference, yaw, swing_side, min_width, 2.0))


def allowable_cop_regions(reference: np.ndarray, rotation: np.ndarray, stance: Side | None, width: float,
                          size: float) -> list[Polygon]:
    """The allowable CoP regions A of Sec. 4.2 for the state machines: in double support
    (`stance` None) the ground around the feet's mean reference point; on one foot, the
    no-cross-over region `width` [m] to the swing side of the stance foot, in its heading.
    reference (2, 3) [m] and rotation (2, 3, 3) are FeetState's."""
    if stance is None:
        return unbounded_ground(reference[:, :2].mean(axis=0), size)
    R = rotation[stance]
    yaw = math.atan2(R[1, 0], R[0, 0])
    return [no_cross_over_region(reference[stance, :2], yaw, stance.other, width, size)]
