"""The 1-step capture region (Sec. 4.2, Algorithm 1, Figs. 5-6) and its LeafSystem.

Numerics first, as plain functions on numpy points and shapely polygons; the
CaptureRegionCalculator at the bottom only reads ports, calls them and writes ports.
"""

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry
from shapely.ops import unary_union

from m2v2.model import sole_r_max
from m2v2.capturability.geometry import (as_polygon, as_polygons, clip_list_right_of, clockwise_tuples, disk,
                           half_plane_right_of, is_convex_tuples, polygons_of, unbounded_ground)

GRAVITY = 9.81


def omega0_of(z0: float, g: float = GRAVITY) -> float:
    """omega0 = sqrt(g / z0) [1/s] of the 3D-LIPM at CoM height z0 [m]."""
    if not (z0 > 0 and math.isfinite(z0)):
        raise ValueError(f"CoM height z0 must be positive, got {z0}")
    return math.sqrt(g / z0)


def instantaneous_capture_point(com: np.ndarray, com_velocity: np.ndarray, omega0: float) -> np.ndarray:
    """Algorithm 1, line 1 (Part 1, Eq. 8): r_ic = P r + r_dot_xy / omega0, in the ground plane.

    com [m] and com_velocity [m/s] are world-frame 3-vectors (or 2-vectors); returns (2,) [m].
    """
    return np.asarray(com, dtype=float)[:2] + np.asarray(com_velocity, dtype=float)[:2] / omega0


_EPS = 1e-12

# The hot path (every control tick) works on lists of (x, y) float tuples: a foot has four
# vertices and a stone a handful, where numpy's per-call overhead costs more than the maths.
Point2 = tuple[float, float]


def _facing_run(V: list[Point2], p: Point2) -> list[Point2]:
    """The visible vertices of clockwise convex V from p, rightmost first; [] if p is in V."""
    # A hair-length edge could read as 'not facing' inside the facing run and split it.
    V = _drop_near_duplicates(V)
    n = len(V)
    px, py = p
    tol = _EPS * max(1.0, max(max(abs(x), abs(y)) for x, y in V)) ** 2
    # Clockwise polygon: the outside of edge i is on its left; p sees the edge if p is there.
    facing = [(V[(i + 1) % n][0] - V[i][0]) * (py - V[i][1])
              - (V[(i + 1) % n][1] - V[i][1]) * (px - V[i][0]) > tol for i in range(n)]
    if not any(facing):
        return []
    # The facing edges form one cyclic run; it starts where facing switches on.
    start = next(i for i in range(n) if facing[i] and not facing[i - 1])
    return [V[(start + k) % n] for k in range(sum(facing) + 1)]


def visible_vertices(S: Polygon, p: np.ndarray) -> np.ndarray:
    """The vertices of convex polygon S seen from outside point p (Sec. 4.2, visibleVertices).

    A vertex is visible if the segment from p to it does not cross S's interior; for a convex
    polygon these are the end points of the edges that face p. Returns them (k >= 2, 2) in
    clockwise order, the rightmost as seen from p (looking at S) first, the leftmost last.
    Raises ValueError if p is inside or on S.
    """
    Q = _facing_run(clockwise_tuples(S), (float(p[0]), float(p[1])))
    if not Q:
        raise ValueError("p is inside (or on) the support polygon: no vertex is 'visible'")
    return np.array(Q)


def _bound_polygon(poly: Polygon, lines: list[tuple[Point2, Point2]]) -> list[Polygon]:
    """poly cut to the right of every directed line in turn (bound applied repeatedly)."""
    W = clockwise_tuples(poly)
    if poly.interiors or not is_convex_tuples(W):
        pieces = [poly]
        for r0, r1 in lines:
            h = half_plane_right_of(np.array(r0), np.array(r1), _reach(pieces, r0, r1))
            pieces = [q for piece in pieces for q in polygons_of(piece.intersection(h))]
        return [q for q in pieces if q.area > 0]
    for r0, r1 in lines:
        W = clip_list_right_of(W, r0, r1)
        if len(W) < 3:
            return []
    W = _drop_near_duplicates(W)
    if len(W) < 3:
        return []
    out = Polygon(W)
    return [out] if out.area > 0 else []


