"""N-step capturability of the 3D-LIPM with finite-sized foot (Part 1, restated in Sec. 6.2).

Idealised capture radii about the stance foot's contact reference point, and N-step capture
regions built like the 1-step one (Algorithm 1) but offset by d_{N-1} instead of r_max.
"""

import math

import numpy as np
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from m2v2.capturability.capture_region import capture_polygons, capture_region
from m2v2.capturability.geometry import int_at_least, length, nonnegative_float, positive_float


def step_ratio(omega0: float, step_time: float) -> float:
    """The geometric ratio exp(-omega0 dt_s) by which each extra step's gain shrinks (Sec. 6.2,
    with the erratum: omega0 = sqrt(g / z0), not its inverse). omega0 [1/s] > 0, dt_s [s] >= 0."""
    return math.exp(-positive_float(omega0, "omega0") * nonnegative_float(step_time, "step_time"))


def capture_radius(n: int, r_max: float, l_max: float, omega0: float, step_time: float) -> float:
    """d_N [m]: an ICP within d_N of the stance foot's reference point is N-step capturable.

    d_0 = r_max; d_N = (d_{N-1} + l_max - r_max) e + r_max with e = exp(-omega0 dt_s) (Part 1).
    With u_N = d_N - r_max this is u_N = (u_{N-1} + l_max) e, u_0 = 0, a geometric series:
        d_N = r_max + l_max (e + e^2 + ... + e^N) = r_max + l_max e (1 - e^N) / (1 - e),
    and d_N = r_max + l_max N when e = 1 (dt_s = 0). The ratio (1 - e^N) / (1 - e) is taken
    as expm1(-N x) / expm1(-x), x = omega0 dt_s, which stays accurate as e -> 1.
    n: int >= 0; r_max, l_max [m] >= 0; omega0 [1/s] > 0; step_time [s] >= 0.
    """
    n = int_at_least(n, "n", 0)
    r_max = length(r_max, "r_max")
    l_max = length(l_max, "l_max")
    x = positive_float(omega0, "omega0") * nonnegative_float(step_time, "step_time")
    if n == 0:
        return r_max
    if x == 0.0:
        return r_max + l_max * n
    return r_max + l_max * math.exp(-x) * (math.expm1(-n * x) / math.expm1(-x))


def capture_radius_infinite(r_max: float, l_max: float, omega0: float, step_time: float) -> float:
    """d_infinity [m] = r_max + l_max e / (1 - e), e = exp(-omega0 dt_s): the limit of d_N
    (d_N = r_max + l_max (e + ... + e^N)), the edge of the viable-capture basin; inf when
    dt_s = 0."""
    r_max = length(r_max, "r_max")
    l_max = length(l_max, "l_max")
    x = positive_float(omega0, "omega0") * nonnegative_float(step_time, "step_time")
    if x == 0.0:
        return math.inf if l_max > 0 else r_max
    return r_max + l_max * math.exp(-x) / -math.expm1(-x)


def n_step_capture_region(n: int, S: Polygon, icp: np.ndarray, A: list[Polygon],
                          time_to_step: float, omega0: float, r_max: float, l_max: float,
                          step_time: float, reference_point: np.ndarray,
                          quad_segs: int = 8) -> BaseGeometry:
    """Where to place the next contact reference point so the robot is N-step capturable.

    The first step must land where the ICP at the step time is within d_{N-1} of the new
    reference point: Algorithm 1's C_P offset by d_{N-1} (d_0 = r_max gives the 1-step
    region exactly), intersected with the l_max disk about `reference_point`. n: int >= 1;
    the other arguments as capture_polygons, capture_radius and capture_region (each
    checked there, ValueError naming it).
    """
    n = int_at_least(n, "n", 1)
    offset = capture_radius(n - 1, r_max, l_max, omega0, step_time)
    cp = capture_polygons(S, icp, A, time_to_step, omega0, r_max, l_max)
    return capture_region(cp, reference_point, quad_segs, offset=offset)
