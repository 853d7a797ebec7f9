"""N-step capturability of the 3D-LIPM with finite-sized foot (Part 1, restated in Sec. 6.2).

Idealised capture radii about the stance foot's contact reference point, and N-step capture
regions built like the 1-step one (Algorithm 1) but offset by d_{N-1} instead of r_max.
"""

import math

import numpy as np
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from m2v2.capturability.capture_region import capture_polygons, capture_region


def step_ratio(omega0: float, step_time: float) -> float:
    """The geometric ratio exp(-omega0 dt_s) by which each extra step's gain shrinks (Sec. 6.2,
    with the erratum: omega0 = sqrt(g / z0), not its inverse)."""
    return math.exp(-omega0 * step_time)


def capture_radius(n: int, r_max: float, l_max: float, omega0: float, step_time: float) -> float:
    """d_N [m]: an ICP within d_N of the stance foot's reference point is N-step capturable.

    d_0 = r_max; d_N = (d_{N-1} + l_max - r_max) exp(-omega0 dt_s) + r_max (Part 1). n >= 0.
    """
    if n < 0:
        raise ValueError(f"number of steps must be >= 0, got {n}")
    ratio = step_ratio(omega0, step_time)
    d = r_max
    for _ in range(n):
        d = (d + l_max - r_max) * ratio + r_max
    return d


def capture_radius_infinite(r_max: float, l_max: float, omega0: float, step_time: float) -> float:
    """d_infinity [m] = r_max + l_max e / (1 - e), e = exp(-omega0 dt_s): the limit of d_N
    (d_N = r_max + l_max (e + ... + e^N)), the edge of the viable-capture basin."""
    e = step_ratio(omega0, step_time)
    return r_max + l_max * e / (1.0 - e) if e < 1 else math.inf


def n_step_capture_region(n: int, S: Polygon, icp: np.ndarray, A: list[Polygon],
                          time_to_step: float, omega0: float, r_max: float, l_max: float,
                          step_time: float, reference_point: np.ndarray,
                          quad_segs: int = 8) -> BaseGeometry:
    """Where to place the next contact reference point so the robot is N-step capturable.

    The first step must land where the ICP at the step time is within d_{N-1} of the new
    reference point: Algorithm 1's C_P offset by d_{N-1} (d_0 = r_max gives the 1-step
    region exactly), intersected with the l_max disk about `reference_point`. n >= 1.
    """
    if n < 1:
        raise ValueError(f"an N-step capture region needs N >= 1, got {n}")
    cp = capture_polygons(S, icp, A, time_to_step, omega0, r_max, l_max)
    return capture_region(cp, reference_point, quad_segs,
                          offset=capture_radius(n - 1, r_max, l_max, omega0, step_time))
