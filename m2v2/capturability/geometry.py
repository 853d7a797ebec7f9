"""Ground-plane polygon helpers (shapely 2): validation, orientation, half-planes.

Conventions: points are length-2 numpy arrays [x, y] in metres in the world ground plane;
polygons are shapely Polygons. "Right of the directed line r0 -> r1" is the side the
clockwise normal (d_y, -d_x) of the direction d = r1 - r0 points to.

Tolerances are relative to the polygon's own size (its bounding-box extent), so that the
same foot gives the same answers wherever it stands; the only absolute term is the rounding
floor of the coordinates themselves (a few ulps of the largest |coordinate|).
"""

import functools
import math
import numbers
from collections.abc import Iterable, Sequence

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

#: Half-size [m] of the square that stands in for "unbounded ground".
UNBOUNDED = 1.0e3

#: Relative tolerance of the geometric predicates, as a fraction of the polygon's extent.
REL_TOL = 1e-9

#: Largest |coordinate| or length [m] accepted: squares and products of lengths (areas,
#: cross products, the ICP's e^50 growth) must stay far from float overflow.
MAX_LENGTH = 1e100

#: A polygon must be larger than this many rounding floors of its coordinates, or its shape
#: is lost to rounding (a 1e-7 m foot at 1e9 m from the origin).
MIN_RESOLUTION = 1e6

Point2 = tuple[float, float]


class PolygonError(ValueError):
    """A polygon given to m2v2 is unusable; the message names it and says why."""


# ----------------------------------------------------------------------------------------
# Argument checks: plain float tests, cheap enough for every control tick.

def finite_float(value, name: str) -> float:
    """float(value), or ValueError naming `name` unless it is a finite real number."""
    if type(value) is not float:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ValueError(f"{name}: expected a finite real number, got {value!r}")
        value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name}: expected a finite real number, got {value!r}")
    return value


def positive_float(value, name: str) -> float:
    """finite_float that must also be > 0."""
    v = finite_float(value, name)
    if not v > 0:
        raise ValueError(f"{name}: expected a finite number > 0, got {value!r}")
    return v


def nonnegative_float(value, name: str) -> float:
    """finite_float that must also be >= 0."""
    v = finite_float(value, name)
    if not v >= 0:
        raise ValueError(f"{name}: expected a finite number >= 0, got {value!r}")
    return v


def length(value, name: str) -> float:
    """A length [m]: finite_float in [0, MAX_LENGTH]."""
    v = nonnegative_float(value, name)
    if v > MAX_LENGTH:
        raise ValueError(f"{name}: expected a length <= {MAX_LENGTH:g} m, got {value!r}")
    return v


def int_at_least(value, name: str, low: int, high: int | None = None) -> int:
    """int(value), or ValueError naming `name` unless it is an integer (not a bool) >= low
    (and <= high if given)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
        raise ValueError(f"{name}: expected an integer >= {low}, got {value!r}")
    if high is not None and value > high:
        raise ValueError(f"{name}: expected an integer <= {high}, got {value!r}")
    return int(value)


def finite_point(value, name: str, sizes: tuple[int, ...] = (2,)) -> Point2:
    """The first two coordinates (x, y) of a finite vector whose length is one of `sizes`."""
    if isinstance(value, (str, bytes, BaseGeometry)) or value is None:
        raise ValueError(f"{name}: expected a vector of {' or '.join(map(str, sizes))} finite "
                         f"numbers, got {value!r}")
    try:
        n = len(value)
        if isinstance(value, np.ndarray) and value.ndim != 1:
            raise TypeError
        coords = [finite_float(value[i], name) for i in range(n)] if n in sizes else None
    except (TypeError, ValueError, IndexError):
        coords = None
    if coords is None:
        raise ValueError(f"{name}: expected a vector of {' or '.join(map(str, sizes))} finite "
                         f"numbers, got {value!r}")
    if abs(coords[0]) > MAX_LENGTH or abs(coords[1]) > MAX_LENGTH:
        raise ValueError(f"{name}: coordinates beyond {MAX_LENGTH:g} m, got {value!r}")
    return coords[0], coords[1]


def extent_and_floor(V: Sequence[Point2]) -> tuple[float, float]:
    """(the bounding-box extent of V, the rounding floor 8 ulp of its largest |coordinate|)."""
    xs = [x for x, _ in V]
    ys = [y for _, y in V]
    hi = max(max(xs), max(ys), -min(xs), -min(ys))
    return max(max(xs) - min(xs), max(ys) - min(ys)), 8.0 * math.ulp(hi)


def length_tolerance(V: Sequence[Point2]) -> float:
    """The distance [m] below which two features of polygon V count as the same: REL_TOL of
    its extent (translation-invariant), but never below the coordinates' rounding floor."""
    ext, floor = extent_and_floor(V)
    return max(REL_TOL * ext, floor)


