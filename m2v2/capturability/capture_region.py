"""The 1-step capture region (Sec. 4.2, Algorithm 1, Figs. 5-6) and its LeafSystem.

Numerics first, as plain functions on numpy points and shapely polygons; the
CaptureRegionCalculator at the bottom only reads ports, calls them and writes ports.

Every public function checks its arguments and raises ValueError naming the bad one (never
a silent wrong answer, never a GEOS or IndexError from deep inside). Internally the hot path
(every control tick) works on lists of (x, y) float tuples: a foot has four vertices and a
stone a handful, where numpy's and shapely's per-call overheads cost more than the maths;
the one shapely object built per tick is the output region.
"""

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import shapely
import shapely.affinity
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.ops import unary_union

from m2v2.capturability.geometry import (
    MAX_LENGTH,
    REL_TOL,
    PolygonError,
    _ring_tuples,
    as_convex_polygon,
    checked_polygon,
    checked_polygon_with_ring,
    checked_polygons,
    clip_list_right_of,
    convex_clockwise,
    disk,
    finite_float,
    finite_point,
    half_plane_right_of,
    int_at_least,
    length,
    length_tolerance,
    polygons_of,
    positive_float,
    square_tuples,
    unbounded_ground,
)
from m2v2.model import GRAVITY, contact_reference_point_in_foot, sole_polygon_in_foot, sole_r_max

#: Upper bounds on the resolution arguments: beyond them a region would have millions of
#: vertices (and max_vertices sizes a vector port).
MAX_QUAD_SEGS = 1024
MAX_VERTICES = 1_000_000

Point2 = tuple[float, float]


def omega0_of(z0: float, g: float = GRAVITY) -> float:
    """omega0 = sqrt(g / z0) [1/s] of the 3D-LIPM at CoM height z0 [m] (g [m/s^2] > 0)."""
    z0 = positive_float(z0, "z0")
    return math.sqrt(positive_float(g, "g") / z0)


def instantaneous_capture_point(com: np.ndarray, com_velocity: np.ndarray, omega0: float) -> np.ndarray:
    """Algorithm 1, line 1 (Part 1, Eq. 8): r_ic = P r + r_dot_xy / omega0, in the ground plane.

    com [m] and com_velocity [m/s] are world-frame 3-vectors (or 2-vectors); returns (2,) [m].
    """
    cx, cy = finite_point(com, "com", (2, 3))
    vx, vy = finite_point(com_velocity, "com_velocity", (2, 3))
    w = positive_float(omega0, "omega0")
    x, y = cx + vx / w, cy + vy / w
    if not (abs(x) <= MAX_LENGTH and abs(y) <= MAX_LENGTH):
        raise ValueError(f"com_velocity: the ICP com + com_velocity / omega0 = ({x}, {y}) is "
                         f"beyond {MAX_LENGTH:g} m")
    return np.array([x, y])


class _Piece:
    """One polygon of A or C_P: the shapely Polygon (built only when asked for) and, if it is
    convex without holes, its clockwise vertex tuples (the fast path's form)."""

    __slots__ = ("V", "_poly")

    def __init__(self, poly: Polygon | None, V: list[Point2] | None):
        self._poly, self.V = poly, V

    def polygon(self) -> Polygon:
        if self._poly is None:
            self._poly = Polygon(self.V)
        return self._poly


def _piece_of(q: Polygon) -> _Piece:
    """A piece shapely cut out: convex ones go on in the fast path's form, their polygon
    rebuilt from those vertices (twins a tolerance apart merged), so that C_P shows exactly
    what the offset grows; the others stay shapely polygons."""
    V = None if q.interiors else convex_clockwise(_ring_tuples(q))
    return _Piece(None if V is not None else q, V)


def _pieces_of(A, name: str) -> list[_Piece]:
    return [_Piece(poly, V) for poly, V in checked_polygons(A, name)]


def _support_tuples(S, name: str = "S") -> tuple[list[Point2], float]:
    """The clockwise vertices of convex support polygon S and its length tolerance [m]."""
    _, V = as_convex_polygon(S, name)
    return V, length_tolerance(V)


def _facing_run(V: list[Point2], p: Point2, tol: float) -> list[Point2]:
    """The visible vertices of clockwise strictly convex V from p, rightmost first; [] if p is
    in V or within tol [m] of it (V has no near-duplicate vertices: convex_clockwise)."""
    n = len(V)
    px, py = p
    # Clockwise polygon: the outside of edge i is on its left; p sees the edge if p is there
    # by more than tol (the cross product is |edge| times p's distance from the edge's line).
    hypot = math.hypot
    facing = []
    for i in range(n):
        (x0, y0), (x1, y1) = V[i], V[i + 1 - n]
        ex, ey = x1 - x0, y1 - y0
        facing.append(ex * (py - y0) - ey * (px - x0) > tol * hypot(ex, ey))
    count = facing.count(True)
    if count == 0:
        return []
    if count == n:  # impossible for a convex polygon: its edge normals span the plane
        raise ValueError("S: degenerate support polygon (every edge faces the ICP)")
    # The facing edges form one cyclic run; it starts where facing switches on (there is
    # such an edge, as some but not all face p).
    start = 0
    while not (facing[start] and not facing[start - 1]):
        start += 1
    return [V[(start + k) % n] for k in range(count + 1)]


def visible_vertices(S: Polygon, p: np.ndarray) -> np.ndarray:
    """The vertices of convex polygon S seen from outside point p (Sec. 4.2, visibleVertices).

    A vertex is visible if the segment from p to it does not cross S's interior; for a convex
    polygon these are the end points of the edges that face p. Returns them (k >= 2, 2) in
    clockwise order, the rightmost as seen from p (looking at S) first, the leftmost last.
    Raises ValueError if p is inside or on S (within 1e-9 of S's extent), or S is not a
    convex polygon, or p is not a finite 2-vector.
    """
    V, tol = _support_tuples(S)
    Q = _facing_run(V, finite_point(p, "p"), tol)
    if not Q:
        raise ValueError("p is inside (or on) the support polygon: no vertex is 'visible'")
    return np.array(Q)


def _bound_piece(piece: _Piece, lines: list[tuple[Point2, Point2]]) -> list[_Piece]:
    """piece cut to the right of every directed line in turn (bound applied repeatedly)."""
    W = piece.V
    if W is None:  # non-convex or with holes: through shapely
        pieces = [piece.polygon()]
        for r0, r1 in lines:
            h = half_plane_right_of(np.array(r0), np.array(r1), _reach(pieces, r0, r1))
            pieces = [q for p in pieces for q in polygons_of(p.intersection(h))]
        return [_piece_of(q) for q in pieces if q.area > 0]
    for r0, r1 in lines:
        W = clip_list_right_of(W, r0, r1)
        if len(W) < 3:
            return []
    if W is piece.V:
        return [piece]
    W = _drop_near_duplicates(W, length_tolerance(W))
    if len(W) < 3 or not _twice_area(W) < 0:  # clockwise: negative; zero: a sliver
        return []
    return [_Piece(None, W)]


