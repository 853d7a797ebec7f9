"""Pelvis orientation from the IMU (Sec. 4, Sec. 6.4): a complementary (Mahony) filter.

The gyro is integrated; the accelerometer's gravity direction pulls roll and pitch back
(a proportional and an integral term, so a constant gyro bias leaves no tilt error). Yaw is
unobservable from gravity and drifts with the gyro's z bias, as on the real robot.
"""


import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from m2v2 import params as check
from m2v2.model import GRAVITY



@dataclass
class ImuEstimatorParams:
    """kp [rad/s]: tilt correction gain (1/kp is the time constant of trusting gravity);
    ki [1/s^2]: integral (bias) gain; accel_gate: correct only while | |a| - g | < gate * g,
    so pushes and impacts do not tilt the estimate."""

    kp: float = 0.3
    ki: float = 0.02
    accel_gate: float = 0.15

    def validate(self, where: str = "estimator.imu") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        for name in ("kp", "ki", "accel_gate"):
            check.nonnegative(where, name, getattr(self, name))


def quaternion_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions [w, x, y, z]."""
    aw, av = a[0], a[1:]
    bw, bv = b[0], b[1:]
    return np.concatenate([[aw * bw - av @ bv], aw * bv + bw * av + np.cross(av, bv)])


def quaternion_to_rotation(q: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of unit quaternion q = [w, x, y, z]."""
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def integrate_body_rate(q: np.ndarray, w_body: np.ndarray, dt: float) -> np.ndarray:
    """Advances orientation q (world from body, [w, x, y, z]) by body rate w_body [rad/s] for dt."""
    angle = float(np.linalg.norm(w_body)) * dt
    if angle < 1e-12:
        return q
    axis = w_body / np.linalg.norm(w_body)
    dq = np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])
    out = quaternion_multiply(q, dq)
    return out / np.linalg.norm(out)


def mahony_update(q: np.ndarray, bias_integral: np.ndarray, gyro: np.ndarray, accel: np.ndarray,
                  dt: float, params: ImuEstimatorParams, g: float = GRAVITY
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One complementary-filter step.

    q: world-from-pelvis quaternion [w, x, y, z]; bias_integral (3): integral of the tilt error;
    gyro [rad/s] and accel (proper acceleration, m/s^2) in the pelvis frame.
    Returns (q_next, bias_integral_next, angular velocity in world [rad/s]).
    """
    norm_a = float(np.linalg.norm(accel))
    error = np.zeros(3)
    if norm_a > 0 and abs(norm_a - g) < params.accel_gate * g:
        up_measured = accel / norm_a
        up_estimated = quaternion_to_rotation(q)[2, :]  # world z in pelvis coordinates
        error = np.cross(up_measured, up_estimated)
        bias_integral = bias_integral + error * dt
    w_body = gyro + params.ki * bias_integral
    q_next = integrate_body_rate(q, w_body + params.kp * error, dt)
    return q_next, bias_integral, quaternion_to_rotation(q_next) @ w_body


class ImuEstimator(LeafSystem):
    """Pelvis orientation and angular velocity from the IMU (Sec. 4).

    Inputs `gyro` (3) [rad/s] and `accel` (3) [m/s^2], both in the pelvis frame.
    Outputs `pelvis_orientation` (4, world-from-pelvis quaternion [w, x, y, z]) and
    `pelvis_angular_velocity` (3) [rad/s] in world; both are discrete state updated every
    `period` s (no direct feedthrough). Starts at `initial_orientation`.
    """

    def __init__(self, period: float, params: ImuEstimatorParams = ImuEstimatorParams(),
                 initial_orientation=(1.0, 0.0, 0.0, 0.0)):
        super().__init__()
        self._dt = period
        self._params = params
        self.DeclareVectorInputPort("gyro", 3)
        self.DeclareVectorInputPort("accel", 3)
        x0 = np.concatenate([initial_orientation, np.zeros(3), np.zeros(3)])
        self._state = self.DeclareDiscreteState(x0)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareVectorOutputPort("pelvis_orientation", 4, self._orientation,
                                     prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("pelvis_angular_velocity", 3, self._angular_velocity,
                                     prerequisites_of_calc={self.xd_ticket()})

    def _update(self, context, discrete_state):
        x = context.get_discrete_state(self._state).value()
        q, integral, w = mahony_update(x[:4], x[4:7], self.get_input_port(0).Eval(context),
                                       self.get_input_port(1).Eval(context), self._dt, self._params)
        discrete_state.set_value(self._state, np.concatenate([q, integral, w]))

    def _orientation(self, context, output: BasicVector):
        output.SetFromVector(context.get_discrete_state(self._state).value()[:4])

    def _angular_velocity(self, context, output: BasicVector):
        output.SetFromVector(context.get_discrete_state(self._state).value()[7:10])