def _ring_tuples(poly: Polygon) -> list[Point2]:
    return [tuple(v) for v in shapely.get_coordinates(poly.exterior).tolist()[:-1]]


def convex_clockwise(V: list[Point2], tol: float | None = None) -> list[Point2] | None:
    """V (a ring without the closing repeat) as a clockwise strictly convex vertex list with
    near-duplicate and collinear vertices removed, or None if V is not convex, winds more
    than once, or has no area. tol [m]: distance tolerance (default length_tolerance(V))."""
    if len(V) < 3:
        return None
    if tol is None:
        tol = length_tolerance(V)
    x0, y0 = V[0]
    twice_area = 0.0
    for (xa, ya), (xb, yb) in zip(V, V[1:] + V[:1]):
        twice_area += (xa - x0) * (yb - y0) - (xb - x0) * (ya - y0)
    W = V[::-1] if twice_area > 0 else list(V)
    # Drop vertices within tol of their predecessor (twins left by cuts and repeats).
    U = [W[0]]
    for p in W[1:]:
        if abs(p[0] - U[-1][0]) > tol or abs(p[1] - U[-1][1]) > tol:
            U.append(p)
    while len(U) > 1 and abs(U[0][0] - U[-1][0]) <= tol and abs(U[0][1] - U[-1][1]) <= tol:
        U.pop()
    while len(U) >= 3:
        n = len(U)
        # Clockwise and convex: every vertex is a right turn, farther than tol from the
        # line through its neighbours (else it is dropped as collinear and we look again).
        flat = None
        for i in range(n):
            (xa, ya), (xb, yb), (xc, yc) = U[i - 1], U[i], U[i + 1 - n]
            ex, ey = xc - xa, yc - ya
            turn = ex * (yb - ya) - ey * (xb - xa)  # > 0: b left of a -> c, a right turn
            if abs(turn) <= tol * math.hypot(ex, ey):
                flat = i
                break
            if turn < 0:
                return None
        if flat is None:
            break
        (xa, ya), (xc, yc) = U[flat - 1], U[flat + 1 - n]
        if abs(xa - xc) <= tol and abs(ya - yc) <= tol and (abs(U[flat][0] - xa) > tol
                                                             or abs(U[flat][1] - ya) > tol):
            return None  # a spike: a -> b -> back to a
        del U[flat]
    if len(U) < 3:
        return None
    # Right turns only can still wind twice (a pentagram): the edge directions then turn
    # through 4 pi, and the sign of their y component changes four times instead of two.
    changes, last = 0, 0.0
    n = len(U)
    for i in range(n):
        dy = U[i + 1 - n][1] - U[i][1]
        if dy != 0.0:
            if last != 0.0 and (dy > 0) != (last > 0):
                changes += 1
            last = dy
    first = next((U[i + 1 - n][1] - U[i][1] for i in range(n) if U[i + 1 - n][1] != U[i][1]), 0.0)
    if (first > 0) != (last > 0):
        changes += 1
    if changes != 2:
        return None
    return U


_TINY = 2.2250738585072014e-308  # the smallest normal float


def _flush_subnormals(poly: Polygon) -> Polygon:
    def flush(coords):
        return [(0.0 if abs(x) < _TINY else x, 0.0 if abs(y) < _TINY else y) for x, y in coords]
    return Polygon(flush(poly.exterior.coords), [flush(r.coords) for r in poly.interiors])


def as_polygon(value, name: str = "polygon") -> Polygon:
    """A valid shapely Polygon of positive area from a Polygon or an (n, 2) vertex array.

    Raises PolygonError naming `name` for another type or geometry (MultiPolygon,
    LineString...), fewer than 3 vertices, non-finite coordinates, zero area or
    self-intersection. The vertex order and start do not matter.
    """
    return checked_polygon(value, name)[0]


