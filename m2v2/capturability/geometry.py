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
import weakref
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

#: |Coordinates| below this [m] are zeros: products of a 1e-300 coordinate with another
#: length underflow into subnormals, on which GEOS's overlay errs or throws. A polygon must
#: be larger than MIN_EXTENT [m] for the same reason (its area is a product of two).
MIN_LENGTH = 1e-100
MIN_EXTENT = 1e-50

Point2 = tuple[float, float]


class PolygonError(ValueError):
    """A polygon given to m2v2 is unusable; the message names it and says why."""


# ----------------------------------------------------------------------------------------
# Argument checks: plain float tests, cheap enough for every control tick. A bad argument,
# of a wrong type too, is a ValueError naming it (one exception type for callers to catch).

def finite_float(value, name: str) -> float:
    """float(value), or ValueError naming `name` unless it is a finite real number."""
    if not isinstance(value, float):  # float and numpy's float64 go straight through
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ValueError(f"{name}: expected a finite real number, got {value!r}")  # noqa: TRY004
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
        if isinstance(value, np.ndarray):
            # tolist: plain floats at once (indexing makes numpy scalars, slow to check).
            if value.ndim != 1 or value.dtype.kind not in "fiu":
                raise TypeError
            value = value.tolist()
        n = len(value)
        coords = [finite_float(value[i], name) for i in range(n)] if n in sizes else None
    except (TypeError, ValueError, IndexError):
        coords = None
    if coords is None:
        raise ValueError(f"{name}: expected a vector of {' or '.join(map(str, sizes))} finite "
                         f"numbers, got {value!r}")
    x, y = coords[0], coords[1]
    if abs(x) > MAX_LENGTH or abs(y) > MAX_LENGTH:
        raise ValueError(f"{name}: coordinates beyond {MAX_LENGTH:g} m, got {value!r}")
    return (x if abs(x) >= MIN_LENGTH else 0.0), (y if abs(y) >= MIN_LENGTH else 0.0)


def extent_and_floor(V: Sequence[Point2]) -> tuple[float, float]:
    """(the bounding-box extent of V, the rounding floor 8 ulp of its largest |coordinate|)."""
    xs, ys = zip(*V)
    x_hi, x_lo, y_hi, y_lo = max(xs), min(xs), max(ys), min(ys)
    hi = max(x_hi, y_hi, -x_lo, -y_lo)
    return max(x_hi - x_lo, y_hi - y_lo), 8.0 * math.ulp(hi)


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
    lx, ly = W[0]
    for p in W[1:]:
        px, py = p
        if abs(px - lx) > tol or abs(py - ly) > tol:
            U.append(p)
            lx, ly = px, py
    while len(U) > 1 and abs(U[0][0] - U[-1][0]) <= tol and abs(U[0][1] - U[-1][1]) <= tol:
        U.pop()
    hypot = math.hypot
    while len(U) >= 3:
        n = len(U)
        # Clockwise and convex: every vertex is a right turn, farther than tol from the
        # line through its neighbours (else it is dropped as collinear and we look again).
        flat = None
        for i, (xa, ya), (xb, yb), (xc, yc) in zip(range(n), U[-1:] + U[:-1], U, U[1:] + U[:1]):
            ex, ey = xc - xa, yc - ya
            turn = ex * (yb - ya) - ey * (xb - xa)  # > 0: b left of a -> c, a right turn
            if abs(turn) <= tol * hypot(ex, ey):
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
    first = None
    for (_, ya), (_, yb) in zip(U, U[1:] + U[:1]):
        dy = yb - ya
        if dy != 0.0:
            if first is None:
                first = dy
            if last != 0.0 and (dy > 0) != (last > 0):
                changes += 1
            last = dy
    if first is None:
        first = 0.0
    if (first > 0) != (last > 0):
        changes += 1
    if changes != 2:
        return None
    return U


def _flush_tiny(poly: Polygon) -> Polygon:
    def flush(coords):
        return [(0.0 if abs(x) < MIN_LENGTH else x, 0.0 if abs(y) < MIN_LENGTH else y) for x, y in coords]
    return Polygon(flush(poly.exterior.coords), [flush(r.coords) for r in poly.interiors])


