"""Closed forms on small convex polygons in the ground plane, on plain floats.

The stance controller asks a handful of questions of one or two feet (4 to 8 vertices) every
tick: is a point inside, where does a segment leave, where does a line cross, what is the
polygon shrunk by a margin. shapely answers each in 7-45 us, mostly Python and GEOS call
overhead; these loops over (x, y) tuples answer in 1-10 us. Polygons are lists of (x, y)
tuples, counter-clockwise, without the closing repeat, and convex (feet and their hull).
"""

import math
from collections.abc import Sequence

import numpy as np
from shapely.geometry import Polygon

Point2 = tuple[float, float]
Vertices = list[Point2]

#: Distance [m] within which a point on an edge counts as on it (shapely's covers, which is
#: exact, would be as good; this only decides measure-zero ties).
EDGE_TOLERANCE = 1e-12


def ccw(vertices) -> Vertices:
    """The vertices of a shapely Polygon or an (n, 2) array as a counter-clockwise list of
    float tuples, without a closing repeat."""
    if isinstance(vertices, Polygon):
        V = [(float(x), float(y)) for x, y in vertices.exterior.coords[:-1]]
    else:
        V = [(float(x), float(y)) for x, y in np.asarray(vertices, dtype=float).reshape(-1, 2)]
        if len(V) > 1 and V[0] == V[-1]:
            V.pop()
    n = len(V)
    twice_area = sum(V[i][0] * V[(i + 1) % n][1] - V[(i + 1) % n][0] * V[i][1] for i in range(n))
    return V if twice_area >= 0 else V[::-1]


def convex_hull(points: Sequence[Point2]) -> Vertices:
    """Counter-clockwise convex hull (Andrew's monotone chain), collinear points dropped."""
    P = sorted(set(points))
    if len(P) <= 2:
        return list(P)

    def half(seq):
        # The chain's last two points unpacked into locals (the stance controller's hull is
        # per tick); the same cross product and test as on the indexed points.
        out: Vertices = []
        for p in seq:
            px, py = p
            while len(out) >= 2:
                (x2, y2), (x1, y1) = out[-2], out[-1]
                if not (x1 - x2) * (py - y2) - (y1 - y2) * (px - x2) <= 0:
                    break
                out.pop()
            out.append(p)
        return out
    lower, upper = half(P), half(reversed(P))
    return lower[:-1] + upper[:-1]


def covers(V: Vertices, x: float, y: float, tol: float = EDGE_TOLERANCE) -> bool:
    """Whether convex CCW V contains (x, y), boundary included."""
    n = len(V)
    for i in range(n):
        ax, ay = V[i]
        bx, by = V[(i + 1) % n]
        ex, ey = bx - ax, by - ay
        if ex * (y - ay) - ey * (x - ax) < -tol * math.hypot(ex, ey):
            return False
    return True


def shrink(V: Vertices, d: float) -> Vertices | None:
    """V shrunk by margin d [m] (each edge moved inward by d): shapely's buffer(-d) of a
    convex polygon. None if nothing is left."""
    n = len(V)
    units, normals = [], []
    for i in range(n):
        ax, ay = V[i]
        bx, by = V[(i + 1) % n]
        length = math.hypot(bx - ax, by - ay)
        ux, uy = (bx - ax) / length, (by - ay) / length
        units.append((ux, uy))
        normals.append((-uy, ux))           # inward (left of a CCW edge)
    out = []
    for i in range(n):
        # Vertex i joins edge i-1 and edge i: where their offset lines n.(p - a) = d meet.
        (nx0, ny0), (nx1, ny1) = normals[i - 1], normals[i]
        ax, ay = V[i]
        det = nx0 * ny1 - ny0 * nx1
        if abs(det) < 1e-12:                # (nearly) collinear edges: move straight in
            out.append((ax + d * nx1, ay + d * ny1))
            continue
        # Solve n0.(p - a) = d, n1.(p - a) = d for p - a.
        px = d * (ny1 - ny0) / det
        py = d * (nx0 - nx1) / det
        out.append((ax + px, ay + py))
    # Valid if no edge turned over (each kept its direction); else clip in general.
    for i in range(n):
        (x0, y0), (x1, y1) = out[i], out[(i + 1) % n]
        ux, uy = units[i]
        if (x1 - x0) * ux + (y1 - y0) * uy <= 0.0:
            return _shrink_by_clipping(V, normals, d)
    return out


def _shrink_by_clipping(V: Vertices, normals, d: float) -> Vertices | None:
    """shrink's general case: V clipped by every inward-offset edge half-plane."""
    P = list(V)
    n = len(V)
    for i in range(n):
        nx, ny = normals[i]
        ax, ay = V[i]
        s = [nx * (x - ax) + ny * (y - ay) - d for x, y in P]
        Q = []
        for k in range(len(P)):
            j = (k + 1) % len(P)
            if s[k] >= 0:
                Q.append(P[k])
            if (s[k] >= 0) != (s[j] >= 0):
                t = s[k] / (s[k] - s[j])
                Q.append((P[k][0] + t * (P[j][0] - P[k][0]), P[k][1] + t * (P[j][1] - P[k][1])))
        P = Q
        if len(P) < 3:
            return None
    hull = convex_hull(P)
    return hull if len(hull) >= 3 else None


