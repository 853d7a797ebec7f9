"""Where the feet are, as the controller believes: sole polygons, contact reference points,
heights and velocities from the estimated state (Sec. 4: the controller's view)."""

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import shapely
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import LeafSystem, ValueProducer
from shapely.geometry import Polygon

from m2v2.capturability.capture_region import foot_support_polygon
from m2v2.control.planar import Point2, ccw, geos_centroid
from m2v2.model import (
    DEFAULT_MODEL_URL,
    FOOT_BODIES,
    SOLE_DEPTH,
    Side,
    add_m2v2,
    contact_reference_point_in_foot,
    sole_polygon_in_foot,
)


def controller_plant(model: str = DEFAULT_MODEL_URL) -> MultibodyPlant:
    """A finalized continuous MultibodyPlant of M2V2 for the controller's own kinematics and
    dynamics (never the simulated plant)."""
    plant = MultibodyPlant(0.0)
    add_m2v2(plant, model)
    plant.Finalize()
    return plant


@dataclass
class FeetState:
    """The two feet (indexed by Side: 0 left, 1 right), world frame, from one estimated state.

    polygons: sole polygons projected on the ground plane [m] (a list, or feet_state's
    LazyPolygons); reference: contact reference
    points (2, 3) [m]; reference_velocity (2, 3) [m/s]; rotation (2, 3, 3): world-from-foot;
    corners: the same sole polygons as (2, 4, 2) vertex arrays, counter-clockwise (for the
    closed forms of m2v2.control.planar; None if only `polygons` were given).
    corner_tuples (not a constructor argument): the same corners as two lists of (x, y)
    tuples, set by feet_state, which makes them anyway; None (a FeetState built otherwise,
    or by dataclasses.replace, which does not carry it over to new corners): made from
    `corners` at each call.
    """

    polygons: Sequence[Polygon]
    reference: np.ndarray
    reference_velocity: np.ndarray
    rotation: np.ndarray
    corners: np.ndarray | None = None
    corner_tuples: list[list[tuple[float, float]]] | None = field(default=None, init=False, repr=False,
                                                                 compare=False)

    def vertices(self, side: int) -> list[tuple[float, float]]:
        """Foot `side`'s sole as planar.py's counter-clockwise (x, y) tuple list."""
        if self.corner_tuples is not None:
            return list(self.corner_tuples[side])   # a new list, as before: callers may extend it
        if self.corners is None:
            return ccw(self.polygons[side])
        return [tuple(c) for c in self.corners[side].tolist()]

    def centroid(self, side: int) -> Point2:
        """The centroid of foot `side`'s sole polygon, equal to the bit to
        `polygons[side].centroid` (computed from the corners when the polygon's ring is
        those corners in that order: an upright foot's)."""
        if self.corners is None or self.rotation[side][2, 2] < 0:
            return self.polygons[side].centroid.coords[0]
        return geos_centroid(self.vertices(side))


class LazyPolygons(Sequence):
    """The two sole polygons, built (one shapely call for both) only when first read: most
    ticks the controller asks its questions of the corners' vertex tuples instead."""

    __slots__ = ("_polygons", "_soles")

    def __init__(self, soles: np.ndarray):
        self._soles, self._polygons = soles, None

    def _built(self) -> list[Polygon]:
        if self._polygons is None:
            # shapely.polygons(self._soles) without its Python wrappers: the same two GEOS
            # calls (rings from the coordinates, NaN allowed as by default; polygons without
            # holes), half the cost.
            self._polygons = list(shapely.lib.polygons(shapely.lib.linearrings(self._soles, _NAN_ALLOWED),
                                                       _NO_HOLES))
        return self._polygons

    def __getitem__(self, index):
        return self._built()[index]

    def __len__(self) -> int:
        return len(self._soles)

    def __iter__(self):
        return iter(self._built())

    def __repr__(self) -> str:
        return repr(self._built())


_SIDES = tuple(Side)   # (iterating the enum class itself costs ~1 us a time)
_NAN_ALLOWED = np.intc(0)                  # shapely.HandleNaN.allow, linearrings' default
_NO_HOLES = np.empty((2, 0), dtype=object)   # what shapely.polygons passes for two shells
_SOLE_CORNERS = np.column_stack([sole_polygon_in_foot(), -SOLE_DEPTH * np.ones(4)])
_REFERENCE = contact_reference_point_in_foot()


class FeetBodies:
    """The foot bodies of `plant`, looked up once (never per tick)."""

    def __init__(self, plant: MultibodyPlant):
        self.plant = plant
        self.bodies = [plant.GetBodyByName(FOOT_BODIES[side]) for side in Side]


