"""Planar angles shared by the controllers and the estimator: one definition of each."""

import math

import numpy as np


def wrap_angle(a: float) -> float:
    """`a` [rad] wrapped to (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


def yaw_of(R: np.ndarray) -> float:
    """The heading [rad] of rotation R (3, 3) (world from body): the yaw of its x axis, which
    pitching onto toe or heel leaves unchanged."""
    return math.atan2(float(R[1, 0]), float(R[0, 0]))
