"""Ground-plane polygon helpers (shapely 2): validation, orientation, half-planes.

Conventions: points are length-2 numpy arrays [x, y] in metres in the world ground plane;
polygons are shapely Polygons. "Right of the directed line r0 -> r1" is the side the
clockwise normal (d_y, -d_x) of the direction d = r1 - r0 points to.
"""

import functools
from collections.abc import Iterable, Sequence

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

#: Half-size [m] of the square that stands in for "unbounded ground".
UNBOUNDED = 1.0e3


class PolygonError(ValueError):
    """A polygon given to m2v2 is unusable; the message names it and says why."""


def as_polygon(value, name: str = "polygon") -> Polygon:
    """A valid shapely Polygon of positive area from a Polygon or an (n, 2) vertex array.

    Raises PolygonError naming `name` for fewer than 3 vertices, non-finite coordinates,
    zero area or self-intersection. The vertex order and start do not matter.
    """
    if isinstance(value, Polygon):
        poly = value
    else:
        pts = np.asarray(value, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 3:
            raise PolygonError(f"{name}: need an (n >= 3, 2) array of vertices, got shape {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise PolygonError(f"{name}: vertices must be finite, got {pts.tolist()}")
        poly = Polygon(pts)
    if poly.is_empty or not np.all(np.isfinite(np.asarray(poly.exterior.coords))):
        raise PolygonError(f"{name}: empty or non-finite polygon")
    if poly.convex_hull.area <= 1e-12:  # collinear or coincident vertices
        raise PolygonError(f"{name} has zero area")
    if not poly.is_valid:
        raise PolygonError(f"{name} is not a valid polygon ({shapely.is_valid_reason(poly)}), "
                           f"e.g. it intersects itself")
    if poly.area <= 1e-12:
        raise PolygonError(f"{name} has zero area")
    return poly


def as_polygons(values: Iterable, name: str = "polygons") -> list[Polygon]:
    """as_polygon for each element, named `name[i]`."""
    return [as_polygon(v, f"{name}[{i}]") for i, v in enumerate(values)]


def clockwise_vertices(poly: Polygon) -> np.ndarray:
    """The exterior vertices (n, 2) of `poly` in clockwise order, without the closing repeat."""
    return np.array(clockwise_tuples(poly))


def unbounded_ground(center: Sequence[float] = (0.0, 0.0), half_size: float = UNBOUNDED) -> list[Polygon]:
    """Allowable CoP regions for flat, unlimited ground: one square about `center`, large
    enough for whatever is asked of it (half_size [m], default 1 km)."""
    cx, cy = center
    h = half_size
    return [shapely.box(cx - h, cy - h, cx + h, cy + h)]


def clockwise_tuples(poly: Polygon) -> list[tuple[float, float]]:
    """clockwise_vertices as a list of (x, y) float tuples (the fast path for small loops)."""
    V = [tuple(v) for v in shapely.get_coordinates(poly.exterior).tolist()[:-1]]
    n = len(V)
    twice_area = sum(V[i][0] * V[(i + 1) % n][1] - V[(i + 1) % n][0] * V[i][1] for i in range(n))
    return V[::-1] if twice_area > 0 else V


def is_convex_tuples(V: list[tuple[float, float]], tol: float = 1e-12) -> bool:
    """is_convex on a list of (x, y) tuples."""
    n = len(V)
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