def _drop_near_duplicates(W: list[Point2], tol: float = 1e-9) -> list[Point2]:
    # A cut through a vertex leaves a twin a hair away; the offset would round it as a
    # second corner, so the same region would get a different polygonal outline.
    out = [W[0]]
    for x, y in W[1:]:
        if abs(x - out[-1][0]) > tol or abs(y - out[-1][1]) > tol:
            out.append((x, y))
    if len(out) > 1 and abs(out[0][0] - out[-1][0]) <= tol and abs(out[0][1] - out[-1][1]) <= tol:
        out.pop()
    return out


def bound(P: list[Polygon], r0: np.ndarray, r1: np.ndarray) -> list[Polygon]:
    """Sec. 4.2, bound(P, r0, r1): each polygon of P cut to the half-plane right of the
    directed line r0 -> r1 (r0, r1: (2,) [m]). Convex polygons are clipped exactly in plain
    floats, others through shapely. Empty pieces are dropped."""
    line = [((float(r0[0]), float(r0[1])), (float(r1[0]), float(r1[1])))]
    return [q for poly in P for q in _bound_polygon(poly, line)]


def _reach(P: list[Polygon], r0: Point2, r1: Point2) -> float:
    """A distance from r0 beyond which nothing of P or the line's points lies."""
    x0, y0 = r0
    far = max(abs(r1[0] - x0), abs(r1[1] - y0))
    for poly in P:
        a, b, c, d = poly.bounds
        far = max(far, abs(a - x0), abs(c - x0), abs(b - y0), abs(d - y0))
    return 2.0 * far + 1.0


@dataclass
class CapturePolygons:
    """Algorithm 1's output (C_P, r_max, l_max) plus what Fig. 5 draws.

    C_P: polygons of A where the ICP can be when the step can be taken; visible: the visible
    vertices q_i (empty if the ICP is in S); predicted: the ICPs p_i at t_s,min for a CoP at q_i.
    """

    C_P: list[Polygon]
    r_max: float
    l_max: float
    icp: np.ndarray
    visible: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    predicted: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))


def capture_polygons(S: Polygon, icp: np.ndarray, A: list[Polygon], time_to_step: float,
                     omega0: float, r_max: float, l_max: float,
                     keep_within: tuple[np.ndarray, float] | None = None) -> CapturePolygons:
    """Algorithm 1 (Sec. 4.2) from line 2 on, given the ICP of line 1.

    S: convex support polygon; icp (2,) [m]; A: allowable CoP regions; time_to_step [s]:
    t_s,min - t, clamped at 0 once a step can already be taken (the erratum: the exponent is
    omega0 (t_s,min - t)); omega0 [1/s]; r_max, l_max [m] are passed through.
    keep_within (center, radius): drop the parts of A farther than radius from center first
    (they cannot matter to a region bounded by that disk; it keeps the polygons small).
    """
    icp = np.asarray(icp, dtype=float)
    A = list(A)
    if keep_within is not None:
        A = _near(A, *keep_within)
    if not A:
        return CapturePolygons([], r_max, l_max, icp)
    px, py = float(icp[0]), float(icp[1])
    Q = _facing_run(clockwise_tuples(S), (px, py))
    if not Q:  # line 3: the ICP is in S (or on its boundary)
        return CapturePolygons(A, r_max, l_max, icp)
    # e^50 already puts the p_i beyond any region of interest; capping avoids overflow.
    growth = math.exp(min(50.0, omega0 * max(0.0, time_to_step)))
    Pts = [((px - qx) * growth + qx, (py - qy) * growth + qy) for qx, qy in Q]
    # Lines 8 and 9 pass through q_0 (q_n) and r_ic; giving them by direction keeps them
    # defined when the step is due now and p_0 = p_n = r_ic.
    lines = [((2 * px - Q[0][0], 2 * py - Q[0][1]), (px, py)),
             ((px, py), (2 * px - Q[-1][0], 2 * py - Q[-1][1]))]
    lines += [(Pts[i - 1], Pts[i]) for i in range(1, len(Q))
              if math.hypot(Pts[i][0] - Pts[i - 1][0], Pts[i][1] - Pts[i - 1][1]) > _EPS]
    C = [q for a in A for q in _bound_polygon(a, lines)]
    return CapturePolygons(C, r_max, l_max, icp, np.array(Q), np.array(Pts))