def as_polygon(value, name: str = "polygon") -> Polygon:
    """A valid shapely Polygon of positive area from a Polygon or an (n, 2) vertex array.

    Raises PolygonError naming `name` for another type or geometry (MultiPolygon,
    LineString...), fewer than 3 vertices, non-finite coordinates, zero area or
    self-intersection. The vertex order and start do not matter.
    """
    return checked_polygon(value, name)[0]


# Shapely 2 geometries are immutable, so a polygon checked once stays checked: callers that
# pass the same stones or foot on every call pay a dictionary look-up. Keyed by id() with a
# weak reference to tell a live object from a recycled id.
_CHECKED: dict[int, tuple[weakref.ref, tuple]] = {}
_CHECKED_SIZE = 512


def checked_polygon(value, name: str = "polygon") -> tuple[Polygon, list[Point2] | None]:
    """as_polygon plus its clockwise convex vertices (convex_clockwise), or None if it is not
    convex or has holes. A convex polygon is simple by construction, so the (costly) GEOS
    validity test runs only for non-convex ones. The vertex list is shared: do not mutate."""
    if isinstance(value, Polygon):
        hit = _CHECKED.get(id(value))
        if hit is not None and hit[0]() is value:
            return hit[1]
        result = _checked_polygon(value, name)
        if len(_CHECKED) >= _CHECKED_SIZE:
            _CHECKED.clear()
        _CHECKED[id(value)] = (weakref.ref(value), result)
        return result
    return _checked_polygon(value, name)


def checked_polygon_with_ring(poly: Polygon, ring: list[Point2], name: str = "polygon"
                              ) -> tuple[Polygon, list[Point2] | None]:
    """checked_polygon(poly, name) for a Polygon whose exterior ring, without the closing
    repeat, the caller has already read as float tuples (`ring`: _ring_tuples(poly), e.g.
    from the coordinates it read to test them for finiteness), so the ring is not read again.
    The same checks and the same result (and the same cache)."""
    hit = _CHECKED.get(id(poly))
    if hit is not None and hit[0]() is poly:
        return hit[1]
    result = _checked_polygon(poly, name, ring)
    if len(_CHECKED) >= _CHECKED_SIZE:
        _CHECKED.clear()
    _CHECKED[id(poly)] = (weakref.ref(poly), result)
    return result


def _checked_polygon(value, name: str, ring: list[Point2] | None = None) -> tuple[Polygon, list[Point2] | None]:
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
    V = _ring_tuples(poly) if ring is None else ring
    # One pass: any non-finite vertex is refused; nonzero |coordinates| below MIN_LENGTH
    # are noted (abs(x) < inf is isfinite(x): NaN fails it).
    tiny = False
    for x, y in V:
        ax, ay = abs(x), abs(y)
        if not (ax < math.inf and ay < math.inf):
            raise PolygonError(f"{name}: vertices must be finite, got {V}")
        if 0.0 < ax < MIN_LENGTH or 0.0 < ay < MIN_LENGTH:
            tiny = True
    if tiny:
        # GEOS's overlay errs (by ~1e-6 m) or throws on coordinates whose products
        # underflow; below MIN_LENGTH they are zeros.
        poly = _flush_tiny(poly)
        V = _ring_tuples(poly)
    if len(V) < 3:
        raise PolygonError(f"{name} has zero area (fewer than 3 vertices)")
    ext, floor = extent_and_floor(V)
    if floor > 8.0 * math.ulp(MAX_LENGTH):
        raise PolygonError(f"{name}: coordinates beyond {MAX_LENGTH:g} m")
    if ext < MIN_EXTENT:
        raise PolygonError(f"{name} has zero area (extent {ext:g} m < {MIN_EXTENT:g} m)")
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
    """The exterior vertices (n, 2) of `poly` in clockwise order, without the closing repeat.
    Only the type is checked: this is also used on polygons that may hold NaN."""
    return np.array(clockwise_tuples(poly))


def unbounded_ground(center: Sequence[float] = (0.0, 0.0), half_size: float = UNBOUNDED) -> list[Polygon]:
    """Allowable CoP regions for flat, unlimited ground: one square about `center`, large
    enough for whatever is asked of it (half_size [m] > 0, default 1 km); center: 2 or 3
    finite coordinates [m]."""
    cx, cy = finite_point(center, "center", (2, 3))
    h = positive_float(length(half_size, "half_size"), "half_size")
    return [shapely.box(cx - h, cy - h, cx + h, cy + h)]