def _twice_area(W: list[Point2]) -> float:
    """Twice the signed area (counter-clockwise positive), about W[0] for translation
    invariance."""
    x0, y0 = W[0]
    s = 0.0
    if len(W) < 3:
        return s
    # Each vertex's offsets from W[0] are computed once and carried to the next term (the
    # same differences and products as term by term).
    xa, ya = W[1]
    ua, va = xa - x0, ya - y0
    for xb, yb in W[2:]:
        ub, vb = xb - x0, yb - y0
        s += ua * vb - ub * va
        ua, va = ub, vb
    return s


def _drop_near_duplicates(W: list[Point2], tol: float) -> list[Point2]:
    # A cut through a vertex leaves a twin a hair away; the offset would round it as a
    # second corner, so the same region would get a different polygonal outline.
    out = [W[0]]
    lx, ly = W[0]
    for x, y in W[1:]:
        if abs(x - lx) > tol or abs(y - ly) > tol:
            out.append((x, y))
            lx, ly = x, y
    if len(out) > 1 and abs(out[0][0] - out[-1][0]) <= tol and abs(out[0][1] - out[-1][1]) <= tol:
        out.pop()
    return out


def bound(P: list[Polygon], r0: np.ndarray, r1: np.ndarray) -> list[Polygon]:
    """Sec. 4.2, bound(P, r0, r1): each polygon of P cut to the half-plane right of the
    directed line r0 -> r1 (r0, r1: distinct finite (2,) [m]). Convex polygons are clipped
    exactly in plain floats, others through shapely. Empty pieces are dropped."""
    a, b = finite_point(r0, "r0"), finite_point(r1, "r1")
    if a == b:
        raise ValueError(f"r1: must differ from r0 to define a line, got {r1!r}")
    return [q.polygon() for piece in _pieces_of(P, "P") for q in _bound_piece(piece, [(a, b)])]


def _reach(P: list[Polygon], r0: Point2, r1: Point2) -> float:
    """A distance from r0 beyond which nothing of P or the line's points lies."""
    x0, y0 = r0
    far = max(abs(r1[0] - x0), abs(r1[1] - y0))
    for poly in P:
        a, b, c, d = poly.bounds
        far = max(far, abs(a - x0), abs(c - x0), abs(b - y0), abs(d - y0))
    return 2.0 * far + 1.0


class CapturePolygons:
    """Algorithm 1's output (C_P, r_max, l_max) plus what Fig. 5 draws.

    C_P: polygons of A where the ICP can be when the step can be taken (list of shapely
    Polygons, built on first access); visible: the visible vertices q_i (k, 2) (empty if the
    ICP is in S); predicted: the ICPs p_i (k, 2) at t_s,min for a CoP at q_i; icp (2,) [m].
    """

    def __init__(self, C_P: list[Polygon] | None, r_max: float, l_max: float, icp: np.ndarray,
                 visible: np.ndarray | None = (), predicted: np.ndarray | None = (), *,
                 pieces: list[_Piece] | None = None):
        self._pieces = pieces
        self._C_P = None if C_P is None else list(C_P)
        self.r_max, self.l_max = r_max, l_max
        self._icp, self._visible, self._predicted = icp, visible, predicted

    # Kept as tuples on the hot path and turned into arrays when read (plots, tests).
    @property
    def icp(self) -> np.ndarray:
        if not isinstance(self._icp, np.ndarray):
            self._icp = np.array(self._icp, dtype=float)
        return self._icp

    @icp.setter
    def icp(self, value) -> None:
        self._icp = value

    @property
    def visible(self) -> np.ndarray:
        if not isinstance(self._visible, np.ndarray):
            self._visible = np.array(self._visible, dtype=float).reshape(-1, 2)
        return self._visible

    @visible.setter
    def visible(self, value) -> None:
        self._visible = value

    @property
    def predicted(self) -> np.ndarray:
        if not isinstance(self._predicted, np.ndarray):
            self._predicted = np.array(self._predicted, dtype=float).reshape(-1, 2)
        return self._predicted

    @predicted.setter
    def predicted(self, value) -> None:
        self._predicted = value

    @property
    def C_P(self) -> list[Polygon]:
        if self._C_P is None:
            self._C_P = [p.polygon() for p in self._pieces]
        return self._C_P

    @C_P.setter
    def C_P(self, value: list[Polygon]) -> None:
        self._C_P, self._pieces = list(value), None

    def pieces(self) -> list[_Piece]:
        """C_P in the fast path's form (checked afresh if C_P was set from outside)."""
        if self._pieces is None:
            self._pieces = _pieces_of(self._C_P, "cp.C_P")
        return self._pieces

    def __repr__(self) -> str:
        return (f"CapturePolygons(C_P={self.C_P!r}, r_max={self.r_max!r}, l_max={self.l_max!r}, "
                f"icp={self.icp!r}, visible={self.visible!r}, predicted={self.predicted!r})")


def capture_polygons(S: Polygon, icp: np.ndarray, A: list[Polygon], time_to_step: float,
                     omega0: float, r_max: float, l_max: float,
                     keep_within: tuple[np.ndarray, float] | None = None) -> CapturePolygons:
    """Algorithm 1 (Sec. 4.2) from line 2 on, given the ICP of line 1.

    S: convex support polygon; icp (2,) [m]; A: allowable CoP regions (list of valid
    Polygons, possibly empty); time_to_step [s]: t_s,min - t, clamped at 0 once a step can
    already be taken (the erratum: the exponent is omega0 (t_s,min - t)); omega0 [1/s] > 0;
    r_max, l_max [m] >= 0 are passed through.
    keep_within (center, radius): drop the parts of A farther than radius from center first
    (they cannot matter to a region bounded by that disk; it keeps the polygons small).
    Raises ValueError naming the argument if any of them is unusable (non-finite, wrong type,
    S not convex, a region of A self-intersecting...).
    """
    V, tol = _support_tuples(S)
    p = finite_point(icp, "icp")
    pieces = _pieces_of(A, "A")
    t = finite_float(time_to_step, "time_to_step")
    w = positive_float(omega0, "omega0")
    r_max = length(r_max, "r_max")
    l_max = length(l_max, "l_max")
    window = None
    if keep_within is not None:
        try:
            center, radius = keep_within
        except (TypeError, ValueError) as e:
            raise ValueError(f"keep_within: expected (center, radius), got {keep_within!r}") from e
        window = (finite_point(center, "keep_within[0]"), length(radius, "keep_within[1]"))
    return _capture_polygons(V, tol, p, pieces, t, w, r_max, l_max, window)


