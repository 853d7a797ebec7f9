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


def _accelerating_upright_pelvis(params: ImuEstimatorParams, a: float = 2.0, seconds: float = 5.0) -> float:
    """The tilt [rad] the filter reports after `seconds` of an upright, not rotating pelvis
    accelerating forward at `a` [m/s^2] from rest: the accelerometer reads (a, 0, g), and the
    velocity input (when compensating) is the true a t."""
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource, Integrator

    b = DiagramBuilder()
    est = b.AddSystem(ImuEstimator(0.001, params, velocity_cutoff=25.0))
    b.Connect(b.AddSystem(ConstantVectorSource(np.zeros(3))).get_output_port(), est.GetInputPort("gyro"))
    b.Connect(b.AddSystem(ConstantVectorSource(np.array([a, 0.0, 9.81]))).get_output_port(),
              est.GetInputPort("accel"))
    if est.HasInputPort("pelvis_velocity"):
        velocity = b.AddSystem(Integrator(3))
        b.Connect(b.AddSystem(ConstantVectorSource(np.array([a, 0.0, 0.0]))).get_output_port(),
                  velocity.get_input_port())
        b.Connect(velocity.get_output_port(), est.GetInputPort("pelvis_velocity"))
    diagram = b.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(seconds)
    q = est.GetOutputPort("pelvis_orientation").Eval(est.GetMyContextFromRoot(simulator.get_context()))
    return _tilt(q, np.eye(3))


def test_compensation_keeps_the_tilt_while_the_body_accelerates():
    """2 m/s^2 forward for 5 s passes the 0.15 g gate (|a| = 10.01 m/s^2): taken for gravity,
    it tilts the estimate toward atan(2 / 9.81) = 0.2 rad; with the body's acceleration (the
    rate of its velocity) taken out first, the estimate stays upright."""
    assert _accelerating_upright_pelvis(ImuEstimatorParams()) > 0.1
    assert _accelerating_upright_pelvis(ImuEstimatorParams(acceleration_compensation=25.0)) < 2e-3


def test_the_velocity_input_exists_only_when_compensating():
    assert not ImuEstimator(0.001).HasInputPort("pelvis_velocity")
    est = ImuEstimator(0.001, ImuEstimatorParams(acceleration_compensation=25.0), velocity_cutoff=25.0)
    assert est.HasInputPort("pelvis_velocity")
    assert not est.HasAnyDirectFeedthrough()


def test_matched_filters_are_two_first_order_lags_in_series():
    from m2v2.estimation.imu_estimator import match_filters

    accel = np.array([1.0, -2.0, 9.81])
    assert match_filters(np.zeros(6), accel, 1.0, 1.0) == pytest.approx(np.concatenate([accel, accel]))
    out = match_filters(np.zeros(6), accel, 0.5, 0.2)
    assert out == pytest.approx(np.concatenate([0.5 * accel, 0.2 * 0.5 * accel]))


def test_a_linear_tilt_error_is_not_biased_by_correlated_residuals():
    """Held upright, the accelerometer alternating between (h, 0, g + d) and (-h, 0, g - d)
    (residuals of zero mean, the horizontal one correlated with the vertical one, inside the
    gate): through a / |a| the filter settles tilted by about h d / g^2 = 0.021 rad; through
    a / g (linear_tilt_error) it stays upright."""
    from m2v2.estimation.imu_estimator import mahony_update

    def settled_tilt(params: ImuEstimatorParams) -> float:
        q, integral, h, d = np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3), 2.0, 1.0
        for k in range(40_000):
            s = 1.0 if k % 2 else -1.0
            q, integral, _ = mahony_update(q, integral, np.zeros(3), np.array([s * h, 0.0, 9.81 + s * d]),
                                           0.001, params)
        return _tilt(q, np.eye(3))

    assert settled_tilt(ImuEstimatorParams(kp=1.0, ki=0.2)) > 0.015
    assert settled_tilt(ImuEstimatorParams(kp=1.0, ki=0.2, linear_tilt_error=True)) < 2e-3
