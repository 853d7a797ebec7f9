"""Swing sub-controller (Sec. 4.4, Fig. 8): realtime Cartesian trajectory toward a moving
step target, damped least-squares IK, inverse dynamics plus joint PD, and W_comp.

Numerics first (trajectory generator, height profile, orientation interpolation, DLS IK,
the swing leg's wrench on the body), then the SwingController LeafSystem.
"""

import math
import struct
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex, JacobianWrtVariable, MultibodyForces
from pydrake.systems.framework import LeafSystem

from m2v2 import params as check
from m2v2.control.gait import SwingMode
from m2v2.model import (
    FOOT_BODIES,
    GRAVITY,
    LEG_JOINTS,
    MOMENT_ARMS,
    NUM_JOINTS,
    PELVIS,
    SEA_MAX_FORCE,
    SOLE_DEPTH,
    Side,
    joint_position_indices,
    joint_velocity_indices,
)

_KV = JacobianWrtVariable.kV   # (the enum's attribute looked up once, not per Jacobian)


# ------------------------------------------------------------ trajectory generator
def bang_zero_bang_step(p: np.ndarray, v: np.ndarray, target: np.ndarray, dt: float,
                        a_max: float, v_max: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One tick of the horizontal trajectory generator (Sec. 4.4): maximum acceleration toward
    the target, cruise at v_max, maximum deceleration to stop on it; the target may move.

    p, v (2,) [m, m/s]: the reference's position and velocity; returns (p, v, a) after dt.
    The speed along the line to the target never exceeds sqrt(2 a_max d) (what can still be
    stopped in the remaining distance d), so the reference does not overshoot a still target.
    """
    x, y, nvx, nvy, ax, ay = _bang_zero_bang_step(float(p[0]), float(p[1]), float(v[0]), float(v[1]),
                                                  float(target[0]), float(target[1]), dt, a_max, v_max)
    return np.array([x, y]), np.array([nvx, nvy]), np.array([ax, ay])


def _bang_zero_bang_step(px: float, py: float, vx: float, vy: float, tx: float, ty: float, dt: float,
                         a_max: float, v_max: float) -> tuple[float, float, float, float, float, float]:
    """bang_zero_bang_step on floats: (p_x, p_y, v_x, v_y, a_x, a_y) after dt."""
    # On floats: numpy's per-call overhead on 2-vectors cost more than the arithmetic. Each
    # norm is sqrt(x x + y y), numpy's 2-norm, so the results are numpy's to the bit.
    gx, gy = tx - px, ty - py
    d = math.sqrt(gx * gx + gy * gy)
    if d < 1e-9 and math.sqrt(vx * vx + vy * vy) < a_max * dt:
        return tx, ty, 0.0, 0.0, -vx / dt, -vy / dt
    ux, uy = (gx / d, gy / d) if d > 1e-12 else (0.0, 0.0)
    speed = min(v_max, math.sqrt(2.0 * a_max * d))
    ax, ay = (speed * ux - vx) / dt, (speed * uy - vy) / dt
    norm = math.sqrt(ax * ax + ay * ay)
    if norm > a_max:
        scale = a_max / norm
        ax, ay = ax * scale, ay * scale
    nvx, nvy = vx + ax * dt, vy + ay * dt
    npx, npy = px + 0.5 * (vx + nvx) * dt, py + 0.5 * (vy + nvy) * dt
    # Do not step past a target we are already at (discrete-time overshoot guard).
    rx, ry = tx - npx, ty - npy
    if rx * ux + ry * uy < 0 and math.sqrt(rx * rx + ry * ry) < math.sqrt(nvx * nvx + nvy * nvy) * dt:
        return tx, ty, 0.0, 0.0, ax, ay
    return npx, npy, nvx, nvy, ax, ay


def _rest_to_rest_time(d: float, u: float, a: float, v_max: float) -> float:
    """The time [s] to come to rest `d` [m] ahead, starting at speed `u` [m/s] toward it
    (negative: away), at acceleration a and speed v_max: brake first when moving away, then
    the triangle or trapezoid profile. Moving faster than it can stop in d (a tick past its
    braking curve), it brakes until it gets there, where bang_zero_bang_step usually stops its
    reference; riding just above the curve, the reference may instead pass the target and
    come back, up to ~70 ms later (tests/control/test_swing_controller.py)."""
    t = 0.0
    if u < 0.0:
        t, d, u = -u / a, d + u * u / (2.0 * a), 0.0
    if u * u > 2.0 * a * d:
        return t + (u - math.sqrt(u * u - 2.0 * a * d)) / a
    if u > v_max:   # faster than the limit (just lowered): down to it first
        t, d, u = t + (u - v_max) / a, d - (u * u - v_max * v_max) / (2.0 * a), v_max
    peak = math.sqrt(0.5 * u * u + a * d)   # the triangle profile's top speed
    if peak <= v_max:
        return t + (2.0 * peak - u) / a
    cruise = max(d - (v_max * v_max - u * u) / (2.0 * a) - v_max * v_max / (2.0 * a), 0.0) / v_max
    return t + (v_max - u) / a + cruise + v_max / a


def bang_zero_bang_time(p: np.ndarray, v: np.ndarray, target: np.ndarray, a_max: float,
                        v_max: float) -> float:
    """The time [s] bang_zero_bang_step's reference at p, v (2,) [m, m/s] takes to come to rest
    on a still `target` (2,) [m] at a_max [m/s^2] and v_max [m/s]: the rest-to-rest profile
    along the line to the target from the velocity along it (_rest_to_rest_time). The velocity
    across is taken out meanwhile (the generator's acceleration is one vector), so it is not
    added: the swing's reference moves along the line but for a target's late shift."""
    gx, gy = float(target[0]) - float(p[0]), float(target[1]) - float(p[1])
    vx, vy = float(v[0]), float(v[1])
    d = math.sqrt(gx * gx + gy * gy)
    if d < 1e-9:
        return math.sqrt(vx * vx + vy * vy) / a_max
    return _rest_to_rest_time(d, (vx * gx + vy * gy) / d, a_max, v_max)


def _axis_rest_time(g: float, v: float, a: float, v_max: float) -> float:
    """The time [s] one axis takes to come to rest `g` [m] away (signed), moving at v [m/s],
    at acceleration a and speed v_max, as _axis_step's reference takes it (within a tick, for
    a still target: tests/control/test_swing_controller.py). Moving toward the target faster
    than it can stop there, it brakes through it and comes back; on the target and moving, it
    leaves it and comes back. With no acceleration left (a or v_max 0) only an axis with
    nothing to do takes no time."""
    if a < 1e-12 or v_max < 1e-12:
        return 0.0 if abs(g) < 1e-9 and abs(v) < 1e-9 else math.inf
    d = abs(g)
    u = v if g >= 0.0 else -v
    if d < 1e-9:
        u = -abs(v)   # whichever way it moves, it moves away first
    if u > 0.0 and u * u > 2.0 * a * d:   # through it: braking stops it past it, then back
        return u / a + _rest_to_rest_time(u * u / (2.0 * a) - d, 0.0, a, v_max)
    return _rest_to_rest_time(d, u, a, v_max)


def _axis_min_share(g: float, v: float, a_max: float, v_max: float) -> float:
    """The least share c in [0, 1] of the limits above which one axis's time only shrinks as
    its share grows, which synchronized_split's bisection needs; `g` [m] from its target and
    moving toward it at u [m/s] (v signed), d = |g|. Under a share with u > v_max c that does
    not brake through the target (c >= u^2 / (2 a_max d)), it brakes down to the lowered
    cruise at the lowered acceleration and then brakes to rest: its time
    T(c) = u/(a c) + d/(v_max c) - u^2/(2 a v_max c^2) has its one turning point at
    c* = u^2 / (u v_max + a_max d), a maximum, and falls on either side of it. c* lies above
    the brake-through bound (T rises over the shares between the two) only when
    a_max d > u v_max, so the least share is c* then, else 0. Braking through (smaller c) or
    below its cruise (c >= u / v_max > c*), its time falls as c grows. An earlier bound, u /
    v_max whenever 2 a_max d > u v_max, held a cruising axis at its whole share: a target
    moved sideways under a reference cruising forward got no lateral share until the forward
    axis braked (a walking push, 20 % of the swing: the lateral reference stood still for
    60 ms while its predicted time rose to 3.4 s)."""
    d = abs(g)
    u = v if g >= 0.0 else -v
    if u <= 0.0 or d < 1e-9 or a_max * d <= u * v_max:
        return 0.0
    return min(1.0, u * u / (u * v_max + a_max * d))


def split_time(g: tuple[float, float], v: tuple[float, float], a_max: float, v_max: float,
               theta: float) -> float:
    """The time [s] both axes take to come to rest on the target under the split theta [rad]
    (x at cos theta of the limits, y at sin theta; the later axis's _axis_rest_time). g (2,)
    [m] is the target minus the reference, v (2,) [m/s] its rate."""
    c, s = math.cos(theta), math.sin(theta)
    return max(_axis_rest_time(g[0], v[0], a_max * c, v_max * c), _axis_rest_time(g[1], v[1], a_max * s, v_max * s))


def synchronized_split(g: tuple[float, float], v: tuple[float, float], a_max: float, v_max: float,
                       iterations: int = 10) -> tuple[float, float, float]:
    """How synchronized_step shares the limits between x and y: (cos theta, sin theta, T).

    x gets a_max cos theta [m/s^2] and v_max cos theta [m/s], y the sines (so the commanded
    acceleration stays within a_max and the cruise within v_max), and theta in [0, pi/2] is
    found by `iterations` bisection steps so that both axes come to rest at the target in the
    same time T [s] (the later axis's, as _axis_rest_time counts it). Each axis first gets
    its least share (_axis_min_share); within those bounds x's time grows with theta and y's
    shrinks, so the bisection brackets the crossing. The bounds leave out the shares under
    which an axis brakes through its target or its time still rises with its share (below
    c*): over random states T is up to 4 ms above the best split on a fine grid
    (split_time; `python benchmarks/swing_generator.py`). When the two least shares do not
    fit together (the reference faster than v_max: a step-speed scale just lowered) the
    bisection runs over the whole quarter. From rest this is the straight line's profile.
    g (2,) [m] is the target minus the reference, v (2,) [m/s] its rate."""
    gx, gy = g
    vx, vy = v
    cx, sy = _axis_min_share(gx, vx, a_max, v_max), _axis_min_share(gy, vy, a_max, v_max)
    if cx * cx + sy * sy < 1.0:
        lo, hi = math.asin(sy), math.acos(cx)
    else:   # faster than v_max (a step-speed scale just lowered): the whole quarter
        lo, hi = 0.0, 0.5 * math.pi
    # Each end's split_time, kept once the end is a bisection point (the same two axis times
    # the bisection compared there), so the ends are not timed again below.
    lo_later = hi_later = None
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        c, s = math.cos(mid), math.sin(mid)
        x_time = _axis_rest_time(gx, vx, a_max * c, v_max * c)
        y_time = _axis_rest_time(gy, vy, a_max * s, v_max * s)
        if x_time < y_time:
            lo, lo_later = mid, max(x_time, y_time)   # x has time to spare: y gets more
        else:
            hi, hi_later = mid, max(x_time, y_time)
    # Of the bracket's two ends, the shares under which the later axis is sooner (an axis
    # with almost nothing to do needs a share finer than the bracket: at its lower end it
    # would be the slower one).
    best = None
    for theta, later in ((lo, lo_later), (hi, hi_later)):
        if later is None:
            later = split_time(g, v, a_max, v_max, theta)
        if best is None or later < best[0]:
            best = (later, math.cos(theta), math.sin(theta))
    return best[1], best[2], best[0]


def _axis_step(p: float, v: float, target: float, dt: float, a: float, v_max: float) -> tuple[float, float, float]:
    """One tick of one axis's bang-zero-bang profile, p, target [m], v [m/s], a [m/s^2],
    v_max [m/s], dt [s]: (p, v, a) after dt, with v the old v plus a dt, and p advanced by
    their mean (trapezoidal, as the swing's reference is integrated).

    The rate it aims for is the largest from which, after this tick, it can still brake to
    rest on the target: w with w^2 = 2 a (d - (v + w) dt / 2). On that discrete braking
    curve a tick of full braking lands exactly on the curve again, so the reference neither
    falls short nor brakes through the target; the continuous curve sqrt(2 a d) left it
    passing the target at up to 2 a dt and hunting about it. The tick it reaches or passes
    the target at a speed one tick's acceleration stops, it is put on it at rest (a
    position step of at most about a dt^2; from rest up to 2.7 um, `python
    benchmarks/swing_generator.py`). Faster than that it goes on: it brakes through and
    comes back (_axis_rest_time counts it)."""
    g = target - p
    d = abs(g)
    sign = 1.0 if g >= 0.0 else -1.0
    q = a * dt   # one tick's rate change
    stoppable = abs(v) <= q * (1.0 + 1e-9)
    if d < 1e-9 and stoppable:
        return target, 0.0, -v / dt
    disc = q * q + 4.0 * (2.0 * a * d - q * sign * v)
    w = 0.5 * (math.sqrt(disc) - q) if disc > 0.0 else 0.0
    acc = min(max((sign * min(v_max, max(w, 0.0)) - v) / dt, -a), a)
    nv = v + acc * dt
    np_ = p + 0.5 * (v + nv) * dt
    if (target - np_) * sign <= 0.0 and stoppable:   # reached in this tick: on it, at rest
        return target, 0.0, -v / dt
    return np_, nv, acc


def synchronized_step(p: np.ndarray, v: np.ndarray, target: np.ndarray, dt: float, a_max: float,
                      v_max: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """One tick of the horizontal trajectory generator with one bang-zero-bang profile per
    axis, their limits shared so that both axes arrive together (synchronized_split):
    returns (p, v, a) after dt, as bang_zero_bang_step, and the time [s] still left to come
    to rest on the target as it is now (at this tick's shares; re-shared every tick, the
    reference can arrive sooner: tests/control/test_swing_controller.py).

    Why not bang_zero_bang_step's one acceleration vector toward the target: when the target
    jumps sideways under a fast reference (a recovery step re-aimed 0.2 s before its landing),
    that vector is spent turning the velocity while the speed along the line still follows
    the braking curve of the whole acceleration, and the reference circles the target: in a
    walking push (70 % of the swing, 16 N s outward) it came no closer than 3 cm in 0.3 s,
    the foot hovered while the landing slope rose with the distance left, and the swing landed
    0.1 s late (BUILD_NOTES.md, "The recovery swing that circles its target"). Per axis, each
    profile rides its own braking curve, so a still target is reached without circling (in
    that case 314 ms instead of 439, x braking 1.0 cm through its coordinate). Every tick's
    rate change is the returned acceleration times dt: no velocity step for the joint PD."""
    x, y, nvx, nvy, ax, ay, time_left = _synchronized_step(float(p[0]), float(p[1]), float(v[0]), float(v[1]),
                                                           float(target[0]), float(target[1]), dt, a_max, v_max)
    return np.array([x, y]), np.array([nvx, nvy]), np.array([ax, ay]), time_left


def _synchronized_step(px: float, py: float, vx: float, vy: float, tx: float, ty: float, dt: float,
                       a_max: float, v_max: float) -> tuple[float, float, float, float, float, float, float]:
    """synchronized_step on floats: (p_x, p_y, v_x, v_y, a_x, a_y, time left)."""
    c, s, time_left = synchronized_split((tx - px, ty - py), (vx, vy), a_max, v_max)
    x, nvx, ax = _axis_step(px, vx, tx, dt, a_max * c, v_max * c)
    y, nvy, ay = _axis_step(py, vy, ty, dt, a_max * s, v_max * s)
    return x, y, nvx, nvy, ax, ay, max(time_left - dt, 0.0)


def swing_height(start_xy: np.ndarray, p_xy: np.ndarray, target_xy: np.ndarray, start_z: float,
                 cruise_z: float, takeoff_slope: float, landing_slope: float,
                 landing_z: float) -> float:
    """Desired sole height [m] from a take-off slope, a cruise height and a landing slope, as a
    function of the horizontal distances travelled from the start and left to the target."""
    px, py = float(p_xy[0]), float(p_xy[1])
    sx, sy = float(start_xy[0]) - px, float(start_xy[1]) - py
    tx, ty = float(target_xy[0]) - px, float(target_xy[1]) - py
    travelled = math.sqrt(sx * sx + sy * sy)   # numpy's 2-norm, on floats
    left = math.sqrt(tx * tx + ty * ty)
    up = max(start_z, 0.0) + takeoff_slope * travelled
    down = landing_z + landing_slope * left
    return min(max(cruise_z, start_z), up, down)


def touchdown_distance(swing: "SwingParams") -> float:
    """How far short of its target [m] the reference's sole meets the ground (swing_height):
    it is lowered to landing_height (below the ground) at landing_slope per metre left, so it
    is at ground level -landing_height / landing_slope before the target (the walking
    swing's 1/60 m: 50-75 ms before the horizontal profile ends, at 12 and 6 m/s^2). 0 when
    the sole's final target is not below the ground or the slope is 0."""
    if swing.landing_height >= 0.0 or swing.landing_slope <= 0.0:
        return 0.0
    return -swing.landing_height / swing.landing_slope


def within_reach(point: np.ndarray, hip: np.ndarray, reach: float) -> tuple[np.ndarray, bool]:
    """The desired ankle position (3,) [m] moved along the line to the hip (3,) [m] until it
    is at most `reach` [m] from it, and whether it had to be. A leg cannot put its ankle
    farther from its hip than its length: holding such a target straight-kneed, the desired
    hip pitch torque swung between +345 and -281 N m within 12 ms and the stance knee
    buckled (BUILD_NOTES.md, "Push recovery while walking")."""
    dx, dy, dz = (float(point[k]) - float(hip[k]) for k in range(3))
    d = math.sqrt(dx * dx + dy * dy + dz * dz)
    if d <= reach:
        return point, False
    k = reach / d
    return np.array([float(hip[0]) + k * dx, float(hip[1]) + k * dy, float(hip[2]) + k * dz]), True


def feasible_share(bias: np.ndarray, dynamic: np.ndarray, limit: np.ndarray) -> float:
    """The largest k in [0, 1] with |bias + k dynamic| <= limit for every joint (where the
    bias alone is within its limit; a joint whose bias already exceeds it does not count):
    how much of the desired swing acceleration's torques the actuators can deliver."""
    k = 1.0
    for b, d, lim in zip(bias.tolist(), dynamic.tolist(), limit.tolist()):
        if abs(b) > lim or abs(b + d) <= lim:
            continue
        k = min(k, ((lim if d > 0 else -lim) - b) / d)
    return max(k, 0.0)


def quintic(s: float) -> float:
    """Quintic time scaling 10 s^3 - 15 s^4 + 6 s^5 on [0, 1] (zero rate and acceleration at
    both ends)."""
    s = min(1.0, max(0.0, s))
    return s * s * s * (10 - 15 * s + 6 * s * s)


def rotation_vector(M: np.ndarray) -> tuple[float, float, float]:
    """axis * angle of rotation matrix M: Drake's ToAngleAxis (its quaternion, then Eigen's
    AngleAxis) on floats, to rounding; angle in [0, pi]."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = M.tolist()
    trace = m00 + m11 + m22
    # Drake's RotationMatrix::ToQuaternion branches (unnormalized: the scale cancels below).
    if trace >= m00 and trace >= m11 and trace >= m22:
        w, x, y, z = 1 + trace, m21 - m12, m02 - m20, m10 - m01
    elif m00 >= m11 and m00 >= m22:
        w, x, y, z = m21 - m12, 1 - (trace - 2 * m00), m01 + m10, m02 + m20
    elif m11 >= m22:
        w, x, y, z = m02 - m20, m01 + m10, 1 - (trace - 2 * m11), m12 + m21
    else:
        w, x, y, z = m10 - m01, m02 + m20, m12 + m21, 1 - (trace - 2 * m22)
    n = math.sqrt(x * x + y * y + z * z)
    if n == 0.0:
        return 0.0, 0.0, 0.0
    k = 2.0 * math.atan2(n, abs(w)) / n * (-1.0 if w < 0 else 1.0)
    return k * x, k * y, k * z


def rotation_about(axis_angle: tuple[float, float, float]) -> np.ndarray:
    """The rotation matrix of axis * angle (Rodrigues; Eigen's AngleAxis::toRotationMatrix)."""
    x, y, z = axis_angle
    angle = math.sqrt(x * x + y * y + z * z)
    if angle == 0.0:
        return np.eye(3)
    x, y, z = x / angle, y / angle, z / angle
    c, s = math.cos(angle), math.sin(angle)
    t = 1.0 - c
    return np.array([[c + t * x * x, t * x * y - s * z, t * x * z + s * y],
                     [t * x * y + s * z, c + t * y * y, t * y * z - s * x],
                     [t * x * z - s * y, t * y * z + s * x, c + t * z * z]])


def z_rotation(yaw: float) -> np.ndarray:
    """RotationMatrix.MakeZRotation(yaw).matrix(), bit for bit."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def interpolate_orientation(R0: np.ndarray, R1: np.ndarray, s: float) -> np.ndarray:
    """Rotation between R0 (s = 0) and R1 (s = 1) along the geodesic, with quintic timing."""
    k = quintic(s)
    rx, ry, rz = rotation_vector(R0.T @ R1)
    return R0 @ rotation_about((rx * k, ry * k, rz * k))


# ------------------------------------------------------------------- inverse kinematics
def pose_error(X_current: RigidTransform, X_desired: RigidTransform) -> np.ndarray:
    """[rotation error (axis-angle, 3); position error (3)] of X_desired against X_current,
    both expressed in the common parent frame."""
    return _pose_error(X_current.rotation().matrix(), X_current.translation(),
                       X_desired.rotation().matrix(), X_desired.translation())


def _pose_error(R: np.ndarray, p: np.ndarray, R_desired: np.ndarray, p_desired: np.ndarray) -> np.ndarray:
    e = np.empty(6)
    e[:3] = rotation_vector(R_desired @ R.T)
    e[3:] = p_desired - p
    return e


def damped_least_squares(J: np.ndarray, e: np.ndarray, damping: float) -> np.ndarray:
    """Buss's damped least squares: dq = J^T (J J^T + lambda^2 I)^-1 e; stays finite at the
    straight-knee singularity. e may hold several right-hand sides as columns."""
    A = J @ J.T
    A.flat[::A.shape[0] + 1] += damping * damping   # + lambda^2 I without building I
    return J.T @ (_solve1(A, e) if e.ndim == 1 else _solve(A, e))


try:
    # numpy.linalg.solve's own LAPACK kernels, called without its argument checks and type
    # dispatch (a third of its ~8 us on a 6 x 6 system): the same results to the bit.
    from numpy.linalg._umath_linalg import solve as _solve
    from numpy.linalg._umath_linalg import solve1 as _solve1
except ImportError:   # a numpy without them: the public function
    _solve = _solve1 = np.linalg.solve


@dataclass
class SwingParams:
    """Swing sub-controller settings (ours; the paper gives none).

    max_acceleration [m/s^2], max_velocity [m/s]: the horizontal bang-zero-bang profile;
    cruise_height [m] of the sole; takeoff_slope, landing_slope [-]: height gained per metre
    travelled / lost per metre left; landing_height [m]: the sole's final target, a little
    below the ground so the foot does land; orientation_time [s]: the quintic's duration;
    ik_damping, ik_iterations: DLS; ik_knee_floor [rad]: the IK starts from a knee bent at
    least this much (0: from the last solution as it is). At the straight knee the leg's
    length does not change with the knee to first order, so a DLS step there hardly bends
    it. In the loop, a rear leg pulled straight at lift-off kept its knee within 0.02 rad of
    straight while the swing's reference rose 6 cm, and the foot dragged along the ground
    (BUILD_NOTES.md, "The swing's knee floor"); kp, kd per leg joint (the ankle's kd must
    stay below about half its inertia over the loop delay, 0.0023 kg m^2 / 5 ms: at 0.6 N m
    s/rad the swing ankle roll went unstable at ~50 Hz); terminal_ankle_gain: scale of the
    ankle gains in terminal swing (softer for impact); pre_swing_hip_torque [N m]: the
    constant hip pitch torque of pre-swing (negative flexes the hip), which unlocks the knee
    while every other swing-leg torque is zero (Sec. 4.1.2);
    max_reach [-]: the desired ankle is kept within this fraction of the straight leg's
    hip-to-ankle length from the hip (within_reach); 0: not limited (the paper's).
    feasible_feedforward: scale the swing's desired joint accelerations down until their
    inverse-dynamics torques are within the SEAs' effort limits (feasible_share), in both the
    swing torques and W_comp. Unscaled, a swing target thrown about by a noisy capture
    region (the estimator run of walk_push.yaml) put +-1000 N m into W_comp's pitch every
    few ticks, which the stance leg's saturated joints could not deliver either.
    synchronized_axes: the horizontal reference runs one bang-zero-bang profile per axis,
    arriving together (synchronized_step), instead of one acceleration vector toward the
    target (bang_zero_bang_step). From rest to a still target the two are the same straight
    line; they differ when the target moves under a moving reference, where the single vector
    can circle the target (synchronized_step's docstring). Walking turns it on; the balancing
    task's measured results are on the single vector.
    """

    max_acceleration: float = 6.0
    max_velocity: float = 1.2
    cruise_height: float = 0.06
    takeoff_slope: float = 1.5
    landing_slope: float = 0.6
    landing_height: float = -0.01
    orientation_time: float = 0.35
    ik_damping: float = 0.03
    ik_iterations: int = 2
    ik_knee_floor: float = 0.0
    kp: list[float] = field(default_factory=lambda: [100.0, 300.0, 300.0, 300.0, 15.0, 15.0])
    kd: list[float] = field(default_factory=lambda: [1.0, 15.0, 20.0, 10.0, 0.15, 0.15])
    terminal_ankle_gain: float = 0.3
    pre_swing_hip_torque: float = -8.0
    max_reach: float = 0.0
    feasible_feedforward: bool = False
    synchronized_axes: bool = False

    def validate(self, where: str = "swing") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        for name in ("max_acceleration", "max_velocity", "orientation_time"):
            check.positive(where, name, getattr(self, name))
        for name in ("cruise_height", "takeoff_slope", "landing_slope", "ik_damping"):
            check.nonnegative(where, name, getattr(self, name))
        check.number(where, "landing_height", self.landing_height)
        check.integer(where, "ik_iterations", self.ik_iterations, lo=1)
        check.number(where, "ik_knee_floor", self.ik_knee_floor, lo=0.0, hi=1.0)
        check.vector(where, "kp", self.kp, len(LEG_JOINTS), lo=0.0)
        check.vector(where, "kd", self.kd, len(LEG_JOINTS), lo=0.0)
        check.number(where, "terminal_ankle_gain", self.terminal_ankle_gain, lo=0.0, hi=1.0)
        check.number(where, "pre_swing_hip_torque", self.pre_swing_hip_torque)
        check.number(where, "max_reach", self.max_reach, lo=0.0, hi=1.0)


def _as_slice(indices: np.ndarray) -> slice | np.ndarray:
    """`indices` as a slice if they run contiguously upward, else themselves."""
    first = int(indices[0])
    if np.array_equal(indices, np.arange(first, first + len(indices))):
        return slice(first, first + len(indices))
    return indices


class SwingLegModel:
    """Kinematics and dynamics of one swing leg on the controller's MultibodyPlant.

    `context` holds the estimated state (inverse dynamics, poses); `ik_context` is the
    scratch context of the IK's trial leg angles, so the IK never disturbs `context`.
    """

    def __init__(self, plant: MultibodyPlant):
        self.plant = plant
        self.context = plant.CreateDefaultContext()
        self.ik_context = plant.CreateDefaultContext()
        self.pelvis = plant.GetBodyByName(PELVIS)
        instance = self.pelvis.model_instance()
        iv = joint_velocity_indices(plant, instance)
        iq = joint_position_indices(plant, instance)
        n = len(LEG_JOINTS)
        self.leg_v = [iv[:n], iv[n:]]
        self.leg_q = [iq[:n], iq[n:]]
        # The same indices as slices where they run contiguously (they do in M2V2's layout):
        # basic slicing is a view, fancy indexing a copy at ~5 us a call.
        self.leg_v_slice = [_as_slice(i) for i in self.leg_v]
        self.leg_q_slice = [_as_slice(i) for i in self.leg_q]
        self.feet = [plant.GetBodyByName(FOOT_BODIES[s]) for s in Side]
        self.pelvis_frame = self.pelvis.body_frame()
        self.foot_frames = [foot.body_frame() for foot in self.feet]
        self.links = [[plant.GetJointByName(f"{s.prefix}_{j}").child_body() for j in LEG_JOINTS] for s in Side]
        joints = [[plant.GetJointByName(f"{s.prefix}_{j}") for j in LEG_JOINTS] for s in Side]
        self.lower = [np.array([j.position_lower_limits()[0] for j in js]) for js in joints]
        self.upper = [np.array([j.position_upper_limits()[0] for j in js]) for js in joints]
        # What the body and the *other* (stance) leg weigh, per swing leg: W_comp takes it out.
        self.held_bodies = [[self.pelvis.index()] + [b.index() for b in self.links[s.other]] for s in Side]
        self.world_frame = plant.world_frame()
        self.forces = MultibodyForces(plant)
        # The hip (the hip pitch joint's centre) and the straight leg's hip-to-ankle length.
        self.hips = [plant.GetJointByName(f"{s.prefix}_hip_pitch").frame_on_child() for s in Side]
        straight = plant.CreateDefaultContext()
        self.leg_length = [float(np.linalg.norm(plant.CalcRelativeTransform(
            straight, self.hips[s], self.foot_frames[s]).translation())) for s in Side]
        self._q_ik = plant.GetPositions(self.ik_context)
        self._origin = np.zeros(3)
        self._A = np.empty((6, 6))   # the DLS's J J^T + lambda^2 I (_dls)
        # The inverse dynamics' vdot, zero but for the swing leg's entries while it is used
        # (_swing_inverse_dynamics): no array made per call.
        self._vdot = np.zeros(plant.num_velocities())
        self._A_diagonal = self._A.reshape(36)[::7]

    def foot_in_pelvis(self, leg: int, q_leg: np.ndarray) -> tuple[RigidTransform, np.ndarray]:
        """(X_PF, J (6 x 6) of the foot frame in the pelvis frame w.r.t. the leg's joints).
        Only the leg's own angles matter, so they are set alone on `ik_context`."""
        X = self._set_leg(leg, q_leg)
        return X, self._leg_jacobian(leg)

    def _set_leg(self, leg: int, q_leg: np.ndarray) -> RigidTransform:
        """Sets the leg's angles on `ik_context`; X_PF there."""
        self._q_ik[self.leg_q_slice[leg]] = q_leg
        self.plant.SetPositions(self.ik_context, self._q_ik)
        return self.plant.CalcRelativeTransform(self.ik_context, self.pelvis_frame, self.foot_frames[leg])

    def _leg_jacobian(self, leg: int) -> np.ndarray:
        """J (6 x 6) of the foot frame in the pelvis frame at `ik_context`'s angles."""
        pelvis, foot = self.pelvis_frame, self.foot_frames[leg]
        J = self.plant.CalcJacobianSpatialVelocity(self.ik_context, _KV, foot, self._origin, pelvis, pelvis)
        return J[:, self.leg_v_slice[leg]]

    def solve_ik(self, leg: int, X_PF_desired: RigidTransform, q_guess: np.ndarray, damping: float,
                 iterations: int) -> tuple[np.ndarray, np.ndarray]:
        """DLS IK for the foot pose in the pelvis frame; returns (q_leg, J at q_leg)."""
        return self._solve_ik(leg, X_PF_desired.rotation().matrix(), X_PF_desired.translation().tolist(),
                              q_guess, damping, iterations)

    def _solve_ik(self, leg: int, R_desired: np.ndarray, p_desired: list[float], q_guess: np.ndarray,
                  damping: float, iterations: int) -> tuple[np.ndarray, np.ndarray]:
        """solve_ik on the desired pose's rotation matrix and translation (floats). The pose
        and its Jacobian come from the same kinematics pass, and the last pass is for the
        Jacobian alone: the same numbers as foot_in_pelvis's, fewer pybind calls."""
        pdx, pdy, pdz = p_desired
        lower, upper = self.lower[leg], self.upper[leg]
        # _set_leg and _leg_jacobian written out (the same calls, without a Python call each).
        plant, ik, q_ik, where, columns = self.plant, self.ik_context, self._q_ik, self.leg_q_slice[leg], \
            self.leg_v_slice[leg]
        pelvis, foot, origin = self.pelvis_frame, self.foot_frames[leg], self._origin
        q = q_guess   # never written in place: each iteration makes a new q
        for _ in range(iterations):
            q_ik[where] = q
            plant.SetPositions(ik, q_ik)
            # One call for the pose: Drake's 3 x 4 is column-major, so its rotation block is
            # the contiguous column-major 3 x 3 that matrix() gives (numpy's matmul takes
            # another BLAS path, with other roundings, for another memory layout).
            X = plant.CalcRelativeTransform(ik, pelvis, foot).GetAsMatrix34()
            J = plant.CalcJacobianSpatialVelocity(ik, _KV, foot, origin, pelvis, pelvis)[:, columns]
            rx, ry, rz = rotation_vector(R_desired @ X[:, :3].T)
            px, py, pz = X[:, 3].tolist()
            e = np.array((rx, ry, rz, pdx - px, pdy - py, pdz - pz))   # _pose_error's numbers
            # np.clip's own overhead is most of its cost on 6 values; the same bounds.
            q = np.minimum(np.maximum(q + self._dls(J, e, damping), lower), upper)
        q_ik[where] = q
        plant.SetPositions(ik, q_ik)
        return q, plant.CalcJacobianSpatialVelocity(ik, _KV, foot, origin, pelvis, pelvis)[:, columns]

    def _dls(self, J: np.ndarray, e: np.ndarray, damping: float) -> np.ndarray:
        """damped_least_squares into a kept 6 x 6 buffer: J J^T by the same matmul kernel,
        lambda^2 added to its diagonal through a kept view, the same LAPACK solve."""
        A = np.matmul(J, J.T, out=self._A)
        self._A_diagonal += damping * damping
        return J.T @ (_solve1(A, e) if e.ndim == 1 else _solve(A, e))


def static_wrench_of(plant: MultibodyPlant, context, bodies, p_body: np.ndarray) -> np.ndarray:
    """The wrench (6, [tau; f] world, about p_body) that holds `bodies` up against gravity:
    [(c - p_body) x f; f] with f = (0, 0, m g), m and c the set's mass and CoM (Drake's
    CalcSpatialInertia of the set, one call instead of a cross product per body)."""
    indexes = bodies if all(isinstance(b, BodyIndex) for b in bodies) else [
        b if isinstance(b, BodyIndex) else b.index() for b in bodies]
    return _static_wrench(plant, context, plant.world_frame(), indexes, float(p_body[0]), float(p_body[1]))


def _static_wrench(plant: MultibodyPlant, context, world_frame, indexes: list[BodyIndex], bx: float,
                   by: float) -> np.ndarray:
    """static_wrench_of for BodyIndex `indexes` about (bx, by, .) [m], the world frame given."""
    M = plant.CalcSpatialInertia(context, world_frame, indexes)
    f = M.get_mass() * GRAVITY
    cx, cy, _ = M.get_com().tolist()
    rx, ry = cx - bx, cy - by
    return np.array([ry * f, -rx * f, 0.0, 0.0, 0.0, f])


def swing_inverse_dynamics(model: SwingLegModel, swing: int, qdd_swing: np.ndarray,
                           forces: MultibodyForces) -> tuple[np.ndarray, np.ndarray]:
    """Inverse dynamics of the swing leg with the upper body's spatial acceleration zero and
    the stance leg excluded (Sec. 4.4), at model.context's q and v.

    Returns (swing joints' torques (6) [N m], W_comp (6, [tau; f] world about the pelvis
    origin)). Drake's inverse dynamics of the whole tree gives the floating joint's wrench for
    body + both legs; the stance leg and body's own share (held static) is taken back out, so
    W_comp is what the swing leg's motion and weight demand of the body.
    """
    p_body = model.plant.EvalBodyPoseInWorld(model.context, model.pelvis).translation()
    return _swing_inverse_dynamics(model, swing, qdd_swing, forces, float(p_body[0]), float(p_body[1]))


def _swing_inverse_dynamics(model: SwingLegModel, swing: int, qdd_swing: np.ndarray, forces: MultibodyForces,
                            bx: float, by: float) -> tuple[np.ndarray, np.ndarray]:
    """swing_inverse_dynamics with the pelvis origin's x, y [m] given (the update has them)."""
    plant, ctx = model.plant, model.context
    vdot, leg = model._vdot, model.leg_v_slice[swing]
    vdot[leg] = qdd_swing
    # Drake's inverse dynamics applies only the forces it is given: gravity comes in through
    # the force elements.
    plant.CalcForceElementsContribution(ctx, forces)
    try:
        tau = plant.CalcInverseDynamics(ctx, vdot, forces)
    finally:
        vdot[leg] = 0.0   # zero again for the next call, whichever leg it is for
    own = _static_wrench(plant, ctx, model.world_frame, model.held_bodies[swing], bx, by)
    return tau[model.leg_v_slice[swing]], tau[:6] - own


#: The swing controller's discrete state: its memory of the trajectory as one group of named
#: slices (name, size), then the four outputs, one group each (state output ports: no Python
#: runs to read them). One memory group, not one per quantity: each group written costs a
#: pybind call (~4 us), and the memory changes whole every tick.
_MEMORY = (("reference_position", 2),   # the horizontal reference p [m] ...
           ("reference_velocity", 2),   # ... and its rate [m/s]
           ("start_xy", 2),             # where this phase started [m]
           ("start_sole_height", 1),    # the sole's height then [m]
           ("phase_start_time", 1),     # when [s]
           ("start_rotation", 9),       # the foot's world rotation then (row-major)
           ("q_desired", 6),            # the IK's last answer [rad] (warm start)
           ("qd_desired", 6),           # [rad/s]
           ("qdd_desired", 6),          # [rad/s^2]
           ("desired_vz", 1),           # the desired ankle height rate [m/s]
           ("leg", 1),                  # the swing leg (Side), -1 none
           ("mode", 1))                 # the SwingMode of the last tick
_OUTPUTS = (("swing_torque", NUM_JOINTS), ("w_comp", 6), ("swing_foot_desired", 3),
            ("trajectory_done", 1), ("time_to_touchdown", 1))
_MEMORY_SIZE = sum(n for _, n in _MEMORY)
#: Where each memory quantity sits in the memory group.
_SLICES = {name: slice(start - n, start) for (name, n), start in
           zip(_MEMORY, np.cumsum([n for _, n in _MEMORY]).tolist())}
# _update writes the memory whole in this order.
assert [name for name, _ in _MEMORY] == ["reference_position", "reference_velocity", "start_xy", "start_sole_height",
                                         "phase_start_time", "start_rotation", "q_desired", "qd_desired",
                                         "qdd_desired", "desired_vz", "leg", "mode"]
#: The scalars' places in the memory, as plain ints (read on floats every tick).
_ROTATION, _Q, _VZ, _LEG, _MODE = (
    _SLICES[name].start for name in ("start_rotation", "q_desired", "desired_vz", "leg", "mode"))


_SIDES = tuple(Side)   # (iterating the enum class itself costs ~1 us a time)
_KNEE = LEG_JOINTS.index("knee")   # in a leg's joints
# What a tick without a swing writes (_write_idle; read only), and the bits of the memory's
# last two slots then (leg -1, mode NONE).
_NO_TORQUE, _NO_W_COMP = np.zeros(NUM_JOINTS), np.zeros(6)
_NOT_DONE, _NO_TOUCHDOWN = np.zeros(1), np.array((math.nan,))
_NO_W_COMP_BITS, _NOT_DONE_BITS, _NO_TOUCHDOWN_BITS = (a.tobytes() for a in (_NO_W_COMP, _NOT_DONE, _NO_TOUCHDOWN))
_IDLE_LEG_AND_MODE = np.array((-1.0, float(SwingMode.NONE))).tobytes()
assert _LEG + 1 == _MODE == _MEMORY_SIZE - 1
#: RigidTransform.multiply without pydrake's Python wrapper, which only reshapes an array
#: result (a transform times a transform is a transform): the same C++ product, ~0.6 us less.
_compose = getattr(RigidTransform.multiply, "__wrapped__", RigidTransform.multiply)


class SwingController(LeafSystem):
    """Swing sub-controller (Sec. 4.4, Fig. 8).

    Inputs: `estimated_state` ([q; v]); `legs_in_stance` (2); `swing_mode` (1, SwingMode);
      `step_target` (3: desired swing ankle x, y [m] and foot yaw [rad], world) while stepping;
      optional `speed_scale` (1, >= 1): the step's bang-zero-bang acceleration and velocity
      limits are this many times SwingParams' (1 when unconnected).
    Outputs (discrete state, refreshed every `period` s): `swing_torque` (12) [N m], zero on
      stance legs; `w_comp` (6, [tau; f] world about the pelvis origin) for the stance
      controller; `swing_foot_desired` (3, desired ankle position [m]) and
      `trajectory_done` (1) for the state machine; `time_to_touchdown` (1) [s]: while
      stepping, how long the reference still takes to come to rest on the step target as it
      is now (at this step's limits: synchronized_step's time, or bang_zero_bang_time on the
      single vector), for the stance controller's
      single-support CoP (StanceParams.single_support_arrival); NaN when not stepping. That
      is the profile's end: the sole meets the ground touchdown_distance before it, sooner.
      The walking state machine's time to step counts to that touchdown; this output does not,
      as the CoP rule was tuned on it (timed to the touchdown alone, the pushed-walk seed
      sweep fell from 9 of 20 to 1: BUILD_NOTES.md, "The touchdown before the profile's end").
    Holding, the lifted foot keeps its lift-off x-y at the cruise height; stepping, a
    bang-zero-bang reference runs from wherever the reference is to the (moving) target while
    the height follows take-off slope, cruise height and landing slope, and the orientation a
    quintic from the measured one to the target yaw. DLS IK turns the reference into q_d,
    qd_d, qdd_d; torques are inverse dynamics plus joint PD (ankle gains reduced in terminal
    swing). In pre-swing (walking's loading/pre-swing state) only a constant hip torque is
    applied; the balancing task starts its steps from the hold and never uses it.
    The discrete state is the memory group (_MEMORY's named slices) and one group per
    output (_OUTPUTS).
    """

    def __init__(self, plant: MultibodyPlant, period: float, params: SwingParams = SwingParams()):
        super().__init__()
        params.validate()
        self._model = SwingLegModel(plant)
        self._forces = MultibodyForces(plant)
        self._params = params
        self._dt = period
        self._nq = plant.num_positions()
        self._kp, self._kd = np.asarray(params.kp, dtype=float), np.asarray(params.kd, dtype=float)
        self._kp_terminal, self._kd_terminal = self._kp.copy(), self._kd.copy()
        self._kp_terminal[4:] *= params.terminal_ankle_gain   # softer ankles for the impact
        self._effort = SEA_MAX_FORCE * np.asarray(MOMENT_ARMS, dtype=float)
        self._kd_terminal[4:] *= params.terminal_ankle_gain
        self._state = self.DeclareVectorInputPort("estimated_state", plant.num_multibody_states())
        self._stance = self.DeclareVectorInputPort("legs_in_stance", 2)
        self._mode = self.DeclareVectorInputPort("swing_mode", 1)
        self._target = self.DeclareVectorInputPort("step_target", 3)
        # Optional: how much faster than max_acceleration / max_velocity the step may move
        # (walking's recovery step after a push); unconnected, 1.
        self._speed_scale = self.DeclareVectorInputPort("speed_scale", 1)
        memory = np.zeros(_MEMORY_SIZE)
        memory[_SLICES["leg"]] = -1.0
        self._memory = self.DeclareDiscreteState(memory)
        self._outputs = {name: self.DeclareDiscreteState(np.zeros(n)) for name, n in _OUTPUTS}
        self._groups = tuple(self._outputs[name] for name, _ in _OUTPUTS)   # in _OUTPUTS' order
        # The leg's velocities within `estimated_state` ([q; v]), as slices where they can be.
        self._est_v = [_as_slice(np.asarray(iv) + self._nq) for iv in self._model.leg_v]
        self._pose_key, self._pose = None, None   # the last desired pose and its inputs (_update)
        # The pelvis's spatial velocity in world is the floating joint's generalized velocity
        # [w; v] (both in world, about the pelvis origin; the stance controller reads it so
        # too): from `estimated_state` it saves two pybind calls a tick (the velocity
        # kinematics are evaluated by the inverse dynamics anyway). Any other base: the plant's.
        pelvis = self._model.pelvis
        self._v_pelvis = (self._nq + pelvis.floating_velocities_start_in_v() if pelvis.is_floating_base_body()
                          else None)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        for name, _ in _OUTPUTS:
            self.DeclareStateOutputPort(name, self._outputs[name])

    def _step_speed_scale(self, context) -> float:
        """The optional `speed_scale` input (>= 1), or 1 when it is not connected."""
        if not self._speed_scale.HasValue(context):
            return 1.0
        return max(1.0, float(self._speed_scale.Eval(context)[0]))

    def _write_idle(self, discrete_state, tau: np.ndarray) -> None:
        """A tick without a swing: `tau` (12) [N m] as the swing torque, no W_comp, no swing
        leg or mode, not done, no touchdown time (NaN); the rest of the memory is kept. A group
        that already holds those bits (every such tick after the first) is not written again:
        discrete_state starts as a copy of the state, so it keeps them all the same."""
        memory = discrete_state.value(self._memory)
        if memory[_LEG:].tobytes() != _IDLE_LEG_AND_MODE:
            memory = memory.copy()
            memory[_LEG], memory[_MODE] = -1.0, float(SwingMode.NONE)
            discrete_state.set_value(self._memory, memory)
        torque_group, w_comp_group, _, done_group, touchdown_group = self._groups
        for group, value, bits in ((torque_group, tau, None), (w_comp_group, _NO_W_COMP, _NO_W_COMP_BITS),
                                   (done_group, _NOT_DONE, _NOT_DONE_BITS),
                                   (touchdown_group, _NO_TOUCHDOWN, _NO_TOUCHDOWN_BITS)):
            if discrete_state.value(group).tobytes() != (value.tobytes() if bits is None else bits):
                discrete_state.set_value(group, value)

    def _update(self, context, discrete_state):
        # discrete_state starts as a copy of the current state: only what changes is written,
        # and until then it is read as the state itself (one pybind call fewer than the
        # context's).
        p = self._params
        m = self._model
        plant, ctx = m.plant, m.context
        xd = discrete_state
        in_left, in_right = self._stance.Eval(context).tolist()
        mode = int(round(self._mode.Eval(context)[0]))
        # The first leg not in stance swings (on floats: as the comparison > 0.5, NaN swings).
        leg = _SIDES[0] if not in_left > 0.5 else _SIDES[1] if not in_right > 0.5 else None
        if leg is None or mode == SwingMode.NONE:
            self._write_idle(discrete_state, _NO_TORQUE)
            return
        if mode == SwingMode.PRE_SWING:
            # Sec. 4.1.2: only a constant hip torque; the trajectory starts at mid swing.
            tau = np.zeros(NUM_JOINTS)
            tau[6 * leg + 2] = p.pre_swing_hip_torque
            self._write_idle(discrete_state, tau)
            return
        t = context.get_time()
        est = self._state.Eval(context)
        plant.SetPositionsAndVelocities(ctx, est)
        X_WP = plant.EvalBodyPoseInWorld(ctx, m.pelvis)
        M_WP = X_WP.GetAsMatrix34()   # one call for R_WP and p_WP
        q_leg = est[m.leg_q_slice[leg]]
        v_leg = est[self._est_v[leg]]
        # The memory on floats, but for the two arrays the numerics take as arrays (views of
        # one copy: R0 contiguous 3 x 3, as it was stored).
        memory = xd.value(self._memory).copy()
        (ref_x, ref_y, ref_vx, ref_vy, start_x, start_y, z0, t0) = memory[:_ROTATION].tolist()
        previous_mode, previous_leg = int(memory[_MODE]), int(memory[_LEG])
        vz_prev = float(memory[_VZ])
        R0 = memory[_SLICES["start_rotation"]].reshape(3, 3)
        q_warm = memory[_SLICES["q_desired"]]
        start_xy = (start_x, start_y)
        if previous_leg != leg or previous_mode == SwingMode.NONE:
            # A new swing leg: start from where its foot is.
            X_WF = plant.EvalBodyPoseInWorld(ctx, m.feet[leg])
            foot_x, foot_y, foot_z = X_WF.translation().tolist()
            ref_x, ref_y, ref_vx, ref_vy = foot_x, foot_y, 0.0, 0.0
            q_warm = q_leg.copy()
            vz_prev = 0.0
            start_xy, z0, t0 = (foot_x, foot_y), foot_z - SOLE_DEPTH, t
            R0 = X_WF.rotation().matrix()
        elif mode == SwingMode.STEP and previous_mode == SwingMode.HOLD:
            # The step starts from the held reference.
            z_held = float(xd.value(self._outputs["swing_foot_desired"])[2])
            start_xy, z0, t0 = (ref_x, ref_y), z_held - SOLE_DEPTH, t
            R0 = plant.EvalBodyPoseInWorld(ctx, m.feet[leg]).rotation().matrix()
        s = (t - t0) / p.orientation_time

        if mode == SwingMode.HOLD:
            target_xy, yaw = start_xy, math.atan2(R0[1, 0], R0[0, 0])   # RollPitchYaw's yaw
            ramp = quintic((t - t0) / max(p.orientation_time, 1e-9))
            z_sole = z0 + (p.cruise_height - z0) * ramp
            pos, vel, acc = target_xy, (0.0, 0.0), (0.0, 0.0)
            time_left = math.nan
        else:
            target_x, target_y, yaw = self._target.Eval(context).tolist()
            target_xy = (target_x, target_y)
            scale = self._step_speed_scale(context)
            a_max, v_max = scale * p.max_acceleration, scale * p.max_velocity
            if p.synchronized_axes:
                x, y, vx, vy, ax, ay, time_left = _synchronized_step(
                    ref_x, ref_y, ref_vx, ref_vy, target_x, target_y, self._dt, a_max, v_max)
                pos, vel, acc = (x, y), (vx, vy), (ax, ay)
            else:
                x, y, vx, vy, ax, ay = _bang_zero_bang_step(
                    ref_x, ref_y, ref_vx, ref_vy, target_x, target_y, self._dt, a_max, v_max)
                pos, vel, acc = (x, y), (vx, vy), (ax, ay)
                time_left = bang_zero_bang_time(pos, vel, target_xy, a_max, v_max)
            z_sole = swing_height(start_xy, pos, target_xy, z0, p.cruise_height,
                                  p.takeoff_slope, p.landing_slope, p.landing_height)
        if previous_mode != SwingMode.NONE:
            z_prev = float(xd.value(self._outputs["swing_foot_desired"])[2])
        else:
            z_prev = z_sole + SOLE_DEPTH
        stretched = None
        if p.max_reach > 0.0:
            # At the leg's reach (the straight rear leg of a wide stance, the body moving away):
            # a held foot comes along toward the hip, and no reference asks the straight leg to
            # extend further (below, its rate and acceleration away from the hip are dropped).
            hip = plant.CalcRelativeTransform(ctx, m.world_frame, m.hips[leg]).translation()
            reach = p.max_reach * m.leg_length[leg]
            if mode == SwingMode.HOLD:
                reached, _ = within_reach(np.array([pos[0], pos[1], z_sole + SOLE_DEPTH]), hip, reach)
                pos, z_sole = reached[:2].tolist(), float(reached[2]) - SOLE_DEPTH
            out = np.array([pos[0] - hip[0], pos[1] - hip[1], z_sole + SOLE_DEPTH - hip[2]])
            if float(np.linalg.norm(out)) >= reach:
                stretched = out / np.linalg.norm(out)
        pos_x, pos_y = float(pos[0]), float(pos[1])
        z_des = z_sole + SOLE_DEPTH
        p_des = np.array((pos_x, pos_y, z_des))
        # The desired pose is a function of R0, the yaw, s within [0, 1] (quintic's clamp) and
        # p_des alone: on the same bits it is the pose of the tick before (a held foot once its
        # orientation and height have turned, every tick of a hold after the first 0.35 s).
        pose_key = (R0.tobytes(), p_des.tobytes(), struct.pack("dd", yaw, min(1.0, max(0.0, s))))
        if pose_key == self._pose_key:
            X_WF_des = self._pose
        else:
            R_des = interpolate_orientation(R0, z_rotation(yaw), s)
            X_WF_des = RigidTransform(RotationMatrix(R_des), p_des)
            self._pose_key, self._pose = pose_key, X_WF_des
        vz = (z_des - z_prev) / self._dt
        dx, dy = float(target_xy[0] - pos_x), float(target_xy[1] - pos_y)
        done = float(mode != SwingMode.HOLD and math.hypot(dx, dy) < 0.01
                     and z_sole <= p.landing_height + 0.02)

        # IK (warm-started at the last q_d), then rates by the same DLS map.
        M_PF = _compose(X_WP.inverse(), X_WF_des).GetAsMatrix34()
        if p.ik_knee_floor > 0.0 and q_warm[_KNEE] < p.ik_knee_floor:
            q_warm = q_warm.copy()
            q_warm[_KNEE] = p.ik_knee_floor
        # (M_PF[:, :3]: the rotation matrix() gives, in the same column-major layout)
        q_d, J = m._solve_ik(leg, M_PF[:, :3], M_PF[:, 3].tolist(), q_warm, p.ik_damping, p.ik_iterations)
        # Rates and accelerations map through the same DLS inverse (J-dot q-dot neglected):
        # differencing q_d instead would feed the pelvis estimate's noise into the torques.
        R_PW = M_WP[:, :3].T   # X_WP.rotation().matrix().T, the same layout
        # The height profile's kinks (take-off, cruise, landing) make its rate jump; the
        # feed-forward only takes what the foot can physically do.
        az = min(max((vz - vz_prev) / self._dt, -p.max_acceleration), p.max_acceleration)
        # The leg's joints move the foot relative to the pelvis: the pelvis's own motion
        # (its velocity, and its rotation about it) comes out of the foot's world velocity.
        # Mapping the world velocity itself made the foot run ahead of its reference by the
        # pelvis's speed: 15-20 cm long at touchdown while walking (BUILD_NOTES.md).
        if self._v_pelvis is None:
            V_WP = plant.EvalBodySpatialVelocityInWorld(ctx, m.pelvis).get_coeffs()   # [w; v]
        else:   # the floating joint's [w; v] in the state, as the stance controller reads it
            V_WP = est[self._v_pelvis:self._v_pelvis + 6]
        w_P = V_WP[:3]
        wx, wy, wz, vpx, vpy, vpz = V_WP.tolist()
        px, py, pz = M_WP[:, 3].tolist()
        rx, ry, rz = pos_x - px, pos_y - py, z_des - pz
        # v_des - v_P - w_P x r, on floats (np.cross alone costs ~25 us on 3-vectors).
        rhs = np.array(((float(vel[0]) - vpx - (wy * rz - wz * ry), float(acc[0])),
                        (float(vel[1]) - vpy - (wz * rx - wx * rz), float(acc[1])),
                        (vz - vpz - (wx * ry - wy * rx), az)))
        if stretched is not None:
            # The foot's rate relative to the pelvis is its rate relative to the hip: drop what
            # points away from the hip (DLS at the straight knee turns it into large joint rates).
            radial = stretched @ rhs
            rhs -= np.outer(stretched, np.maximum(radial, 0.0))
        # Both through one factorization: the two right-hand sides as columns.
        rates = np.zeros((6, 2))
        rates[:3, 0] = R_PW @ -w_P                 # hold the foot's orientation in world
        rates[3:] = R_PW @ rhs
        qd_d, qdd_d = m._dls(J, rates, p.ik_damping).T

        tau_id, w_comp = _swing_inverse_dynamics(m, leg, qdd_d, self._forces, px, py)
        if p.feasible_feedforward and np.any(np.abs(tau_id) > self._effort):
            tau_0, w_0 = _swing_inverse_dynamics(m, leg, np.zeros_like(qdd_d), self._forces, px, py)
            k = feasible_share(tau_0, tau_id - tau_0, self._effort)
            tau_id, w_comp = tau_0 + k * (tau_id - tau_0), w_0 + k * (w_comp - w_0)
        terminal = mode == SwingMode.TERMINAL
        kp = self._kp_terminal if terminal else self._kp
        kd = self._kd_terminal if terminal else self._kd
        tau = np.zeros(NUM_JOINTS)
        tau[6 * leg:6 * leg + 6] = tau_id + kp * (q_d - q_leg) + kd * (qd_d - v_leg)
        # The whole memory, written over the copy read above (every slot is set) and written
        # as one group: a slice assignment per piece costs less than one array made of 43
        # Python floats. R0 may be a view of this copy: assigned to itself, it is unchanged.
        memory[:_ROTATION] = (pos_x, pos_y, float(vel[0]), float(vel[1]), float(start_xy[0]), float(start_xy[1]),
                              z0, t0)
        memory[_ROTATION:_Q] = R0.reshape(9)
        memory[_Q:_Q + 6] = q_d
        memory[_Q + 6:_Q + 12] = qd_d
        memory[_Q + 12:_VZ] = qdd_d
        memory[_VZ:] = (vz, float(leg), float(mode))
        discrete_state.set_value(self._memory, memory)
        torque_group, w_comp_group, desired_group, done_group, touchdown_group = self._groups
        discrete_state.set_value(torque_group, tau)
        discrete_state.set_value(w_comp_group, w_comp)
        discrete_state.set_value(desired_group, p_des)
        discrete_state.set_value(done_group, np.array((done,)))
        discrete_state.set_value(touchdown_group, np.array((time_left,)))