def _capture_polygons(V: list[Point2], tol: float, p: Point2, pieces: list[_Piece], t: float,
                      omega0: float, r_max: float, l_max: float,
                      window: tuple[Point2, float] | None) -> CapturePolygons:
    """capture_polygons on checked arguments (V: clockwise strictly convex S, tol its length
    tolerance; window: keep_within)."""
    px, py = p
    icp = p
    if window is not None:
        pieces = _near(pieces, *window)
    if not pieces:
        return CapturePolygons(None, r_max, l_max, icp, pieces=[])
    Q = _facing_run(V, p, tol)
    if not Q:  # line 3: the ICP is in S (or on its boundary)
        return CapturePolygons(None, r_max, l_max, icp, pieces=pieces)
    # e^50 already puts the p_i beyond any region of interest; capping avoids overflow.
    growth = math.exp(min(50.0, omega0 * max(0.0, t)))
    Pts = [((px - qx) * growth + qx, (py - qy) * growth + qy) for qx, qy in Q]
    # Lines 8 and 9 pass through q_0 (q_n) and r_ic; giving them by direction keeps them
    # defined when the step is due now and p_0 = p_n = r_ic.
    lines = [((2 * px - Q[0][0], 2 * py - Q[0][1]), (px, py)),
             ((px, py), (2 * px - Q[-1][0], 2 * py - Q[-1][1]))]
    # Line 11: p_i - p_{i-1} = (growth - 1)(q_{i-1} - q_i), so the line p_{i-1} -> p_i runs
    # along q_{i-1} - q_i (the q_i are distinct by more than tol). Given by that direction,
    # scaled by max(1, growth - 1), it stays defined when growth is a hair above 1 and p_i
    # and p_{i-1} coincide in floating point; at growth = 1 it adds nothing to lines 8, 9.
    if growth > 1.0:
        k = max(1.0, growth - 1.0)
        lines += [(Pts[i - 1], (Pts[i - 1][0] + k * (Q[i - 1][0] - Q[i][0]),
                                Pts[i - 1][1] + k * (Q[i - 1][1] - Q[i][1])))
                  for i in range(1, len(Q))]
    C = [q for a in pieces for q in _bound_piece(a, lines)]
    return CapturePolygons(None, r_max, l_max, icp, Q, Pts, pieces=C)


def _near(pieces: list[_Piece], center: Point2, radius: float) -> list[_Piece]:
    if radius <= 0.0:  # a window of no area keeps nothing of positive area
        return []
    cx, cy = center
    lo_x, hi_x, lo_y, hi_y = cx - radius, cx + radius, cy - radius, cy + radius
    out = []
    for a in pieces:
        if a.V is not None:
            xs = [x for x, _ in a.V]
            ys = [y for _, y in a.V]
            x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
        else:
            x0, y0, x1, y1 = a.polygon().bounds
        if x1 < lo_x or x0 > hi_x or y1 < lo_y or y0 > hi_y:
            continue
        tol = 1e-9 * (1.0 + radius)
        if x0 >= lo_x - tol and x1 <= hi_x + tol and y0 >= lo_y - tol and y1 <= hi_y + tol:
            out.append(a)
        elif a.V is not None:  # clip to the window's four sides, clockwise (keep the right)
            W = _clip_to_window(a.V, lo_x, lo_y, hi_x, hi_y)
            if len(W) >= 3:
                W = _drop_near_duplicates(W, length_tolerance(W))
                if len(W) >= 3 and _twice_area(W) < 0:
                    out.append(_Piece(None, W))
        else:
            box = Polygon([(lo_x, lo_y), (hi_x, lo_y), (hi_x, hi_y), (lo_x, hi_y)])
            out += [_piece_of(q) for q in polygons_of(a.polygon().intersection(box))]
    return out


def _clip_to_window_sides(V: list[Point2], lo_x: float, lo_y: float, hi_x: float, hi_y: float) -> list[Point2]:
    """Clockwise V clipped to the window, as four clip_list_right_of calls (its left, top,
    right and bottom sides, clockwise: the right of each is kept); what _clip_to_window
    computes, which a test holds to this."""
    W = V
    for r0, r1 in (((lo_x, lo_y), (lo_x, hi_y)), ((lo_x, hi_y), (hi_x, hi_y)),
                   ((hi_x, hi_y), (hi_x, lo_y)), ((hi_x, lo_y), (lo_x, lo_y))):
        W = clip_list_right_of(W, r0, r1)
        if len(W) < 3:
            return W
    return W


def _clip_to_window(V: list[Point2], lo_x: float, lo_y: float, hi_x: float, hi_y: float) -> list[Point2]:
    """clip_list_right_of(V, r0, r1) by the window's four sides in turn, clockwise from its
    left one ((lo_x, lo_y) -> (lo_x, hi_y), then top, right, bottom), stopping at fewer than
    3 vertices (then the result is dropped). The same operations in one loop: along an
    axis-parallel side one of clip_list_right_of's two products is a zero times a finite
    difference, and (+-0) - a is -a and a - (+-0) is a to the bit, so each side's s is the
    other product alone (its sign flipped where it was subtracted; a zero's sign never
    matters, as zeros only meet comparisons). lo_y - hi_y is -(hi_y - lo_y) exactly."""
    w, h = hi_x - lo_x, hi_y - lo_y
    if w == 0.0 or h == 0.0:  # a degenerate side: clip_list_right_of's own checks
        return _clip_to_window_sides(V, lo_x, lo_y, hi_x, hi_y)
    mh, mw = -h, -w
    W = V
    for side in range(4):
        if side == 0:    # dx = 0, dy = h: s = 0 (y - lo_y) - h (x - lo_x)
            s = [mh * (x - lo_x) for x, _ in W]
        elif side == 1:  # dx = w, dy = 0: s = w (y - hi_y) - 0 (x - lo_x)
            s = [w * (y - hi_y) for _, y in W]
        elif side == 2:  # dx = 0, dy = lo_y - hi_y: s = 0 (y - hi_y) - (lo_y - hi_y)(x - hi_x)
            s = [h * (x - hi_x) for x, _ in W]
        else:            # dx = lo_x - hi_x, dy = 0: s = (lo_x - hi_x)(y - lo_y) - 0 (x - hi_x)
            s = [mw * (y - lo_y) for _, y in W]
        if max(s) <= 0:
            continue
        if min(s) > 0:
            return []
        out = []
        append = out.append
        n = len(W)
        for i in range(n):
            j = i + 1 if i + 1 < n else 0
            si, sj = s[i], s[j]
            if si <= 0:
                append(W[i])
            if (si < 0 < sj) or (sj < 0 < si):
                t = si / (si - sj)
                (xi, yi), (xj, yj) = W[i], W[j]
                append((xi + t * (xj - xi), yi + t * (yj - yi)))
        W = out
        if len(W) < 3:
            return W
    return W


# ----------------------------------------------------------------------------------------
# The offset by r_max and the cut by the l_max disk, in closed form on convex tuple lists.
# They reproduce shapely's buffer (round joins, GEOS's fillet subdivision) and the
# intersection with geometry.disk's polygon, without building either.