def segment_exit(V: Vertices, inside: Point2, outside: Point2) -> Point2:
    """Where the segment from `inside` (in convex V) to `outside` leaves V (Cyrus-Beck)."""
    x0, y0 = inside
    dx, dy = outside[0] - x0, outside[1] - y0
    t_exit = 1.0
    n = len(V)
    for i in range(n):
        ax, ay = V[i]
        bx, by = V[(i + 1) % n]
        # Outward normal of a CCW edge: (ey, -ex). Leaving where it grows past the edge.
        ox, oy = by - ay, -(bx - ax)
        rate = ox * dx + oy * dy
        if rate > 0:
            t = (ox * (ax - x0) + oy * (ay - y0)) / rate
            t_exit = min(t_exit, max(t, 0.0))
    return (x0 + t_exit * dx, y0 + t_exit * dy)


def nearest_boundary_point(V: Vertices, x: float, y: float) -> Point2:
    """The point of V's boundary nearest to (x, y) (for a point outside V: of V)."""
    best, best_d2 = V[0], math.inf
    n = len(V)
    for i in range(n):
        ax, ay = V[i]
        bx, by = V[(i + 1) % n]
        ex, ey = bx - ax, by - ay
        e2 = ex * ex + ey * ey
        t = 0.0 if e2 == 0 else min(1.0, max(0.0, ((x - ax) * ex + (y - ay) * ey) / e2))
        px, py = ax + t * ex, ay + t * ey
        d2 = (px - x) ** 2 + (py - y) ** 2
        if d2 < best_d2:
            best, best_d2 = (px, py), d2
    return best


def line_chord(V: Vertices, base: Point2, direction: Point2) -> tuple[float, float] | None:
    """The parameters (s_min, s_max) where the line base + s * direction is inside convex V,
    or None if the line misses V."""
    bx0, by0 = base
    dx, dy = direction
    lo, hi = -math.inf, math.inf
    n = len(V)
    for i in range(n):
        ax, ay = V[i]
        bx, by = V[(i + 1) % n]
        ox, oy = by - ay, -(bx - ax)             # outward normal
        rate = ox * dx + oy * dy
        gap = ox * (ax - bx0) + oy * (ay - by0)  # inside where rate * s <= gap
        if abs(rate) < 1e-15 * math.hypot(ox, oy):
            if gap < -EDGE_TOLERANCE * math.hypot(ox, oy):
                return None                      # parallel and outside this edge
            continue
        s = gap / rate
        if rate > 0:
            hi = min(hi, s)
        else:
            lo = max(lo, s)
    if lo > hi + EDGE_TOLERANCE:
        return None
    return lo, max(lo, hi)


def nearest_vertex_to_line(V: Vertices, base: Point2, normal: Point2) -> Point2:
    """The vertex of V closest to the line through `base` with unit `normal`."""
    return min(V, key=lambda v: abs((v[0] - base[0]) * normal[0] + (v[1] - base[1]) * normal[1]))


def geos_convex_hull(points: Sequence[Point2]) -> Vertices:
    """The convex hull as shapely (GEOS) returns it for these points, to the bit: the same
    vertices, clockwise, starting at the lowest (then leftmost) one; collinear points dropped.
    Polygon(geos_convex_hull(P)) equals shapely's hull of P's polygons coordinate for
    coordinate, so everything computed from it downstream is unchanged."""
    H = convex_hull(points)[::-1]
    if len(H) < 3:
        return H
    k = min(range(len(H)), key=lambda i: (H[i][1], H[i][0]))
    return H[k:] + H[:k]


def geos_centroid(V: Vertices) -> Point2:
    """The area centroid of the simple polygon with ring V (without the closing repeat, in
    the order shapely stores it), computed as GEOS's Centroid does (triangles fanned from
    the first vertex, the vertex sums divided by 3 at the end): shapely's .centroid to the
    bit, without building the polygon. V must have positive area."""
    n = len(V)
    bx, by = V[0]
    twice_area = 0.0
    for i in range(n):
        (x1, y1), (x2, y2) = V[i], V[(i + 1) % n]
        twice_area += x1 * y2 - x2 * y1
    # GEOS weighs the triangles by their area with the sign that makes a clockwise ring's
    # area positive.
    sign = 1.0 if twice_area < 0 else -1.0
    cx = cy = a2 = 0.0
    for i in range(n):
        (x1, y1), (x2, y2) = V[i], V[(i + 1) % n]
        area = (x1 - bx) * (y2 - by) - (x2 - bx) * (y1 - by)
        cx += sign * area * (bx + x1 + x2)
        cy += sign * area * (by + y1 + y2)
        a2 += sign * area
    return cx / 3 / a2, cy / 3 / a2
