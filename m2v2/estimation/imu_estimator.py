"""Pelvis orientation from the IMU (Sec. 4, Sec. 6.4): a complementary (Mahony) filter.

The gyro is integrated; the accelerometer's gravity direction pulls roll and pitch back
(a proportional and an integral term, so a constant gyro bias leaves no tilt error). Yaw is
unobservable from gravity and drifts with the gyro's z bias, as on the real robot.
"""


import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import LeafSystem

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


# Plain floats throughout: on 3- and 4-vectors numpy's per-call overhead (np.cross alone ~25 us)
# cost ~40x the arithmetic, and this runs every tick.
def quaternion_multiply(a, b) -> np.ndarray:
    """Hamilton product of quaternions [w, x, y, z]."""
    return np.array(_qmul(*map(float, a), *map(float, b)))


def _qmul(aw, ax, ay, az, bw, bx, by, bz):
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + bw * ax + ay * bz - az * by,
            aw * by + bw * ay + az * bx - ax * bz,
            aw * bz + bw * az + ax * by - ay * bx)


def quaternion_to_rotation(q) -> np.ndarray:
    """Rotation matrix (3, 3) of unit quaternion q = [w, x, y, z]."""
    return np.array(_rotation(*map(float, q)))


def _rotation(w, x, y, z):
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
            (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
            (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def _integrate(q, wx, wy, wz, dt):
    rate = math.sqrt(wx * wx + wy * wy + wz * wz)
    angle = rate * dt
    if angle < 1e-12:
        return q
    s = math.sin(angle / 2) / rate
    out = _qmul(*q, math.cos(angle / 2), s * wx, s * wy, s * wz)
    norm = math.sqrt(sum(c * c for c in out))
    return tuple(c / norm for c in out)


def integrate_body_rate(q: np.ndarray, w_body: np.ndarray, dt: float) -> np.ndarray:
    """Advances orientation q (world from body, [w, x, y, z]) by body rate w_body [rad/s] for dt."""
    out = _integrate(tuple(map(float, q)), *map(float, w_body), dt)
    return np.array(out)


def mahony_update(q: np.ndarray, bias_integral: np.ndarray, gyro: np.ndarray, accel: np.ndarray,
                  dt: float, params: ImuEstimatorParams, g: float = GRAVITY
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One complementary-filter step.

    q: world-from-pelvis quaternion [w, x, y, z]; bias_integral (3): integral of the tilt error;
    gyro [rad/s] and accel (proper acceleration, m/s^2) in the pelvis frame.
    Returns (q_next, bias_integral_next, angular velocity in world [rad/s]).
    """
    q = tuple(map(float, q))
    bx, by, bz = map(float, bias_integral)
    ax, ay, az = map(float, accel)
    norm_a = math.sqrt(ax * ax + ay * ay + az * az)
    ex = ey = ez = 0.0
    if norm_a > 0 and abs(norm_a - g) < params.accel_gate * g:
        ux, uy, uz = ax / norm_a, ay / norm_a, az / norm_a            # up, measured
        vx, vy, vz = _rotation(*q)[2]                                  # world z in pelvis coordinates
        ex, ey, ez = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx   # up_measured x up_estimated
        bx, by, bz = bx + ex * dt, by + ey * dt, bz + ez * dt
    gx, gy, gz = map(float, gyro)
    ki, kp = params.ki, params.kp
    wx, wy, wz = gx + ki * bx, gy + ki * by, gz + ki * bz
    q_next = _integrate(q, wx + kp * ex, wy + kp * ey, wz + kp * ez, dt)
    R = _rotation(*q_next)
    w_world = [r[0] * wx + r[1] * wy + r[2] * wz for r in R]
    return np.array(q_next), np.array([bx, by, bz]), np.array(w_world)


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
        self._gyro = self.DeclareVectorInputPort("gyro", 3)
        self._accel = self.DeclareVectorInputPort("accel", 3)
        # Three discrete-state groups; the two outputs are state output ports (no Python).
        self._orientation = self.DeclareDiscreteState(np.asarray(initial_orientation, dtype=float))
        self._bias = self.DeclareDiscreteState(3)                 # integral of the tilt error
        self._angular_velocity = self.DeclareDiscreteState(3)     # world [rad/s]
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("pelvis_orientation", self._orientation)
        self.DeclareStateOutputPort("pelvis_angular_velocity", self._angular_velocity)

    def _update(self, context, discrete_state):
        x = context.get_discrete_state()
        q, integral, w = mahony_update(x.value(self._orientation), x.value(self._bias),
                                       self._gyro.Eval(context), self._accel.Eval(context),
                                       self._dt, self._params)
        discrete_state.set_value(self._orientation, q)
        discrete_state.set_value(self._bias, integral)
        discrete_state.set_value(self._angular_velocity, w)