@functools.lru_cache(maxsize=16)
def _disk_tables(sides: int) -> tuple[list[Point2], list[Point2], float]:
    """Unit vertices (as geometry.disk: vertex k at angle 2 pi k / sides), unit outward
    normals of edge k (vertex k -> k+1) and the apothem factor cos(pi / sides)."""
    verts = [(math.cos(2 * math.pi * k / sides), math.sin(2 * math.pi * k / sides)) for k in range(sides)]
    normals = [(math.cos(2 * math.pi * (k + 0.5) / sides), math.sin(2 * math.pi * (k + 0.5) / sides))
               for k in range(sides)]
    return verts, normals, math.cos(math.pi / sides)


def _offset(V: list[Point2], r: float, quad_segs: int, c: Point2, l: float) -> list[Point2]:
    """The Minkowski sum of clockwise convex V with the disk of radius r [m], as shapely's
    buffer(r, quad_segs) draws it: each corner's arc is cut into round(angle / (pi/2 /
    quad_segs)) (at least 1) equal pieces. Corners whose whole arc lies outside the circle of
    radius l about c keep only the arc's end points: the l_max cut removes the rest anyway."""
    if r <= 0.0:
        return V
    quantum = 0.5 * math.pi / quad_segs
    cx, cy = c
    far2 = (l + r) * (l + r)
    # Outward unit normals of the edges (clockwise polygon: outside is on the left).
    hypot, atan2 = math.hypot, math.atan2
    normals = []
    for (x0, y0), (x1, y1) in zip(V, V[1:] + V[:1]):
        ex, ey = x1 - x0, y1 - y0
        e = hypot(ex, ey)
        normals.append((-ey / e, ex / e) if e > 0 else None)
    out = []
    append = out.append
    prev = normals[-1]
    for (x, y), nrm in zip(V, normals):
        if nrm is None:
            continue
        if prev is None:
            prev = nrm
        ax, ay = prev
        bx, by = nrm
        # Clockwise turn from the previous normal to this one, in [0, pi); a reflex or
        # straight corner (rounding) contributes a single point, never a full circle.
        theta = atan2(ax * by - ay * bx, ax * bx + ay * by)
        theta = -theta if theta < 0 else 0.0
        append((x + r * ax, y + r * ay))
        dx, dy = x - cx, y - cy
        # GEOS joins offsets closer than 1e-3 r with a single point.
        if theta > 1e-3:
            if dx * dx + dy * dy <= far2:
                # max(1, round(...)) pieces; one piece adds no point, so only > 1 matters.
                segs = int(theta / quantum + 0.5)
                if segs > 1:
                    # Equal steps clockwise from the previous normal: rotate by -theta/segs.
                    cs, sn = math.cos(theta / segs), math.sin(theta / segs)
                    ux, uy = r * ax, r * ay
                    for _ in range(segs - 1):
                        ux, uy = ux * cs + uy * sn, uy * cs - ux * sn
                        append((x + ux, y + uy))
            append((x + r * bx, y + r * by))
        prev = nrm
    return out


def _lowest_first(V: list[Point2]) -> list[Point2]:
    k = min(range(len(V)), key=lambda i: (V[i][1], V[i][0]))
    return V[k:] + V[:k]


def _minkowski(V: list[Point2], K: list[Point2]) -> list[Point2]:
    """The Minkowski sum of clockwise convex V and K, clockwise: their edges merged in order
    of direction (parallel edges become one), at most len(V) + len(K) vertices."""
    # The textbook merge runs counter-clockwise from each polygon's lowest vertex.
    P, Q = _lowest_first(V[::-1]), _lowest_first(K[::-1])
    n, m = len(P), len(Q)
    P, Q = P + P[:2], Q + Q[:2]
    out = []
    i = j = 0
    while i < n or j < m:
        (px, py), (qx, qy) = P[i], Q[j]
        out.append((px + qx, py + qy))
        ex, ey = P[i + 1][0] - px, P[i + 1][1] - py
        fx, fy = Q[j + 1][0] - qx, Q[j + 1][1] - qy
        cross = ex * fy - ey * fx
        if cross >= 0.0 and i < n:
            i += 1
        if cross <= 0.0 and j < m:
            j += 1
    return out[::-1]


#: step_sole's results by (yaw, inset): a step's yaw stays the same for the whole swing.
_SOLES: dict[tuple[float, float], tuple[Point2, ...]] = {}


def step_sole(yaw: float, inset: float = 0.0) -> tuple[Point2, ...]:
    """Where a level foot at `yaw` [rad] can put its CoP, about its contact reference point:
    the sole rectangle (m2v2.model) shrunk by `inset` [m] on every side (the stance
    controller's polygon_shrink), turned to yaw, world x-y, clockwise (4 vertices)."""
    key = (float(yaw), float(inset))
    sole = _SOLES.get(key)
    if sole is None:
        corners = sole_polygon_in_foot() - contact_reference_point_in_foot()[:2]
        (x0, y0), (x1, y1) = corners.min(axis=0) + inset, corners.max(axis=0) - inset
        if not (x0 < x1 and y0 < y1):
            raise ValueError(f"inset: {inset} m leaves nothing of the sole")
        c, s = math.cos(key[0]), math.sin(key[0])
        sole = tuple((c * x - s * y, s * x + c * y) for x, y in ((x0, y0), (x0, y1), (x1, y1), (x1, y0)))
        if len(_SOLES) >= 64:
            _SOLES.clear()
        _SOLES[key] = sole
    return sole