def square_tuples(center: Point2, half_size: float) -> list[Point2]:
    """unbounded_ground's square as clockwise vertex tuples (no shapely object)."""
    cx, cy = center
    h = half_size
    return [(cx - h, cy - h), (cx - h, cy + h), (cx + h, cy + h), (cx + h, cy - h)]


def clockwise_tuples(poly: Polygon) -> list[tuple[float, float]]:
    """clockwise_vertices as a list of (x, y) float tuples (the fast path for small loops)."""
    if not isinstance(poly, Polygon):
        raise ValueError(f"poly: expected a Polygon, got {type(poly).__name__}")  # noqa: TRY004
    V = _ring_tuples(poly)
    n = len(V)
    twice_area = sum(V[i][0] * V[(i + 1) % n][1] - V[(i + 1) % n][0] * V[i][1] for i in range(n))
    return V[::-1] if twice_area > 0 else V


def is_convex_tuples(V: list[tuple[float, float]], tol: float = 1e-12) -> bool:
    """is_convex on a list of (x, y) tuples; tol is relative to the squared extent of V.
    Hot-path helper: V is not checked (give it checked, finite vertices)."""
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
    vertices of a foot or a stone numpy's per-call overhead costs more than the arithmetic.
    Hot-path helper: only r0 != r1 is checked (give it finite vertices and points)."""
    dx, dy = r1[0] - r0[0], r1[1] - r0[1]
    if dx == 0.0 and dy == 0.0:
        raise ValueError(f"r1: must differ from r0 to define a line, got {r1!r}")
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
    everything within `reach` [m] > 0 of r0 (r0, r1: distinct finite (2,) [m])."""
    r0 = np.array(finite_point(r0, "r0"))
    d = np.array(finite_point(r1, "r1")) - r0
    reach = positive_float(length(reach, "reach"), "reach")
    norm = np.hypot(*d)
    if norm == 0:
        raise ValueError("r1: a half-plane needs two distinct points")
    d = d / norm
    n = np.array([d[1], -d[0]])
    L = 2.0 * reach
    a, b = r0 - L * d, r0 + L * d
    return Polygon([a, b, b + L * n, a + L * n])


def polygons_of(geom: BaseGeometry) -> list[Polygon]:
    """The non-empty polygons making up `geom` (Polygon, MultiPolygon or collection)."""
    if not isinstance(geom, BaseGeometry):
        raise ValueError(f"geom: expected a shapely geometry, got {type(geom).__name__}")  # noqa: TRY004
    if geom.is_empty:
        return []
    if isinstance(geom, Polygon):
        return [geom]
    if isinstance(geom, MultiPolygon):
        return [g for g in geom.geoms if not g.is_empty]
    return [g for part in getattr(geom, "geoms", []) for g in polygons_of(part)]


def disk(center: Sequence[float], radius: float, quad_segs: int = 16) -> Polygon:
    """A polygonal disk (4 * quad_segs sides, vertices on the circle, the first at angle 0)
    of radius [m] >= 0 about `center` (2 or 3 finite coordinates [m]); quad_segs: 1..1024."""
    c = np.array(finite_point(center, "center", (2, 3)))
    radius = length(radius, "radius")
    return Polygon(c + radius * _unit_circle(int_at_least(quad_segs, "quad_segs", 1, 1024)))


@functools.lru_cache(maxsize=8)
def _unit_circle(quad_segs: int) -> np.ndarray:
    a = np.linspace(0.0, 2 * np.pi, 4 * quad_segs, endpoint=False)
    return np.column_stack((np.cos(a), np.sin(a)))


def max_distance_to_boundary(poly: Polygon, point: Sequence[float]) -> float:
    """The largest distance from `point` to a vertex of `poly` (r_max of Sec. 4.2, Fig. 6)."""
    V = np.array(_ring_tuples(checked_polygon(poly, "poly")[0]))
    return float(np.max(np.hypot(*(V - np.array(finite_point(point, "point"))).T)))
