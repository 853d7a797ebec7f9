"""ImuEstimator through its ports, and its numerics."""

import math

import numpy as np
import pytest
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.systems.analysis import Simulator

from m2v2.estimation.imu_estimator import ImuEstimator, ImuEstimatorParams, integrate_body_rate, quaternion_to_rotation


def _tilt(q_est: np.ndarray, R_true: np.ndarray) -> float:
    z_est = quaternion_to_rotation(q_est)[:, 2]
    return math.acos(np.clip(z_est @ R_true[:, 2], -1, 1))


def test_quaternion_helpers_agree_with_drake():
    rpy = RollPitchYaw(0.1, -0.2, 0.3)
    q = rpy.ToQuaternion()
    q_wxyz = np.array([q.w(), q.x(), q.y(), q.z()])
    assert np.allclose(quaternion_to_rotation(q_wxyz), rpy.ToRotationMatrix().matrix())
    # A body rate about body x for 1 s rotates by that angle about the body's x-axis.
    q1 = integrate_body_rate(q_wxyz, np.array([0.5, 0, 0]), 1.0)
    expected = rpy.ToRotationMatrix() @ RotationMatrix.MakeXRotation(0.5)
    assert np.allclose(quaternion_to_rotation(q1), expected.matrix(), atol=1e-12)


def test_converges_to_the_gravity_direction_and_removes_gyro_bias():
    """Held still, tilted 0.05 rad in roll, started upright, with a gyro bias: the estimate
    must converge to the true tilt (the integral term absorbs the bias)."""
    period = 0.001
    est = ImuEstimator(period, ImuEstimatorParams(kp=1.0, ki=0.2))
    context = est.CreateDefaultContext()
    R = RotationMatrix.MakeXRotation(0.05).matrix()
    bias = np.array([0.003, -0.002, 0.0])
    est.GetInputPort("gyro").FixValue(context, bias)
    est.GetInputPort("accel").FixValue(context, R.T @ np.array([0, 0, 9.81]))
    simulator = Simulator(est, context)
    q = est.GetOutputPort("pelvis_orientation").Eval(context)
    assert _tilt(q, R) == pytest.approx(0.05, abs=1e-6)
    simulator.AdvanceTo(40.0)
    q = est.GetOutputPort("pelvis_orientation").Eval(simulator.get_context())
    assert _tilt(q, R) < 1e-3
    w = est.GetOutputPort("pelvis_angular_velocity").Eval(simulator.get_context())
    assert np.linalg.norm(w[:2]) < 2e-4  # bias removed from roll and pitch rates


def test_ignores_the_accelerometer_while_it_does_not_measure_gravity():
    """During a push the accelerometer reads far from 1 g: it must not tilt the estimate."""
    est = ImuEstimator(0.001)
    context = est.CreateDefaultContext()
    est.GetInputPort("gyro").FixValue(context, np.zeros(3))
    est.GetInputPort("accel").FixValue(context, np.array([7.0, 0.0, 9.81]))  # 7 m/s^2 shove
    simulator = Simulator(est, context)
    simulator.AdvanceTo(1.0)
    q = est.GetOutputPort("pelvis_orientation").Eval(simulator.get_context())
    assert _tilt(q, np.eye(3)) < 1e-9


def test_outputs_have_no_direct_feedthrough():
    assert not ImuEstimator(0.001).HasAnyDirectFeedthrough()