def _clip_to_disk(P: list[Point2], c: Point2, l: float, sides: int) -> list[Point2]:
    """Clockwise convex P intersected with geometry.disk(c, l, quad_segs=sides / 4), i.e. the
    regular polygon with vertices on the circle: P's boundary inside it, joined by the
    polygon's own vertices where P runs outside (for convex operands the parts alternate).

    A point is in the disk polygon iff it is inside the edge of its own angular sector, and
    an edge of P can only cross the edges of the sectors it passes through, so each edge is
    tested against those few half-planes only (Liang-Barsky), not all 8 quad_segs.
    """
    verts, normals, ca = _disk_tables(sides)
    cx, cy = c
    h = l * ca
    l2 = l * l
    step = 2 * math.pi / sides
    n = len(P)
    h2 = h * h
    floor, atan2 = math.floor, math.atan2
    rel = [(x - cx, y - cy) for x, y in P]
    ins = []
    for x, y in rel:
        rho2 = x * x + y * y
        if rho2 <= h2:  # within the inscribed circle
            ins.append(True)
        elif rho2 > l2:  # beyond the circumscribed one
            ins.append(False)
        else:  # in between: the edge of its own sector decides
            nx, ny = normals[floor(atan2(y, x) / step) % sides]
            ins.append(nx * x + ny * y <= h)
    if all(ins):
        return P
    out: list[Point2] = []
    append = out.append
    pending = None          # (edge, point) of the last exit from the disk
    first_entry = None      # (edge, point) if the first event met was an entry
    inconsistent = False
    for p_a, (ax, ay), in_a, (bx, by), in_b in zip(P, rel, ins, rel[1:] + rel[:1], ins[1:] + ins[:1]):
        if in_a and in_b:
            append(p_a)
            continue
        dx, dy = bx - ax, by - ay
        if not in_a and not in_b:
            # Both outside: nothing to do if the segment misses the circle through the
            # polygon's vertices.
            dd = dx * dx + dy * dy
            # min(1, max(0, u)) by comparisons (what min and max do, without the calls).
            t = 0.0 if dd == 0.0 else -(ax * dx + ay * dy) / dd
            t = t if t > 0.0 else 0.0
            t = t if t < 1.0 else 1.0
            mx, my = ax + t * dx, ay + t * dy
            if mx * mx + my * my >= l2:
                continue
        sa = floor(atan2(ay, ax) / step) % sides
        sb = floor(atan2(by, bx) / step) % sides
        turn = ax * by - ay * bx
        if turn > 0.0:
            K = [(sa + m) % sides for m in range((sb - sa) % sides + 1)]
        elif turn < 0.0:
            K = [(sa - m) % sides for m in range((sa - sb) % sides + 1)]
        else:  # along a line through the centre: any sector
            K = range(sides)
        t0, t1, kin, kout = 0.0, 1.0, -1, -1
        empty = False
        for k in K:
            nx, ny = normals[k]
            fa = nx * ax + ny * ay - h
            fb = nx * bx + ny * by - h
            if fa > 0.0:
                if fb > 0.0:
                    empty = True
                    break
                t = fa / (fa - fb)
                if t > t0:
                    t0, kin = t, k
            elif fb > 0.0:
                t = fa / (fa - fb)
                if t < t1:
                    t1, kout = t, k
        if empty or (kin >= 0 and t0 >= t1):
            continue
        if kin >= 0:
            entry = (ax + t0 * dx + cx, ay + t0 * dy + cy)
            if pending is not None:
                out += _disk_arc(pending, (kin, entry), verts, c, l, sides)
            elif first_entry is None and not out:
                first_entry = (kin, entry)
            else:
                inconsistent = True
            pending = None
            append(entry)
        else:
            append(p_a)
        if kout >= 0:
            point = (ax + t1 * dx + cx, ay + t1 * dy + cy)
            append(point)
            pending = (kout, point)
    if pending is not None and first_entry is not None:
        out += _disk_arc(pending, first_entry, verts, c, l, sides)
    elif pending is not None or first_entry is not None or inconsistent:
        # Exits and entries do not pair up (rounding at a tangency): clip by every edge
        # instead, slower but plainly correct.
        return _clip_by_edges(P, range(sides), verts, c, l)
    if not out:
        # No part of P's boundary is in the disk: the disk is inside P, or they are apart,
        # as its centre is (the centre is far from P's boundary, unlike a tangent vertex).
        inside = all((P[i + 1 - n][0] - P[i][0]) * (cy - P[i][1])
                     - (P[i + 1 - n][1] - P[i][1]) * (cx - P[i][0]) <= 0.0 for i in range(n))
        return [(cx + l * vx, cy + l * vy) for vx, vy in verts[::-1]] if inside else []
    return out


def _clip_by_edges(P: list[Point2], edges: list[int], verts, c: Point2, l: float) -> list[Point2]:
    cx, cy = c
    n = len(verts)
    W = P
    for k in edges:
        (ux, uy), (vx, vy) = verts[(k + 1) % n], verts[k]
        W = clip_list_right_of(W, (cx + l * ux, cy + l * uy), (cx + l * vx, cy + l * vy))
        if len(W) < 3:
            return []
    return W


@functools.lru_cache(maxsize=16)
def _scaled_disk(sides: int, l: float) -> list[Point2]:
    """The disk's unit vertices times l, the list twice over (for cyclic slices)."""
    verts = _disk_tables(sides)[0]
    scaled = [(l * vx, l * vy) for vx, vy in verts]
    return scaled + scaled


def _disk_arc(exit_, entry, verts, c, l, sides) -> list[Point2]:
    """The disk polygon's vertices met going clockwise from the exit point on edge kout to
    the entry point on edge kin (edge k runs from vertex k to vertex k + 1)."""
    (kout, (xo, yo)), (kin, (xi, yi)) = exit_, entry
    count = (kout - kin) % sides
    if count == 0:
        # Same edge: no vertex if the entry comes after the exit going clockwise (towards
        # vertex k), else the whole way round.
        vx, vy = verts[kout]
        wx, wy = verts[(kout + 1) % sides]
        ex, ey = vx - wx, vy - wy
        if (xi - xo) * ex + (yi - yo) * ey < 0.0:
            count = sides
    cx, cy = c
    # Vertices kout, kout - 1, ..., kout - count + 1 (cyclically): a slice of the scaled
    # vertex table laid out twice, reversed; c + (l v) as before, to the bit.
    doubled = _scaled_disk(sides, l)
    end = kout + sides + 1
    out = [(cx + x, cy + y) for x, y in doubled[end - count:end][::-1]]
    # A crossing at (a rounding away from) a disk vertex puts that vertex next to the
    # crossing point, possibly a hair outside P: a spike GEOS calls self-intersection.
    tol = REL_TOL * l + 8 * math.ulp(abs(cx) + abs(cy) + l)
    if out and abs(out[0][0] - xo) <= tol and abs(out[0][1] - yo) <= tol:
        del out[0]
    if out and abs(out[-1][0] - xi) <= tol and abs(out[-1][1] - yi) <= tol:
        del out[-1]
    return out


def _as_region(parts: list[Polygon]) -> BaseGeometry:
    parts = [q for q in parts if not q.is_empty and q.area > 0]
    if not parts:
        return Polygon()
    if len(parts) == 1:
        return parts[0]
    merged = shapely.union_all(parts)
    polys = polygons_of(merged)
    return polys[0] if len(polys) == 1 else (MultiPolygon(polys) if polys else Polygon())


# shapely.polygons(coords) of one ring is these two calls of its compiled core (ring closed
# with its first vertex, NaN allowed, no holes); its Python layers (argument shims, dtype
# tests, the empty holes array) cost more than GEOS's work on a few dozen vertices.
_NAN_ALLOWED = np.intc(shapely.creation.HandleNaN.allow)
_NO_HOLES = np.empty((0,), dtype=object)


def _polygon_of(R: list[Point2]) -> Polygon:
    """shapely.polygons(np.array(R)): the same GEOS polygon, its vertices R as given."""
    return shapely.lib.polygons(shapely.lib.linearrings(np.array(R), _NAN_ALLOWED), _NO_HOLES)