def _near(A: list[Polygon], center: np.ndarray, radius: float) -> list[Polygon]:
    cx, cy = center
    window = Polygon([(cx - radius, cy - radius), (cx + radius, cy - radius),
                      (cx + radius, cy + radius), (cx - radius, cy + radius)])
    out = []
    for a in A:
        x0, y0, x1, y1 = a.bounds
        if x1 < cx - radius or x0 > cx + radius or y1 < cy - radius or y0 > cy + radius:
            continue
        tol = 1e-9 * (1.0 + radius)
        if (x0 >= cx - radius - tol and x1 <= cx + radius + tol and y0 >= cy - radius - tol
                and y1 <= cy + radius + tol):
            out.append(a)
        else:
            out += polygons_of(a.intersection(window))
    return out


def capture_region(cp: CapturePolygons, reference_point: np.ndarray, quad_segs: int = 8,
                   offset: float | None = None) -> BaseGeometry:
    """Fig. 6: C = (union of C_P offset by r_max) intersected with the disk of radius l_max
    about the stance foot's contact reference point (2,) [m]. Empty when nothing is capturable.

    offset: use this instead of r_max (the N-step construction offsets by d_{N-1}).
    """
    if not cp.C_P:
        return Polygon()
    r = cp.r_max if offset is None else offset
    pieces = [c.buffer(r, quad_segs=quad_segs) for c in cp.C_P]
    grown = pieces[0] if len(pieces) == 1 else unary_union(pieces)
    return grown.intersection(disk(reference_point, cp.l_max, quad_segs=2 * quad_segs))


def capturability_margin(C: BaseGeometry) -> float:
    """The 1-step capturability margin: the area of the capture region [m^2] (Sec. 5)."""
    return float(C.area)


def support_polygon(foot: Polygon, A: list[Polygon] | None = None) -> Polygon:
    """The support polygon of one foot that may be only partly on the allowable regions A:
    the convex hull of foot ∩ (union A) (Sec. 4.2's note). Empty if the foot is off A."""
    if A is None:
        return foot
    return unary_union([foot.intersection(a) for a in A]).convex_hull


def vertices_vector(C: BaseGeometry, max_vertices: int) -> np.ndarray:
    """A fixed-size log record of region C: [count, x0, y0, x1, y1, ...] with NaN padding.

    Pieces of a MultiPolygon are concatenated, each closed by a NaN pair so plots break
    between them; vertices beyond max_vertices are dropped (count says how many were kept).
    """
    out = np.full(1 + 2 * max_vertices, np.nan)
    rows = []
    for poly in polygons_of(C):
        rows.append(np.asarray(poly.exterior.coords))
        rows.append(np.full((1, 2), np.nan))
    pts = np.vstack(rows)[:-1] if rows else np.zeros((0, 2))
    pts = pts[:max_vertices]
    out[0] = len(pts)
    out[1:1 + 2 * len(pts)] = pts.reshape(-1)
    return out


@dataclass
class CaptureRegionParams:
    """z0 [m]: CoM height of the 3D-LIPM; None (the default) takes the model's nominal standing
    CoM height when the controller is built (m2v2.model.nominal_com_height); r_max [m]: largest
    distance from the contact reference point to the foot polygon's edge (default from the
    sole geometry, m2v2.model.sole_r_max: 0.123 for our 0.22 x 0.11 m sole about its
    centroid); l_max [m]: maximum step length between contact reference points;
    max_vertices: size of the vertex log record."""

    z0: Optional[float] = None
    r_max: float = field(default_factory=sole_r_max)
    l_max: float = 0.45
    max_vertices: int = 96
    quad_segs: int = 8

    def validate(self, where: str = "capture_region") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        if self.z0 is not None and not (self.z0 > 0 and math.isfinite(self.z0)):
            raise ValueError(f"{where}.z0: expected a finite number > 0, got {self.z0!r}")


@dataclass
class CaptureRegionResult:
    """Everything the calculator computed in one evaluation (the cache entry)."""

    polygons: CapturePolygons | None = None
    region: BaseGeometry = field(default_factory=Polygon)