def feet_state(plant: MultibodyPlant, context, bodies: FeetBodies | None = None) -> FeetState:
    """Evaluates FeetState at `context`'s positions and velocities.

    Poses and spatial velocities come from the plant's cached kinematics (one pass for both
    feet); the reference point's velocity is v_F + w_F x (R p_ref), which equals the
    translational Jacobian times v to rounding.
    """
    bodies = bodies or FeetBodies(plant)
    soles, corners, refs, vels, rots = [], [], [], [], []
    for body in bodies.bodies:
        X = plant.EvalBodyPoseInWorld(context, body)
        V = plant.EvalBodySpatialVelocityInWorld(context, body)
        # The pose as one 4 x 4 array (one pybind call instead of three): R is a view of it,
        # the same numbers, and BLAS reads it with its leading dimension (the same products).
        M = X.GetAsMatrix4()
        R = M[:3, :3]
        px, py, pz = M[:3, 3].tolist()
        # The products stay numpy's (BLAS's summation order); the sums are elementwise, so on
        # Python floats they are the same bits as on the arrays, at a fraction of the cost.
        sole = [(cx + px, cy + py) for cx, cy, _ in (_SOLE_CORNERS @ R.T).tolist()]
        soles.append(sole)
        # An upside-down foot projects clockwise: keep CCW.
        corners.append(sole[::-1] if R[2, 2] < 0 else sole)
        rx, ry, rz = (R @ _REFERENCE).tolist()
        refs.append([px + rx, py + ry, pz + rz])
        wx, wy, wz, vx, vy, vz = V.get_coeffs().tolist()   # [w; v]: one call for both halves
        vels.append([vx + wy * rz - wz * ry, vy + wz * rx - wx * rz, vz + wx * ry - wy * rx])
        rots.append(R)
    sole_array = np.array(soles)
    # Upright feet (the usual case) have their corners in the soles' order, the same lists:
    # the corner array is then a copy of the soles' (the same numbers, a fraction of the cost
    # of converting the nested lists again).
    corner_array = (sole_array.copy() if corners[0] is soles[0] and corners[1] is soles[1]
                    else np.array(corners))
    feet = FeetState(LazyPolygons(sole_array), np.array(refs), np.array(vels), np.array(rots), corner_array)
    feet.corner_tuples = corners
    return feet


def support_polygon(feet_polygons: list[Polygon], legs_in_stance, allowable: list[Polygon] | None = None) -> Polygon:
    """The support polygon S (Sec. 4.2): the one stance foot's sole, or the convex hull of both
    soles; with `allowable` regions (stepping stones), each sole cut to them first
    (capture_region.foot_support_polygon, the note of Sec. 4.2)."""
    soles = [feet_polygons[i] if allowable is None else foot_support_polygon(feet_polygons[i], allowable)
             for i in range(2) if legs_in_stance[i]]
    if len(soles) == 1:
        return soles[0]
    return soles[0].union(soles[1]).convex_hull


class SupportGeometry(LeafSystem):
    """Feet as the controller sees them.

    Input `estimated_state` ([q; v] of the plant layout). Outputs: `feet` (abstract FeetState),
    `foot_reference_points` (6: left xyz, right xyz [m]) and `foot_reference_velocities`
    (6, m/s) for logging and touchdown detection.
    """

    def __init__(self, plant: MultibodyPlant):
        super().__init__()
        self._plant = plant
        self._bodies = FeetBodies(plant)
        self._context = plant.CreateDefaultContext()   # scratch: set from the input each tick
        self._state = self.DeclareVectorInputPort("estimated_state", plant.num_multibody_states())
        self._cache = self.DeclareCacheEntry(
            "feet", ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._calc),
            {self.all_input_ports_ticket()})
        only = {self._cache.ticket()}   # not every source (Drake's default): fewer invalidations
        self.DeclareAbstractOutputPort("feet", lambda: AbstractValue.Make(None),
                                       lambda c, o: o.set_value(self._cache.Eval(c)), only)
        self.DeclareVectorOutputPort("foot_reference_points", 6, lambda c, o: o.SetFromVector(
            self._cache.Eval(c).reference.reshape(6)), only)
        self.DeclareVectorOutputPort("foot_reference_velocities", 6, lambda c, o: o.SetFromVector(
            self._cache.Eval(c).reference_velocity.reshape(6)), only)

    def _calc(self, context, value):
        self._plant.SetPositionsAndVelocities(self._context, self._state.Eval(context))
        value.set_value(feet_state(self._plant, self._context, self._bodies))