class _Region:
    """The capture region as the fast path leaves it: its convex parts as clockwise vertex
    lists (overlapping when there are several), the shapely geometry built on first use.
    The area of a single part comes from its vertices, so a margin alone costs no shapely."""

    __slots__ = ("_area", "_geometry", "parts")

    def __init__(self, parts: list[list[Point2]] | None, geometry: BaseGeometry | None = None,
                 area: float | None = None):
        self.parts, self._geometry, self._area = parts, geometry, area

    def geometry(self) -> BaseGeometry:
        if self._geometry is None:
            self._geometry = _as_region([_polygon_of(R) for R in self.parts])
        return self._geometry

    def area(self) -> float:
        if self._area is None:
            self._area = 0.0 if self.parts == [] else float(self.geometry().area)
        return self._area

    def vertex_record(self, max_vertices: int) -> np.ndarray:
        """vertices_vector(self.geometry(), max_vertices), without reading the geometry for
        a single part of positive area (the usual case; logged every sample): shapely keeps
        a ring's vertices as given and closes it with the first, so the record is the part's
        vertices, then the first again, to the bit. If the geometry was built (a reader of
        the region port came first), it is that part's polygon unless _as_region dropped it
        as empty (then it is Polygon() and the record is read from it)."""
        parts, geometry = self.parts, self._geometry
        if (parts is None or len(parts) != 1 or self._area is None or not self._area > 0
                or (geometry is not None and geometry.is_empty)):
            return vertices_vector(self.geometry(), max_vertices)
        ring = parts[0][:max_vertices]
        if len(ring) < max_vertices:
            ring = [*ring, parts[0][0]]
        out = np.full(1 + 2 * max_vertices, np.nan)
        out[0] = len(ring)
        out[1:1 + 2 * len(ring)] = [v for point in ring for v in point]
        return out


def capture_region(cp: CapturePolygons, reference_point: np.ndarray, quad_segs: int = 8,
                   offset: float | None = None, sole: np.ndarray | None = None) -> BaseGeometry:
    """Fig. 6: C = (union of C_P offset by r_max) intersected with the disk of radius l_max
    about the stance foot's contact reference point (2,) [m]: a Polygon or MultiPolygon,
    empty (Polygon()) when nothing is capturable.

    The offset's arcs have quad_segs (int >= 1) pieces per quarter circle, the disk 8
    quad_segs sides with vertices on the circle (geometry.disk). offset [m] >= 0: use this
    instead of r_max (the N-step construction offsets by d_{N-1}).

    sole (k >= 3, 2) [m]: for a step whose yaw is already chosen, the convex set where the
    stepping foot can put its CoP, about its contact reference point, world-frame x-y
    (step_sole): C_P is grown by minus that set instead of the r_max disk, i.e. C holds the
    reference points p for which p + sole meets C_P. The disk is the union of every yaw's
    sole; with the yaw fixed it overstates the reach across the foot (0.123 m against the
    shrunk sole's 0.040).
    """
    if not isinstance(cp, CapturePolygons):
        raise ValueError(f"cp: expected CapturePolygons, got {type(cp).__name__}")  # noqa: TRY004 (the issue: every bad argument is a ValueError)
    c = finite_point(reference_point, "reference_point")
    q = int_at_least(quad_segs, "quad_segs", 1, MAX_QUAD_SEGS)
    r = length(cp.r_max if offset is None else offset, "cp.r_max" if offset is None else "offset")
    l = length(cp.l_max, "cp.l_max")
    K = None
    if sole is not None:
        if offset is not None:
            raise ValueError("sole: give either offset or sole, not both")
        _, K = as_convex_polygon(Polygon(np.asarray(sole, dtype=float).reshape(-1, 2)), "sole")
    return _capture_region(cp.pieces(), c, q, r, l, K).geometry()


def _capture_region(pieces: list[_Piece], c: Point2, quad_segs: int, r: float, l: float,
                    sole: Sequence[Point2] | None = None) -> _Region:
    """capture_region on checked arguments: C_P grown by the r_max disk of radius r, or by
    minus `sole` (clockwise convex tuples) when given, then cut to the l_max disk."""
    if not pieces or l <= 0.0:
        return _Region([])
    K = None if sole is None else [(-x, -y) for x, y in sole]
    if all(p.V is not None for p in pieces):
        parts, area = [], 0.0
        for p in pieces:
            grown = _offset(p.V, r, quad_segs, c, l) if K is None else _minkowski(p.V, K)
            R = _clip_to_disk(grown, c, l, 8 * quad_segs)
            if len(R) >= 3:
                a = _twice_area(R)
                if a < 0.0:  # clockwise, not a sliver
                    parts.append(R)
                    area = -0.5 * a
        return _Region(parts, area=area if len(parts) == 1 else None)
    grown = [p.polygon().buffer(r, quad_segs=quad_segs) for p in pieces] if K is None else _sole_sweeps(pieces, K)
    grown = grown[0] if len(grown) == 1 else unary_union(grown)
    return _Region(None, _as_region(polygons_of(grown.intersection(disk(c, l, quad_segs=2 * quad_segs)))))


def _sole_sweeps(pieces: list[_Piece], K: list[Point2]) -> list[Polygon]:
    """Polygons whose union is (union of the pieces) (+) K, K convex, for pieces with holes or
    not convex: each piece moved by one point of K, and every boundary edge swept over K (the
    hull of the edge's ends plus K)."""
    grown = []
    for p in pieces:
        poly = p.polygon()
        grown.append(shapely.affinity.translate(poly, *K[0]))
        for ring in (poly.exterior, *poly.interiors):
            xy = ring.coords
            for (x0, y0), (x1, y1) in zip(xy, xy[1:]):
                grown.append(shapely.MultiPoint([(x + kx, y + ky) for kx, ky in K
                                                 for x, y in ((x0, y0), (x1, y1))]).convex_hull)
    return grown


def capturability_margin(C: BaseGeometry) -> float:
    """The 1-step capturability margin: the area of the capture region [m^2] (Sec. 5)."""
    if not isinstance(C, BaseGeometry):
        raise ValueError(f"C: expected a shapely geometry, got {type(C).__name__}")  # noqa: TRY004
    return float(C.area)


def foot_support_polygon(foot: Polygon, A: list[Polygon] | None = None) -> Polygon:
    """The support polygon of one foot that may be only partly on the allowable regions A:
    the convex hull of foot ∩ (union A) (Sec. 4.2's note). Always a Polygon: empty if the
    foot is off A or touches it only along a line or at a point."""
    foot = checked_polygon(foot, "foot")[0]
    if A is None:
        return foot
    regions = [a for a, _ in checked_polygons(A, "A")]
    hull = unary_union([foot.intersection(a) for a in regions]).convex_hull
    if not isinstance(hull, Polygon) or hull.is_empty or not hull.area > 0:
        return Polygon()
    return hull


def vertices_vector(C: BaseGeometry, max_vertices: int) -> np.ndarray:
    """A fixed-size log record of region C: [count, x0, y0, x1, y1, ...] with NaN padding.

    Pieces of a MultiPolygon are concatenated, each closed by a NaN pair so plots break
    between them; vertices beyond max_vertices (int >= 0) are dropped (count says how many
    were kept).
    """
    if not isinstance(C, BaseGeometry):
        raise ValueError(f"C: expected a shapely geometry, got {type(C).__name__}")  # noqa: TRY004
    max_vertices = int_at_least(max_vertices, "max_vertices", 0, MAX_VERTICES)
    out = np.full(1 + 2 * max_vertices, np.nan)
    rows = []
    for poly in polygons_of(C):
        rows.append(shapely.get_coordinates(poly.exterior))
        rows.append(np.full((1, 2), np.nan))
    pts = np.vstack(rows)[:-1] if rows else np.zeros((0, 2))
    pts = pts[:max_vertices]
    out[0] = len(pts)
    out[1:1 + 2 * len(pts)] = pts.reshape(-1)
    return out