class CaptureRegionCalculator(LeafSystem):
    """Sec. 4.2: ICP, Algorithm 1 and the 1-step capture region, every evaluation.

    Inputs:
      `com` (3) [m] and `com_velocity` (3) [m/s], world frame (the estimator's);
      `support_polygon` (abstract shapely Polygon, world x-y [m]);
      `contact_reference_point` (2) [m]: the stance foot's, centre of the l_max disk;
      `time_to_step` (1) [s]: t_s,min - t (clamped at 0 inside);
      `allowable_cop_regions` (abstract list of shapely Polygons; unconnected = unbounded ground).
    Outputs:
      `icp` (2) [m]; `capture_region` (abstract shapely geometry, possibly empty);
      `capture_region_vertices` (1 + 2 max_vertices: see vertices_vector);
      `capturability_margin` (1) [m^2].
    """

    def __init__(self, params: CaptureRegionParams = CaptureRegionParams()):
        super().__init__()
        if params.z0 is None:
            raise ValueError("CaptureRegionCalculator needs a CoM height: set "
                             "CaptureRegionParams.z0 (build_balance_controller fills in the model's)")
        self._params = params
        self._omega0 = omega0_of(params.z0)
        self.DeclareVectorInputPort("com", 3)
        self.DeclareVectorInputPort("com_velocity", 3)
        self._support = self.DeclareAbstractInputPort("support_polygon", AbstractValue.Make(Polygon()))
        self.DeclareVectorInputPort("contact_reference_point", 2)
        self.DeclareVectorInputPort("time_to_step", 1)
        self._allowable = self.DeclareAbstractInputPort(
            "allowable_cop_regions", AbstractValue.Make(list(unbounded_ground())))
        # Validating the allowable regions is redone only when that input changes.
        self._allowed = self.DeclareCacheEntry(
            "allowable_cop_regions_checked",
            ValueProducer(allocate=lambda: AbstractValue.Make([]), calc=self._calc_allowed),
            {self._allowable.ticket()})
        self._cache = self.DeclareCacheEntry(
            "capture_region_result",
            ValueProducer(allocate=lambda: AbstractValue.Make(CaptureRegionResult()),
                          calc=self._calc_result),
            {self.all_input_ports_ticket()})
        self.DeclareVectorOutputPort("icp", 2, self._calc_icp)
        self.DeclareAbstractOutputPort("capture_region", lambda: AbstractValue.Make(Polygon()),
                                       lambda c, o: o.set_value(self._result(c).region))
        self.DeclareVectorOutputPort("capture_region_vertices", 1 + 2 * params.max_vertices,
                                     lambda c, o: o.SetFromVector(vertices_vector(
                                         self._result(c).region, params.max_vertices)))
        self.DeclareVectorOutputPort("capturability_margin", 1, lambda c, o: o.SetFromVector(
            [capturability_margin(self._result(c).region)]))

    @property
    def omega0(self) -> float:
        """sqrt(g / z0) [1/s]."""
        return self._omega0

    def _icp(self, context) -> np.ndarray:
        return instantaneous_capture_point(self.GetInputPort("com").Eval(context),
                                           self.GetInputPort("com_velocity").Eval(context), self._omega0)

    def _calc_icp(self, context, output):
        output.SetFromVector(self._icp(context))

    def _result(self, context) -> CaptureRegionResult:
        return self._cache.Eval(context)

    def _calc_allowed(self, context, value):
        # None stands for unbounded ground (the port is not connected).
        value.set_value(as_polygons(self._allowable.Eval(context), "allowable_cop_regions")
                        if self._allowable.HasValue(context) else None)

    def _calc_result(self, context, value):
        p = self._params
        S = as_polygon(self._support.Eval(context), "support_polygon")
        reference = self.GetInputPort("contact_reference_point").Eval(context)
        A = self._allowed.Eval(context)
        if A is None:  # unbounded ground only needs to reach past the l_max disk
            A = unbounded_ground(reference, p.l_max + p.r_max)
        cp = capture_polygons(S, self._icp(context), A,
                              float(self.GetInputPort("time_to_step").Eval(context)[0]),
                              self._omega0, p.r_max, p.l_max,
                              keep_within=(reference, p.l_max + p.r_max))
        region = capture_region(cp, reference, p.quad_segs)
        value.set_value(CaptureRegionResult(cp, region))