def checked_polygon(value, name: str = "polygon") -> tuple[Polygon, list[Point2] | None]:
    """as_polygon plus its clockwise convex vertices (convex_clockwise), or None if it is not
    convex or has holes. A convex polygon is simple by construction, so the (costly) GEOS
    validity test runs only for non-convex ones."""
    if isinstance(value, Polygon):
        poly = value
    elif isinstance(value, BaseGeometry):
        raise PolygonError(f"{name}: expected a Polygon, got a {value.geom_type}")
    else:
        try:
            pts = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as e:
            raise PolygonError(f"{name}: need an (n >= 3, 2) array of vertices, got {value!r}") from e
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 3:
            raise PolygonError(f"{name}: need an (n >= 3, 2) array of vertices, got shape {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise PolygonError(f"{name}: vertices must be finite, got {pts.tolist()}")
        poly = Polygon(pts)
    if poly.is_empty:
        raise PolygonError(f"{name}: empty polygon")
    V = _ring_tuples(poly)
    if not all(math.isfinite(x) and math.isfinite(y) for x, y in V):
        raise PolygonError(f"{name}: vertices must be finite, got {V}")
    if any(0.0 < abs(x) < _TINY or 0.0 < abs(y) < _TINY for x, y in V):
        # GEOS's overlay goes wrong by ~1e-6 m on subnormal coordinates; they are zeros.
        poly = _flush_subnormals(poly)
        V = _ring_tuples(poly)
    if len(V) < 3:
        raise PolygonError(f"{name} has zero area (fewer than 3 vertices)")
    ext, floor = extent_and_floor(V)
    if floor > 8.0 * math.ulp(MAX_LENGTH):
        raise PolygonError(f"{name}: coordinates beyond {MAX_LENGTH:g} m")
    if ext <= MIN_RESOLUTION * floor:
        raise PolygonError(f"{name} is too small (extent {ext:g} m) to be resolved at its "
                           f"coordinates' magnitude (rounding {floor:g} m)")
    tol = max(REL_TOL * ext, floor)
    convex = None if poly.interiors else convex_clockwise(V, tol)
    if convex is not None:
        return poly, convex
    # Zero area relative to the polygon's own size (collinear or coincident vertices).
    if not poly.convex_hull.area > tol * ext:
        raise PolygonError(f"{name} has zero area")
    if not poly.is_valid:
        raise PolygonError(f"{name} is not a valid polygon ({shapely.is_valid_reason(poly)}), "
                           f"e.g. it intersects itself")
    if not poly.area > tol * ext:
        raise PolygonError(f"{name} has zero area")
    return poly, None


def as_convex_polygon(value, name: str = "polygon") -> tuple[Polygon, list[Point2]]:
    """checked_polygon that must be convex (without holes): (polygon, clockwise vertices)."""
    poly, V = checked_polygon(value, name)
    if V is None:
        raise PolygonError(f"{name} must be convex (and without holes)")
    return poly, V


def as_polygons(values: Iterable, name: str = "polygons") -> list[Polygon]:
    """as_polygon for each element, named `name[i]`."""
    return [as_polygon(v, f"{name}[{i}]") for i, v in enumerate(_iterable(values, name))]


def checked_polygons(values: Iterable, name: str = "polygons") -> list[tuple[Polygon, list[Point2] | None]]:
    """checked_polygon for each element, named `name[i]`."""
    return [checked_polygon(v, f"{name}[{i}]") for i, v in enumerate(_iterable(values, name))]


def _iterable(values, name: str):
    if isinstance(values, (BaseGeometry, str, bytes, np.ndarray)) or values is None:
        raise ValueError(f"{name}: expected a list of Polygons, got {values!r}")
    try:
        return list(values)
    except TypeError as e:
        raise ValueError(f"{name}: expected a list of Polygons, got {values!r}") from e


def clockwise_vertices(poly: Polygon) -> np.ndarray:
    """The exterior vertices (n, 2) of `poly` in clockwise order, without the closing repeat."""
    return np.array(clockwise_tuples(poly))


def unbounded_ground(center: Sequence[float] = (0.0, 0.0), half_size: float = UNBOUNDED) -> list[Polygon]:
    """Allowable CoP regions for flat, unlimited ground: one square about `center`, large
    enough for whatever is asked of it (half_size [m], default 1 km)."""
    cx, cy = center
    h = half_size
    return [shapely.box(cx - h, cy - h, cx + h, cy + h)]


def square_tuples(center: Point2, half_size: float) -> list[Point2]:
    """unbounded_ground's square as clockwise vertex tuples (no shapely object)."""
    cx, cy = center
    h = half_size
    return [(cx - h, cy - h), (cx - h, cy + h), (cx + h, cy + h), (cx + h, cy - h)]


def clockwise_tuples(poly: Polygon) -> list[tuple[float, float]]:
    """clockwise_vertices as a list of (x, y) float tuples (the fast path for small loops)."""
    V = _ring_tuples(poly)
    n = len(V)
    twice_area = sum(V[i][0] * V[(i + 1) % n][1] - V[(i + 1) % n][0] * V[i][1] for i in range(n))
    return V[::-1] if twice_area > 0 else V


def is_convex_tuples(V: list[tuple[float, float]], tol: float = 1e-12) -> bool:
    """is_convex on a list of (x, y) tuples; tol is relative to the squared extent of V."""
    n = len(V)
    ext, _ = extent_and_floor(V)
    tol = tol * ext * ext
    pos = neg = False
    for i in range(n):
        (x0, y0), (x1, y1), (x2, y2) = V[i], V[(i + 1) % n], V[(i + 2) % n]
        turn = (x1 - x0) * (y2 - y1) - (y1 - y0) * (x2 - x1)
        pos |= turn > tol
        neg |= turn < -tol
    return not (pos and neg)


def clip_list_right_of(V: list[tuple[float, float]], r0: tuple[float, float],
                       r1: tuple[float, float]) -> list[tuple[float, float]]:
    """clip_right_of on a list of (x, y) tuples: plain floats, because for the handful of
    vertices of a foot or a stone numpy's per-call overhead costs more than the arithmetic."""
    dx, dy = r1[0] - r0[0], r1[1] - r0[1]
    x0, y0 = r0
    s = [dx * (y - y0) - dy * (x - x0) for x, y in V]  # < 0: right of the line
    if max(s) <= 0:
        return V
    if min(s) > 0:
        return []
    out = []
    n = len(V)
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        si, sj = s[i], s[j]
        if si <= 0:
            out.append(V[i])
        if (si < 0 < sj) or (sj < 0 < si):
            t = si / (si - sj)
            (xi, yi), (xj, yj) = V[i], V[j]
            out.append((xi + t * (xj - xi), yi + t * (yj - yi)))
    return out


def half_plane_right_of(r0: np.ndarray, r1: np.ndarray, reach: float) -> Polygon:
    """The half-plane right of the directed line r0 -> r1, as a square-ish polygon that covers
    everything within `reach` of r0."""
    d = np.asarray(r1, dtype=float) - np.asarray(r0, dtype=float)
    norm = np.hypot(*d)
    if norm == 0:
        raise ValueError("a half-plane needs two distinct points")
    d = d / norm
    n = np.array([d[1], -d[0]])
    L = 2.0 * reach
    a, b = r0 - L * d, r0 + L * d
    return Polygon([a, b, b + L * n, a + L * n])


def polygons_of(geom: BaseGeometry) -> list[Polygon]:
    """The non-empty polygons making up `geom` (Polygon, MultiPolygon or collection)."""
    if geom.is_empty:
        return []
    if isinstance(geom, Polygon):
        return [geom]
    if isinstance(geom, MultiPolygon):
        return [g for g in geom.geoms if not g.is_empty]
    return [g for part in getattr(geom, "geoms", []) for g in polygons_of(part)]


def disk(center: Sequence[float], radius: float, quad_segs: int = 16) -> Polygon:
    """A polygonal disk (4 * quad_segs sides, vertices on the circle) about `center`."""
    return Polygon(np.asarray(center, dtype=float)[:2] + radius * _unit_circle(quad_segs))


@functools.lru_cache(maxsize=8)
def _unit_circle(quad_segs: int) -> np.ndarray:
    a = np.linspace(0.0, 2 * np.pi, 4 * quad_segs, endpoint=False)
    return np.column_stack((np.cos(a), np.sin(a)))


def max_distance_to_boundary(poly: Polygon, point: Sequence[float]) -> float:
    """The largest distance from `point` to a vertex of `poly` (r_max of Sec. 4.2, Fig. 6)."""
    return float(np.max(np.hypot(*(clockwise_vertices(poly) - np.asarray(point)).T)))