#: CaptureRegionParams.foot_offset's choices.
FOOT_OFFSETS = ("r_max", "sole")


@dataclass
class CaptureRegionParams:
    """z0 [m]: CoM height of the 3D-LIPM; None (the default) takes the model's nominal standing
    CoM height when the controller is built (m2v2.model.nominal_com_height); r_max [m]: largest
    distance from the contact reference point to the foot polygon's edge (default from the
    sole geometry, m2v2.model.sole_r_max: 0.123 for our 0.22 x 0.11 m sole about its
    centroid); l_max [m]: maximum step length between contact reference points;
    max_vertices: size of the vertex log record; quad_segs: arc pieces per quarter circle of
    the r_max offset (the l_max disk gets 8 quad_segs sides);
    foot_offset: what C_P is grown by to give the region of contact reference points,
    "r_max" (Algorithm 1: the disk of radius r_max, every point the sole can reach at some
    yaw, for a step whose yaw is free) or "sole" (the step's yaw is already chosen, as in
    the walking task, where it is never adjusted: the sole at that yaw, shrunk by the stance
    controller's CoP inset; step_sole). Across a fixed-yaw step the disk reaches 0.123 m and
    the shrunk sole 0.040 m, so the disk's region kept walking steps that landed with the ICP
    up to 8 cm outside their sole (BUILD_NOTES.md, "The capture region of a step whose yaw
    is set")."""

    z0: float | None = None
    r_max: float = field(default_factory=sole_r_max)
    l_max: float = 0.45
    max_vertices: int = 96
    quad_segs: int = 8
    foot_offset: str = "r_max"

    def validate(self, where: str = "capture_region") -> "CaptureRegionParams":
        """Checks every field; raises ValueError "{where}.{field}: ..." for the first bad one.
        z0 may be None (derived from the model later). Returns self."""
        if self.z0 is not None:
            positive_float(self.z0, f"{where}.z0")
        length(self.r_max, f"{where}.r_max")
        length(self.l_max, f"{where}.l_max")
        int_at_least(self.max_vertices, f"{where}.max_vertices", 1, MAX_VERTICES)
        int_at_least(self.quad_segs, f"{where}.quad_segs", 1, MAX_QUAD_SEGS)
        if self.foot_offset not in FOOT_OFFSETS:
            raise ValueError(f"{where}.foot_offset: expected one of {', '.join(FOOT_OFFSETS)}, "
                             f"got {self.foot_offset!r}")
        return self


@dataclass
class CaptureRegionResult:
    """Everything the calculator computed in one evaluation (the cache entry).

    valid: the estimate was finite and the region computed; otherwise region is empty,
    margin NaN and polygons None. The shapely geometry is built on the first call of
    region() (only blocks that read the `capture_region` port pay for it)."""

    polygons: CapturePolygons | None = None
    parts: _Region = field(default_factory=lambda: _Region([]))
    valid: bool = False
    margin: float = math.nan

    def region(self) -> BaseGeometry:
        """The capture region (shapely Polygon or MultiPolygon, possibly empty)."""
        return self.parts.geometry()


_NON_FINITE = "non-finite"  # marker: the allowable regions came from a failed estimate


def _finite_ring(poly: Polygon) -> list[Point2] | str | None:
    """The calculator's finiteness test of an input polygon (every coordinate, holes
    included, within MAX_LENGTH; NaN fails; an empty polygon passes, to be refused by the
    checks), reading its coordinates once: _NON_FINITE if it fails, else its exterior ring
    as checked_polygon reads it (float tuples, no closing repeat), or None if it has holes
    (then the checks read the ring themselves)."""
    coords = shapely.get_coordinates(poly).tolist()
    for x, y in coords:
        if not (abs(x) <= MAX_LENGTH and abs(y) <= MAX_LENGTH):
            return _NON_FINITE
    if not coords or shapely.get_num_interior_rings(poly):
        return None
    return [tuple(v) for v in coords[:-1]]


