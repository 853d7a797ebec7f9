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
    so pushes and impacts do not tilt the estimate.

    acceleration_compensation [Hz]: 0 (the default): the accelerometer is taken to measure
    gravity alone. > 0: the pelvis's own acceleration -- the rate of the leg-kinematics
    velocity estimate (input `pelvis_velocity`), low-passed at this cutoff -- is taken out of
    the accelerometer first, so what is left is gravity while the body accelerates too. The
    accelerometer goes through the same two low-passes as that acceleration (the velocity
    estimate's own, `velocity_cutoff` of the ImuEstimator, then this one), so the two cancel
    in phase. Walking, the body's accelerations (a few m/s^2 at every step, correlated with
    the vertical ones and with what the gate lets through) biased the uncompensated tilt on
    the continuous plant by 0.01 rad on average, 0.029 rad at worst, and the walk fell in 4-6
    steps; compensated and matched, the replayed tilt error is 0.0017 rad RMS (BUILD_NOTES.md,
    "Walking on flat ground"). The continuous walking scenario sets it.

    linear_tilt_error: False (the default, Mahony's): the tilt error is the measured up
    direction, a / |a|, crossed with the estimated one. True: a / g instead, linear in the
    accelerometer, so residual accelerations of zero mean leave no mean tilt; through a / |a|
    a residual whose horizontal part is correlated with its vertical one tilts the estimate
    by about -E[a_x a_z] / g^2. With the compensation's residuals of the continuous walk
    (which the 0.15 g gate also selects from unevenly, the compensation failing most where the
    accelerometer reads far from g), the replayed pitch error was +0.012 rad from 8 s on; with
    the linear error and a 0.6 g gate -0.0003 rad (BUILD_NOTES.md, "Walking on flat ground").
    """

    kp: float = 0.3
    ki: float = 0.02
    accel_gate: float = 0.15
    acceleration_compensation: float = 0.0
    linear_tilt_error: bool = False

    def validate(self, where: str = "estimator.imu") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        for name in ("kp", "ki", "accel_gate", "acceleration_compensation"):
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
    w, x, y, z = _qmul(*q, math.cos(angle / 2), s * wx, s * wy, s * wz)
    norm = math.sqrt(w * w + x * x + y * y + z * z)   # sum()'s order, without its generator
    return (w / norm, x / norm, y / norm, z / norm)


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
    q = _floats(q)
    bx, by, bz = _floats(bias_integral)
    ax, ay, az = _floats(accel)
    norm_a = math.sqrt(ax * ax + ay * ay + az * az)
    ex = ey = ez = 0.0
    if norm_a > 0 and abs(norm_a - g) < params.accel_gate * g:
        scale = g if params.linear_tilt_error else norm_a
        ux, uy, uz = ax / scale, ay / scale, az / scale               # up, measured
        w, x, y, z = q                                                 # world z in pelvis coordinates:
        vx, vy, vz = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)   # _rotation's row 2
        ex, ey, ez = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx   # up_measured x up_estimated
        bx, by, bz = bx + ex * dt, by + ey * dt, bz + ez * dt
    gx, gy, gz = _floats(gyro)
    ki, kp = params.ki, params.kp
    wx, wy, wz = gx + ki * bx, gy + ki * by, gz + ki * bz
    q_next = _integrate(q, wx + kp * ex, wy + kp * ey, wz + kp * ez, dt)
    R = _rotation(*q_next)
    w_world = [r[0] * wx + r[1] * wy + r[2] * wz for r in R]
    return np.array(q_next), np.array([bx, by, bz]), np.array(w_world)


def _floats(v) -> list[float]:
    """A vector as Python floats (an array's tolist(), one call instead of a float() each)."""
    return v.tolist() if isinstance(v, np.ndarray) else [float(c) for c in v]


def compensation_step(a_filtered: np.ndarray, v_previous: np.ndarray, v: np.ndarray, dt: float,
                      alpha: float) -> np.ndarray:
    """One tick of the body-acceleration estimate that compensation takes out of the
    accelerometer: the rate of the pelvis velocity v (3) [m/s, world] since v_previous,
    through a first-order low-pass of coefficient alpha (1 - exp(-2 pi f dt)); returns the
    filtered acceleration (3) [m/s^2, world]. The raw rate jumps wherever the leg-kinematics
    velocity does (a foot counted in at touchdown); the gate then rejected the spikes, which
    biased the tilt as much as no compensation at all (BUILD_NOTES.md)."""
    ax, ay, az = a_filtered.tolist()
    (vx, vy, vz), (px, py, pz) = v.tolist(), v_previous.tolist()
    return np.array([ax + alpha * ((vx - px) / dt - ax), ay + alpha * ((vy - py) / dt - ay),
                     az + alpha * ((vz - pz) / dt - az)])


def match_filters(filtered: np.ndarray, accel: np.ndarray, alpha_v: float, alpha: float) -> np.ndarray:
    """The accelerometer (3) [m/s^2] through two first-order low-passes in series, of
    coefficients alpha_v (the velocity estimate's) and alpha (the compensation's): `filtered`
    (6) is their last outputs, the second's last; returns the new ones. The compensation
    differences a velocity that went through the first and filters it by the second: filtered
    the same, the accelerometer and the compensation cancel in phase (unmatched, the replayed
    tilt error was 4 times as large, BUILD_NOTES.md)."""
    f = filtered.tolist()
    first = [f[i] + alpha_v * (float(accel[i]) - f[i]) for i in range(3)]
    second = [f[3 + i] + alpha * (first[i] - f[3 + i]) for i in range(3)]
    return np.array(first + second)


def compensate(accel: np.ndarray, q: np.ndarray, a_world: np.ndarray) -> np.ndarray:
    """The accelerometer's reading (3) [m/s^2, pelvis frame] less the body's own acceleration
    a_world (3) [m/s^2, world], brought into the pelvis frame by orientation q [w, x, y, z]:
    what is left is the reaction to gravity, R^T g up."""
    R = _rotation(*map(float, q))
    x, y, z = a_world.tolist()
    return np.array([float(accel[i]) - (R[0][i] * x + R[1][i] * y + R[2][i] * z) for i in range(3)])


class ImuEstimator(LeafSystem):
    """Pelvis orientation and angular velocity from the IMU (Sec. 4).

    Inputs `gyro` (3) [rad/s] and `accel` (3) [m/s^2], both in the pelvis frame; with
    `params.acceleration_compensation` > 0 also `pelvis_velocity` (3) [m/s, world], the
    pelvis velocity estimate (e.g. the state estimator's, a tick old), whose own first-order
    low-pass is at `velocity_cutoff` [Hz] (0: none; the accelerometer is matched to it).
    Outputs `pelvis_orientation` (4, world-from-pelvis quaternion [w, x, y, z]) and
    `pelvis_angular_velocity` (3) [rad/s] in world; both are discrete state updated every
    `period` s (no direct feedthrough), at `offset` [s] within the period. Starts at
    `initial_orientation`.
    """

    def __init__(self, period: float, params: ImuEstimatorParams = ImuEstimatorParams(),
                 initial_orientation=(1.0, 0.0, 0.0, 0.0), offset: float = 0.0,
                 velocity_cutoff: float = 0.0):
        super().__init__()
        self._dt = period
        self._params = params
        self._gyro = self.DeclareVectorInputPort("gyro", 3)
        self._accel = self.DeclareVectorInputPort("accel", 3)
        # Three discrete-state groups; the two outputs are state output ports (no Python).
        self._orientation = self.DeclareDiscreteState(np.asarray(initial_orientation, dtype=float))
        self._bias = self.DeclareDiscreteState(3)                 # integral of the tilt error
        self._angular_velocity = self.DeclareDiscreteState(3)     # world [rad/s]
        self._compensated = params.acceleration_compensation > 0
        if self._compensated:
            self._alpha = 1.0 - math.exp(-2 * math.pi * params.acceleration_compensation * period)
            self._alpha_v = 1.0 - math.exp(-2 * math.pi * velocity_cutoff * period) if velocity_cutoff > 0 else 1.0
            self._velocity = self.DeclareVectorInputPort("pelvis_velocity", 3)
            # The last velocity [m/s, world] and the filtered body acceleration [m/s^2, world]
            # (the robot starts standing still: both zero), and the accelerometer through the
            # velocity's low-pass then the compensation's [m/s^2, pelvis frame] (starting at
            # the reading of the upright robot at rest, so the start raises no transient).
            self._last_velocity = self.DeclareDiscreteState(3)
            self._body_acceleration = self.DeclareDiscreteState(3)
            rest = np.array(_rotation(*map(float, initial_orientation))).T @ np.array([0.0, 0.0, GRAVITY])
            self._accel_filtered = self.DeclareDiscreteState(np.concatenate([rest, rest]))
        self.DeclarePeriodicDiscreteUpdateEvent(period, offset, self._update)
        self.DeclareStateOutputPort("pelvis_orientation", self._orientation)
        self.DeclareStateOutputPort("pelvis_angular_velocity", self._angular_velocity)

    def _update(self, context, discrete_state):
        x = context.get_discrete_state()
        q = x.value(self._orientation)
        accel = self._accel.Eval(context)
        if self._compensated:
            v = self._velocity.Eval(context)
            a_body = compensation_step(x.value(self._body_acceleration), x.value(self._last_velocity), v,
                                       self._dt, self._alpha)
            filtered = match_filters(x.value(self._accel_filtered), accel, self._alpha_v, self._alpha)
            accel = compensate(filtered[3:], q, a_body)
            discrete_state.set_value(self._last_velocity, v)
            discrete_state.set_value(self._body_acceleration, a_body)
            discrete_state.set_value(self._accel_filtered, filtered)
        q, integral, w = mahony_update(q, x.value(self._bias), self._gyro.Eval(context), accel,
                                       self._dt, self._params)
        discrete_state.set_value(self._orientation, q)
        discrete_state.set_value(self._bias, integral)
        discrete_state.set_value(self._angular_velocity, w)
