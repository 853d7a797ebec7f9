import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pydrake.math import RollPitchYaw, RotationMatrix

from m2v2.angles import wrap_angle, yaw_of


@given(st.floats(-50.0, 50.0))
def test_wrap_angle_is_the_same_direction_within_pi(a):
    w = wrap_angle(a)
    assert -math.pi <= w <= math.pi
    assert (math.cos(w), math.sin(w)) == pytest.approx((math.cos(a), math.sin(a)), abs=1e-9)


def test_wrap_angle_by_hand():
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-0.25) == pytest.approx(-0.25)


@given(st.floats(-3.1, 3.1), st.floats(-1.2, 1.2), st.floats(-0.3, 0.3))
def test_yaw_of_is_drakes_yaw_whatever_the_pitch_and_a_small_roll(yaw, pitch, roll):
    """Drake's RollPitchYaw yaw is atan2(R10, R00): the heading of the body's x axis, which
    a pitch (onto the toe or heel) does not change."""
    R = RotationMatrix(RollPitchYaw(roll, pitch, yaw)).matrix()
    assert yaw_of(R) == pytest.approx(yaw, abs=1e-9)
    assert yaw_of(np.eye(3)) == 0.0