class CaptureRegionCalculator(LeafSystem):
    """Sec. 4.2: ICP, Algorithm 1 and the 1-step capture region, every evaluation.

    Inputs:
      `com` (3) [m] and `com_velocity` (3) [m/s], world frame (the estimator's);
      `support_polygon` (abstract shapely Polygon, convex, world x-y [m]);
      `contact_reference_point` (2) [m]: the stance foot's, centre of the l_max disk;
      `time_to_step` (1) [s]: t_s,min - t (clamped at 0 inside);
      `allowable_cop_regions` (abstract list of shapely Polygons; unconnected = unbounded ground);
      with foot_offset "sole" only, `step_target` (3): the step's ankle x, y [m] and yaw
      [rad] (the footstep calculator's): the region is grown by the sole, shrunk by
      `cop_inset` [m], at that yaw; while no step is planned (x NaN) by the r_max disk.
    Outputs:
      `icp` (2) [m] (NaN if the CoM or its velocity is not finite);
      `capture_region` (abstract shapely Polygon or MultiPolygon, possibly empty);
      `capture_region_vertices` (1 + 2 max_vertices: see vertices_vector);
      `capturability_margin` (1) [m^2]: the region's area, summed from its vertices for a
      single piece (equal to capture_region's .area to rounding; the shapely geometry is
      built only if `capture_region` or `capture_region_vertices` is read); NaN when the
      estimate is invalid;
      `estimate_valid` (1): 1.0 when the inputs were finite and the region was computed, 0.0
      when the CoM, CoM velocity, contact reference point, time_to_step or the vertices of
      the support polygon or of an allowable region were NaN or infinite (or beyond geometry.MAX_LENGTH = 1e100 m, the
      ICP included). Then capture_region is empty, the vertex record holds 0 vertices and
      the margin is NaN: an estimator failure is reported as such, never as a (wrong)
      region, and nothing raises inside the simulator's callback. A support polygon or allowable region that is
      unusable for another reason (not convex, self-intersecting) is a configuration error
      and raises ValueError naming the port.
    """

    def __init__(self, params: CaptureRegionParams = CaptureRegionParams(), cop_inset: float = 0.0):
        super().__init__()
        params.validate()
        self._cop_inset = length(cop_inset, "cop_inset")
        step_sole(0.0, self._cop_inset)   # refuses an inset that leaves no sole, here
        if params.z0 is None:
            raise ValueError("CaptureRegionCalculator needs a CoM height: set "
                             "CaptureRegionParams.z0 (build_balance_controller fills in the model's)")
        self._params = params
        self._omega0 = omega0_of(params.z0)
        self._reach = params.l_max + params.r_max
        self._com = self.DeclareVectorInputPort("com", 3)
        self._com_velocity = self.DeclareVectorInputPort("com_velocity", 3)
        self._support = self.DeclareAbstractInputPort("support_polygon", AbstractValue.Make(Polygon()))
        self._reference = self.DeclareVectorInputPort("contact_reference_point", 2)
        self._time_to_step = self.DeclareVectorInputPort("time_to_step", 1)
        self._allowable = self.DeclareAbstractInputPort(
            "allowable_cop_regions", AbstractValue.Make(list(unbounded_ground())))
        self._step_target = (self.DeclareVectorInputPort("step_target", 3) if params.foot_offset == "sole"
                             else None)
        # Validating the polygons is redone only when those inputs change.
        self._allowed = self.DeclareCacheEntry(
            "allowable_cop_regions_checked",
            ValueProducer(allocate=lambda: AbstractValue.Make([]), calc=self._calc_allowed),
            {self._allowable.ticket()})
        self._support_checked = self.DeclareCacheEntry(
            "support_polygon_checked",
            ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._calc_support),
            {self._support.ticket()})
        self._cache = self.DeclareCacheEntry(
            "capture_region_result",
            ValueProducer(allocate=lambda: AbstractValue.Make(CaptureRegionResult()),
                          calc=self._calc_result),
            {self.all_input_ports_ticket()})
        self.DeclareVectorOutputPort("icp", 2, self._calc_icp,
                                     {self._com.ticket(), self._com_velocity.ticket()})
        self.DeclareAbstractOutputPort("capture_region", lambda: AbstractValue.Make(Polygon()),
                                       lambda c, o: o.set_value(self._cache.Eval(c).region()),
                                       {self._cache.ticket()})
        self.DeclareVectorOutputPort("capture_region_vertices", 1 + 2 * params.max_vertices,
                                     lambda c, o: o.SetFromVector(
                                         self._cache.Eval(c).parts.vertex_record(params.max_vertices)),
                                     {self._cache.ticket()})
        self.DeclareVectorOutputPort("capturability_margin", 1, lambda c, o: o.SetAtIndex(
            0, self._cache.Eval(c).margin), {self._cache.ticket()})
        self.DeclareVectorOutputPort("estimate_valid", 1, lambda c, o: o.SetAtIndex(
            0, 1.0 if self._cache.Eval(c).valid else 0.0), {self._cache.ticket()})

    @property
    def omega0(self) -> float:
        """sqrt(g / z0) [1/s]."""
        return self._omega0

    def _icp(self, context) -> Point2 | None:
        """The ICP as floats, or None if it is not finite."""
        r = self._com.Eval(context)
        v = self._com_velocity.Eval(context)
        w = self._omega0
        x, y = float(r[0]) + float(v[0]) / w, float(r[1]) + float(v[1]) / w
        return (x, y) if abs(x) <= MAX_LENGTH and abs(y) <= MAX_LENGTH else None  # NaN fails too

    def _calc_icp(self, context, output):
        p = self._icp(context)
        x, y = (math.nan, math.nan) if p is None else p
        # (two floats set by index: a tuple costs ~0.6 us more to convert)
        output.SetAtIndex(0, x)
        output.SetAtIndex(1, y)

    def _calc_allowed(self, context, value):
        # None stands for unbounded ground (the port is not connected); _NON_FINITE for
        # regions with NaN/inf vertices (or None, shapely's result for NaN input), which in
        # the balance controller come from the estimated feet: a failed estimate, reported
        # through estimate_valid, not raised.
        if not self._allowable.HasValue(context):
            value.set_value(None)
            return
        A = self._allowable.Eval(context)
        if isinstance(A, list) and all(type(a) is Polygon for a in A):
            # The usual input: each region's coordinates read once, for the finiteness test
            # and (holes aside) as the ring the checks would read again.
            rings = [_finite_ring(a) for a in A]
            if any(r is _NON_FINITE for r in rings):
                value.set_value(_NON_FINITE)
                return
            value.set_value([_Piece(*checked_polygon(a, f"allowable_cop_regions[{i}]") if r is None
                                    else checked_polygon_with_ring(a, r, f"allowable_cop_regions[{i}]"))
                             for i, (a, r) in enumerate(zip(A, rings))])
            return
        if isinstance(A, list) and any(a is None or (isinstance(a, Polygon) and not a.is_empty and not (
                np.abs(shapely.get_coordinates(a)) <= MAX_LENGTH).all()) for a in A):
            value.set_value(_NON_FINITE)
            return
        value.set_value(_pieces_of(A, "allowable_cop_regions"))

    def _calc_support(self, context, value):
        # (vertices, tolerance), or None if the polygon has non-finite vertices: that comes
        # from a failed state estimate, reported through estimate_valid rather than raised.
        S = self._support.Eval(context)
        if type(S) is Polygon:
            ring = _finite_ring(S)
            if ring is _NON_FINITE:
                value.set_value(None)
                return
            _, V = checked_polygon(S, "support_polygon") if ring is None else checked_polygon_with_ring(
                S, ring, "support_polygon")
            if V is None:
                raise PolygonError("support_polygon must be convex (and without holes)")
            value.set_value((V, length_tolerance(V)))
            return
        if isinstance(S, Polygon) and not S.is_empty and not (
                np.abs(shapely.get_coordinates(S)) <= MAX_LENGTH).all():  # NaN fails too
            value.set_value(None)
            return
        value.set_value(_support_tuples(S, "support_polygon"))

    def _calc_result(self, context, value):
        p = self._params
        support = self._support_checked.Eval(context)
        icp = self._icp(context)
        ref = self._reference.Eval(context)
        c = (float(ref[0]), float(ref[1]))
        t = float(self._time_to_step.Eval(context)[0])
        if (support is None or icp is None or not (abs(c[0]) <= MAX_LENGTH and abs(c[1]) <= MAX_LENGTH
                                                  and math.isfinite(t))):
            value.set_value(CaptureRegionResult())
            return
        pieces = self._allowed.Eval(context)
        if pieces is _NON_FINITE:
            value.set_value(CaptureRegionResult())
            return
        window = None
        if pieces is None:  # unbounded ground only needs to reach past the l_max disk
            pieces = [_Piece(None, square_tuples(c, self._reach))]
        else:
            window = (c, self._reach)
        V, tol = support
        cp = _capture_polygons(V, tol, icp, pieces, t, self._omega0, p.r_max, p.l_max, window)
        region = _capture_region(cp.pieces(), c, p.quad_segs, p.r_max, p.l_max, self._sole(context))
        value.set_value(CaptureRegionResult(cp, region, True, region.area()))

    def _sole(self, context) -> tuple[Point2, ...] | None:
        """The step's sole for foot_offset "sole" while a step is planned, else None (the disk)."""
        if self._step_target is None:
            return None
        step = self._step_target.Eval(context)
        yaw = float(step[2])
        if not (math.isfinite(float(step[0])) and math.isfinite(yaw)):
            return None
        return step_sole(yaw, self._cop_inset)
