"""Swing sub-controller numerics (Sec. 4.4)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.analysis import Simulator

from m2v2.control.gait import SwingMode
from m2v2.control.support_geometry import controller_plant
from m2v2.control.swing_controller import (
    SwingController,
    SwingLegModel,
    SwingParams,
    _compose,
    bang_zero_bang_step,
    bang_zero_bang_time,
    damped_least_squares,
    feasible_share,
    interpolate_orientation,
    quintic,
    split_time,
    static_wrench_of,
    swing_height,
    swing_inverse_dynamics,
    synchronized_split,
    synchronized_step,
    within_reach,
)
from m2v2.model import Posture, joint_position_indices, standing_state

DT = 0.001


def _run(target_at, a_max=6.0, v_max=1.2, seconds=1.0):
    p, v = np.zeros(2), np.zeros(2)
    path, accel = [], []
    for k in range(int(seconds / DT)):
        p, v, a = bang_zero_bang_step(p, v, target_at(k * DT), DT, a_max, v_max)
        path.append(p.copy())
        accel.append(a.copy())
    return np.array(path), np.array(accel)


def test_trajectory_reaches_a_still_target_without_overshoot():
    target = np.array([0.3, -0.1])
    path, accel = _run(lambda t: target)
    assert np.linalg.norm(path[-1] - target) < 1e-6
    progress = path @ (target / np.linalg.norm(target))
    assert progress.max() <= np.linalg.norm(target) + 1e-9        # never past the target
    assert np.all(np.linalg.norm(accel[:-1], axis=1) <= 6.0 + 1e-9)
    speed = np.linalg.norm(np.diff(path, axis=0), axis=1) / DT
    assert speed.max() <= 1.2 + 1e-6


def test_trajectory_follows_a_target_moved_mid_swing():
    """The step target jumps sideways 0.15 s into the swing (Sec. 4.3: adjusted to the
    capture region): the reference turns toward it, acceleration stays bounded, it arrives."""
    first, second = np.array([0.3, 0.0]), np.array([0.25, -0.15])
    path, accel = _run(lambda t: first if t < 0.15 else second)
    assert np.linalg.norm(path[-1] - second) < 1e-6
    assert np.all(np.linalg.norm(accel[:-1], axis=1) <= 6.0 + 1e-9)
    late = path[int(0.6 / DT):]
    assert np.all(np.linalg.norm(late - second, axis=1) <= np.linalg.norm(late[0] - second) + 1e-9)


def test_bang_zero_bang_time_by_hand():
    """From rest: 0.2 m at 6 m/s^2 never reaches 1.2 m/s (peak sqrt(a d) = 1.10), the
    triangle takes 2 sqrt(d / a) = 0.365 s; 0.68 m (two walking step lengths) cruises:
    0.2 s up, 0.44 m at 1.2 m/s (0.367 s), 0.2 s down. Moving away at 0.5 m/s first costs
    0.083 s of braking and 2 cm."""
    z = np.zeros(2)
    assert bang_zero_bang_time(z, z, np.array([0.2, 0.0]), 6.0, 1.2) == pytest.approx(2 * math.sqrt(0.2 / 6))
    assert bang_zero_bang_time(z, z, np.array([0.0, 0.68]), 6.0, 1.2) == pytest.approx(0.4 + 0.44 / 1.2)
    away = bang_zero_bang_time(z, np.array([-0.5, 0.0]), np.array([0.2, 0.0]), 6.0, 1.2)
    assert away == pytest.approx(0.5 / 6 + 2 * math.sqrt((0.2 + 0.25 / 12) / 6))
    assert bang_zero_bang_time(np.ones(2), z, np.ones(2), 6.0, 1.2) == 0.0


@given(st.floats(0.05, 0.9), st.floats(-math.pi, math.pi), st.floats(3.0, 24.0), st.floats(0.8, 2.4))
def test_bang_zero_bang_time_is_the_generators(d, heading, a_max, v_max):
    """Along a swing of bang_zero_bang_step's reference toward a still target, from rest, the
    time it predicts every 10 ms (the continuous profile's) is the time the discrete reference
    still takes to come to rest there, within 10 % or 80 ms, while more than 0.15 s are left.
    The discrete reference, a tick past its braking curve, either snaps onto the target (what
    bang_zero_bang_time assumes) or rides just above the curve, passes the target and comes
    back (measured: up to 68 ms later). The stance controller's arrival gain reaches its cap
    k_ic below 0.15 s, so it never reads the last ticks."""
    target = d * np.array([math.cos(heading), math.sin(heading)])
    p, v, k, predicted = np.zeros(2), np.zeros(2), 0, []
    while k < 5000 and not (np.linalg.norm(p - target) < 1e-6 and np.linalg.norm(v) < 1e-6):
        if k % 10 == 0:
            predicted.append((k, bang_zero_bang_time(p, v, target, a_max, v_max)))
        p, v, _ = bang_zero_bang_step(p, v, target, DT, a_max, v_max)
        k += 1
    for at, t in predicted:
        if (k - at) * DT > 0.15:
            assert t == pytest.approx((k - at) * DT, rel=0.1, abs=0.08)


def _run_synchronized(p, v, target, a_max, v_max, seconds=1.5):
    """synchronized_step's reference, tick by tick, until it has been at rest on `target`
    for 10 ticks or `seconds` have passed: (path, rates, accelerations, predicted times
    left), the rates starting with the initial one."""
    path, rates, accel, times, resting = [], [np.asarray(v, float).copy()], [], [], 0
    for _ in range(int(seconds / DT)):
        p, v, a, left = synchronized_step(p, v, target, DT, a_max, v_max)
        path.append(p.copy())
        rates.append(v.copy())
        accel.append(a.copy())
        times.append(left)
        resting = resting + 1 if np.array_equal(p, target) and not v.any() else 0
        if resting >= 10:
            break
    return np.array(path), np.array(rates), np.array(accel), np.array(times)


def _assert_rates_follow_the_accelerations(rates, accel, a_max):
    """Every tick's rate change is its acceleration times the tick, within the limit: no
    velocity step for the joint PD to see (an axis used to be stopped on its coordinate
    whatever its speed)."""
    assert np.allclose(np.diff(rates, axis=0), accel * DT, rtol=0.0, atol=1e-12)
    assert np.all(np.linalg.norm(accel, axis=1) <= a_max * (1 + 1e-9))


@settings(deadline=None)   # ~1000 ticks of two generators an example
@given(st.floats(0.05, 0.9), st.floats(-math.pi, math.pi), st.floats(3.0, 24.0), st.floats(0.8, 2.4))
def test_synchronized_step_from_rest_is_the_straight_line(d, heading, a_max, v_max):
    """From rest to a still target the per-axis profiles, sharing the limits, are the single
    vector's straight line: within 1 mm of the segment (the shares jitter by the bisection's
    resolution as the reference goes), never back or past the target by more than 0.1 mm,
    with rates that follow the accelerations, arriving within 2 % or 5 ms of the continuous
    profile's time and of the time left it predicts at the start (the discrete reference
    rides the braking curve it can still stop on after each tick, a few ticks behind the
    continuous one). Measured by `python benchmarks/swing_generator.py` over 300 targets:
    0.24 mm off, 0 um past, arriving 0 to 2.0 ms after the profile."""
    target = d * np.array([math.cos(heading), math.sin(heading)])
    path, rates, accel, times = _run_synchronized(np.zeros(2), np.zeros(2), target, a_max, v_max)
    assert np.array_equal(path[-1], target)
    along = path @ (target / d)
    across = np.abs(path @ np.array([-target[1], target[0]]) / d)
    # (re-shared every tick, an axis could brake a little through its coordinate and come
    # back; measured: none from rest over 300 targets)
    assert across.max() < 1e-3 and np.all(np.diff(along) >= -1e-4) and along.max() <= d + 1e-4
    arrived = (int(np.argmax(np.linalg.norm(path - target, axis=1) < 1e-6)) + 1) * DT
    profile = bang_zero_bang_time(np.zeros(2), np.zeros(2), target, a_max, v_max)
    assert arrived == pytest.approx(profile, rel=0.02, abs=0.005)
    assert times[0] + DT == pytest.approx(arrived, rel=0.02, abs=0.005)   # the time left it predicts
    _assert_rates_follow_the_accelerations(rates, accel, a_max)
    # The shares move a little as the reference goes: an axis above its new share slows to it.
    assert np.max(np.linalg.norm(np.diff(path, axis=0), axis=1)) / DT <= v_max * (1 + 1e-3)


def test_synchronized_step_does_not_circle_a_target_moved_under_it():
    """A recovery step re-aimed under a fast reference (the walking push at 70 % of the swing,
    16 N s outward, scale 2: 12 m/s^2, 2.4 m/s): moving +x at 1.2 m/s, the target jumps to
    12.6 cm ahead and 26.3 cm to the side. The single vector circles it; per axis, the
    reference comes to rest on it, x braking 1.0 cm through its coordinate (too fast to stop
    on it at the share that lets y arrive as soon: 314 ms), y not passing its own, its rates
    following its accelerations, and the time it predicts (for the shares of the first tick; re-shared
    each tick it arrives a little sooner) is within 10 % of the time it takes."""
    v0, target = np.array([1.2, 0.0]), np.array([0.126, 0.263])
    path, rates, accel, times = _run_synchronized(np.zeros(2), v0, target, 12.0, 2.4, seconds=0.6)
    arrived = int(np.argmax(np.linalg.norm(path - target, axis=1) < 1e-6))
    assert 0 < arrived and np.all(np.linalg.norm(path[arrived:] - target, axis=1) < 1e-6)
    assert path[:, 0].max() <= target[0] + 0.015 and path[:, 1].max() <= target[1] + 1e-5
    _assert_rates_follow_the_accelerations(rates, accel, 12.0)
    assert times[0] == pytest.approx((arrived + 1) * DT, rel=0.1)
    p, v, single = np.zeros(2), v0.copy(), []
    for _ in range(800):
        p, v, _ = bang_zero_bang_step(p, v, target, DT, 12.0, 2.4)
        single.append(p.copy())
    single = np.array(single)
    # The single vector passes the target by more than 2 cm on both axes, swings back and
    # arrives more than 0.1 s later (measured: 2.4 and 3.8 cm, 439 against 289 ms).
    assert np.all(single.max(axis=0) > target + 0.02)
    assert int(np.argmax(np.linalg.norm(single - target, axis=1) < 1e-6)) - arrived > 100


@settings(deadline=None)
@given(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-1.5, 1.5), st.floats(-1.5, 1.5))
def test_synchronized_split_time_is_the_arrivals(gx, gy, vx, vy):
    """From any reference state the per-axis reference comes to rest on a still target, its
    rates following its accelerations (an axis too fast to stop on its coordinate brakes
    through it and comes back), and the time the split predicts is never more than 10 ms
    short of the arrival nor more than 60 ms long. It can be long: it holds the first
    tick's shares, while the reference is re-shared every tick and an axis that is done
    hands its share to the other (`python benchmarks/swing_generator.py`: 7 ms short to
    31 ms long over 600 random states at 12 m/s^2, 2.4 m/s). From rest it is the straight
    line's (the straight-line test)."""
    _, _, predicted = synchronized_split((gx, gy), (vx, vy), 12.0, 2.4)
    target = np.array([gx, gy])
    path, rates, accel, _ = _run_synchronized(np.zeros(2), np.array([vx, vy]), target, 12.0, 2.4, seconds=2.0)
    at_rest = np.linalg.norm(path - target, axis=1) < 1e-6
    assert at_rest[-1]
    _assert_rates_follow_the_accelerations(rates, accel, 12.0)
    arrived = (int(np.argmax(at_rest)) + 1) * DT if not at_rest[0] else 0.0
    assert arrived - 0.01 <= predicted <= arrived + 0.015


def test_a_target_moved_sideways_under_a_cruising_reference_gets_its_share_at_once():
    """The reference cruising +x at 1.19 m/s (of 1.2), 16 cm from its target, when the target
    moves 4.4 cm aside (a walking push 20 % into the swing, 6 m/s^2): x gives up speed at
    once and y starts, both arriving in the best time over the shares (at most 5 ms above a
    2001-share grid, ~0.25 s). With x held at its whole share while it cruised, y stood still
    until x braked, and the split predicted 0.48 s."""
    g, v = (0.16, 0.044), (1.19, 0.002)
    _, _, predicted = synchronized_split(g, v, 6.0, 1.2)
    best = min(split_time(g, v, 6.0, 1.2, t) for t in np.linspace(0.0, 0.5 * math.pi, 2001))
    assert predicted <= best + 0.005 and predicted < 0.3   # (the bisection can land between grid points)
    path, rates, accel, _ = _run_synchronized(np.zeros(2), np.array(v), np.array(g), 6.0, 1.2, seconds=0.6)
    assert accel[0][1] > 0.25 * 6.0 and accel[0][0] < 0.0   # y starts, x slows, on the first tick
    arrived = (int(np.argmax(np.linalg.norm(path - np.array(g), axis=1) < 1e-6)) + 1) * DT
    assert arrived == pytest.approx(predicted, abs=0.01)


def test_height_profile_and_quintic():
    start, target = np.zeros(2), np.array([0.3, 0.0])
    z = [swing_height(start, np.array([x, 0.0]), target, 0.0, 0.06, 1.5, 0.6, -0.01)
         for x in np.linspace(0, 0.3, 31)]
    assert z[0] == pytest.approx(0.0) and z[-1] == pytest.approx(-0.01)
    assert max(z) == pytest.approx(0.06)
    assert z[1] == pytest.approx(1.5 * 0.01)                  # take-off slope
    assert quintic(0) == 0 and quintic(1) == 1 and quintic(0.5) == pytest.approx(0.5)
    R1 = RotationMatrix.MakeZRotation(0.6).matrix()
    assert interpolate_orientation(np.eye(3), R1, 1.0) == pytest.approx(R1)
    half = interpolate_orientation(np.eye(3), R1, 0.5)
    assert half == pytest.approx(RotationMatrix.MakeZRotation(0.3).matrix())


@pytest.fixture(scope="module")
def model():
    plant = controller_plant()
    return SwingLegModel(plant)


def test_ik_converges_and_stays_finite_near_the_straight_knee(model):
    leg = 1
    q_true = np.array([0.05, -0.05, -0.3, 0.6, -0.3, 0.05])
    X_target, _ = model.foot_in_pelvis(leg, q_true)
    q, _ = model.solve_ik(leg, X_target, np.array([0, 0, -0.25, 0.5, -0.25, 0.0]), 0.03, 30)
    X, _ = model.foot_in_pelvis(leg, q)
    assert np.linalg.norm(X.translation() - X_target.translation()) < 1e-4
    # A target beyond reach (leg fully stretched and 5 cm more): finite, knee near straight.
    X_far = RigidTransform(X_target.rotation(), X_target.translation() + np.array([0, 0, -0.3]))
    q_far, J = model.solve_ik(leg, X_far, q, 0.03, 50)
    assert np.all(np.isfinite(q_far)) and q_far[3] < 0.1
    dq = damped_least_squares(J, np.ones(6), 0.03)
    assert np.all(np.isfinite(dq)) and np.linalg.norm(dq) < 1e3


def test_the_controllers_dls_is_damped_least_squares_to_the_bit(model):
    """The swing controller's DLS (SwingLegModel._dls: J J^T in a kept buffer) gives
    damped_least_squares's numbers bit for bit, for one right-hand side and for two columns,
    bent and near the straight knee."""
    rng = np.random.default_rng(5)
    for q in (np.array([0.05, -0.05, -0.3, 0.6, -0.3, 0.05]), np.array([0.0, 0.02, -0.1, 0.01, -0.05, 0.0])):
        _, J = model.foot_in_pelvis(1, q)
        for e in (rng.normal(size=6), rng.normal(size=(6, 2))):
            assert model._dls(J, e, 0.03).tobytes() == damped_least_squares(J, e, 0.03).tobytes()


def test_a_target_beyond_the_legs_reach_comes_toward_the_hip(model):
    """Within reach the target is kept; beyond it, it moves along the line to the hip until
    it is `reach` away. The straight leg's hip-to-ankle length is the model's (the thigh and
    shank of Table A1, about 0.92 m)."""
    hip = np.array([0.0, -0.09, 1.0])
    near = np.array([0.1, -0.1, 0.2])
    point, moved = within_reach(near, hip, 0.9)
    assert not moved and point is near
    far = np.array([-0.5, -0.2, 0.1])
    point, moved = within_reach(far, hip, 0.9)
    assert moved and np.linalg.norm(point - hip) == pytest.approx(0.9)
    assert np.cross(point - hip, far - hip) == pytest.approx(np.zeros(3), abs=1e-12)
    assert model.leg_length[0] == pytest.approx(model.leg_length[1]) and 0.85 < model.leg_length[0] < 1.0


def test_the_feasible_share_keeps_every_joint_within_its_limit():
    limit = np.array([50.0, 80.0])
    assert feasible_share(np.array([10.0, 0.0]), np.array([20.0, -40.0]), limit) == 1.0
    k = feasible_share(np.array([10.0, -20.0]), np.array([80.0, -120.0]), limit)
    assert k == pytest.approx(0.5)        # joint 1 reaches -80 at k = 0.5, joint 0 stays within
    assert np.all(np.abs(np.array([10.0, -20.0]) + k * np.array([80.0, -120.0])) <= limit + 1e-12)
    # A bias already beyond its limit does not stop the other joints.
    assert feasible_share(np.array([60.0, 0.0]), np.array([10.0, 40.0]), limit) == 1.0


def test_inverse_dynamics_agrees_with_drake(model):
    """At rest, W_comp (the swing leg's demand) plus what holds the body and stance leg up is
    Drake's floating-joint wrench; moving, the swing joints' torques are Drake's
    M vdot + C v - tau_g rows."""
    plant, ctx = model.plant, model.context
    x = standing_state(plant, plant.GetModelInstanceByName("m2v2"), Posture(), ground_clearance=0.0)
    plant.SetPositionsAndVelocities(ctx, x)
    forces = MultibodyForces(plant)
    tau, w_comp = swing_inverse_dynamics(model, 1, np.zeros(6), forces)
    p_body = x[4:7]
    swing_static = static_wrench_of(plant, ctx, model.links[1], p_body)
    assert w_comp == pytest.approx(swing_static, abs=1e-9)
    assert tau == pytest.approx(-plant.CalcGravityGeneralizedForces(ctx)[model.leg_v[1]], abs=1e-9)
    # Moving: compare with M vdot + C v - tau_g.
    v = np.zeros(plant.num_velocities())
    v[model.leg_v[1]] = [0.2, -0.5, 1.0, -2.0, 0.7, 0.3]
    plant.SetVelocities(ctx, v)
    qdd = np.array([1.0, -2.0, 5.0, -8.0, 3.0, 1.0])
    tau, _ = swing_inverse_dynamics(model, 1, qdd, forces)
    vdot = np.zeros(plant.num_velocities())
    vdot[model.leg_v[1]] = qdd
    expected = (plant.CalcMassMatrix(ctx) @ vdot + plant.CalcBiasTerm(ctx)
                - plant.CalcGravityGeneralizedForces(ctx))[model.leg_v[1]]
    assert tau == pytest.approx(expected, rel=1e-9, abs=1e-9)


def test_float_rotations_equal_drakes():
    """The swing controller's rotation helpers against the pydrake calls they replaced."""
    from pydrake.common.eigen_geometry import AngleAxis
    from pydrake.math import RollPitchYaw

    from m2v2.control.swing_controller import pose_error, rotation_vector, z_rotation
    rng = np.random.default_rng(7)
    for k in range(300):
        scale = (3.0, 0.3, 1e-3, 1e-7)[k % 4]
        R0 = RollPitchYaw(rng.uniform(-1, 1, 3)).ToRotationMatrix().matrix()
        R1 = RollPitchYaw(rng.uniform(-1, 1, 3) * scale).ToRotationMatrix().matrix() @ R0
        rel = RotationMatrix(R0.T @ R1).ToAngleAxis()
        assert rotation_vector(R0.T @ R1) == pytest.approx(rel.axis() * rel.angle(), abs=1e-12)
        s = rng.uniform(0, 1)
        expected = R0 @ RotationMatrix(AngleAxis(rel.angle() * quintic(s), rel.axis())).matrix()
        assert interpolate_orientation(R0, R1, s) == pytest.approx(expected, abs=1e-12)
        yaw = rng.uniform(-3, 3)
        assert np.array_equal(z_rotation(yaw), RotationMatrix.MakeZRotation(yaw).matrix())
        X0 = RigidTransform(RotationMatrix(R0), rng.normal(size=3))
        X1 = RigidTransform(RotationMatrix(R1), rng.normal(size=3))
        err = X1.rotation().multiply(X0.rotation().inverse()).ToAngleAxis()
        assert pose_error(X0, X1) == pytest.approx(
            np.concatenate([err.axis() * err.angle(), X1.translation() - X0.translation()]), abs=1e-12)
    # Half a turn: the angle is pi either way round.
    assert np.linalg.norm(rotation_vector(RotationMatrix.MakeZRotation(np.pi).matrix())) == pytest.approx(np.pi)


def _swing_context(swing, x, legs, mode, target):
    """A context of `swing` with its inputs fixed: the estimated state, legs in stance, the
    SwingMode and the step target (ankle x, y [m], yaw [rad])."""
    ctx = swing.CreateDefaultContext()
    swing.GetInputPort("estimated_state").FixValue(ctx, x)
    swing.GetInputPort("legs_in_stance").FixValue(ctx, legs)
    swing.GetInputPort("swing_mode").FixValue(ctx, [float(mode)])
    swing.GetInputPort("step_target").FixValue(ctx, target)
    return ctx


def test_speed_scale_input_makes_the_step_reference_faster():
    """The optional `speed_scale` input (walking's recovery step): the same step from the
    same standing state covers more ground in 0.15 s at 2x the limits than unconnected (1x),
    where the bang-zero-bang reference moves 0.5 a t^2 = 6.75 cm, and twice that at 2x."""
    plant = controller_plant()
    x0 = standing_state(plant, plant.GetModelInstanceByName("m2v2"), Posture(), ground_clearance=0.0)
    travelled = []
    for scale in (None, 2.0):
        swing = SwingController(plant, DT)
        ctx = _swing_context(swing, x0, [1.0, 0.0], SwingMode.STEP, [1.0, -0.1, 0.0])
        if scale is not None:
            swing.GetInputPort("speed_scale").FixValue(ctx, [scale])
        sim = Simulator(swing, ctx)
        sim.AdvanceTo(0.001)
        start = swing.GetOutputPort("swing_foot_desired").Eval(sim.get_context())[:2].copy()
        sim.AdvanceTo(0.151)
        travelled.append(np.linalg.norm(swing.GetOutputPort("swing_foot_desired").Eval(sim.get_context())[:2] - start))
    assert travelled[0] == pytest.approx(0.5 * 6.0 * 0.15 ** 2, rel=0.05)
    assert travelled[1] == pytest.approx(2 * travelled[0], rel=0.05)


def test_time_to_touchdown_counts_down_while_stepping_and_is_nan_otherwise():
    """The `time_to_touchdown` output: NaN while the foot is held or no leg swings; stepping
    toward a still target 0.4 m ahead it is bang_zero_bang_time of the reference, counting
    down 0.1 s per 0.1 s of the swing."""
    plant = controller_plant()
    x0 = standing_state(plant, plant.GetModelInstanceByName("m2v2"), Posture(), ground_clearance=0.0)
    swing = SwingController(plant, DT)
    ctx = _swing_context(swing, x0, [1.0, 0.0], SwingMode.HOLD, [0.4, -0.1, 0.0])
    sim = Simulator(swing, ctx)
    out = lambda: float(swing.GetOutputPort("time_to_touchdown").Eval(sim.get_context())[0])  # noqa: E731
    sim.AdvanceTo(0.0105)
    assert math.isnan(out())
    swing.GetInputPort("swing_mode").FixValue(sim.get_context(), [float(SwingMode.STEP)])
    sim.AdvanceTo(0.0205)
    first = out()
    assert first == pytest.approx(bang_zero_bang_time(np.zeros(2), np.zeros(2), np.array([0.4, 0.0]), 6.0, 1.2),
                                  abs=0.03)
    sim.AdvanceTo(0.1205)
    assert out() == pytest.approx(first - 0.1, abs=0.02)
    swing.GetInputPort("legs_in_stance").FixValue(sim.get_context(), [1.0, 1.0])
    sim.AdvanceTo(0.1255)
    assert math.isnan(out())


def test_the_raw_transform_product_is_multiplys_to_the_bit():
    """_compose (RigidTransform.multiply without pydrake's reshaping wrapper) gives the same
    transform as multiply, bit for bit. (On a pydrake whose multiply has no wrapper, _compose
    is multiply itself and there is nothing to compare.)"""
    if _compose is RigidTransform.multiply:
        pytest.skip("this pydrake's RigidTransform.multiply has no Python wrapper")
    rng = np.random.default_rng(3)
    for _ in range(50):
        X, Y = (RigidTransform(RotationMatrix.MakeZRotation(rng.normal()).multiply(
            RotationMatrix.MakeXRotation(rng.normal())), rng.normal(size=3)) for _ in range(2))
        assert _compose(X.inverse(), Y).GetAsMatrix34().tobytes() == X.inverse().multiply(Y).GetAsMatrix34().tobytes()


def test_a_tick_without_a_swing_writes_the_idle_outputs_once_and_keeps_the_rest():
    """After a hold, a tick with no swing leg (double support) sets the swing torque and W_comp
    to zero, trajectory_done to 0, time_to_touchdown to NaN and the memory's leg and mode to
    -1 and NONE, and leaves the rest of the memory as the hold left it; the next such tick
    changes no bit of any group. Pre-swing writes its hip torque the same way."""
    plant = controller_plant()
    x0 = standing_state(plant, plant.GetModelInstanceByName("m2v2"), Posture(), ground_clearance=0.0)
    swing = SwingController(plant, DT)
    ctx = _swing_context(swing, x0, [1.0, 0.0], SwingMode.HOLD, [0.4, -0.1, 0.0])
    sim = Simulator(swing, ctx)
    sim.AdvanceTo(0.0205)
    groups = lambda: [sim.get_context().get_discrete_state(i).value().copy()  # noqa: E731
                      for i in range(swing.num_discrete_state_groups())]
    held = groups()
    assert np.any(held[1] != 0.0)   # the hold's swing torque
    swing.GetInputPort("legs_in_stance").FixValue(sim.get_context(), [1.0, 1.0])
    sim.AdvanceTo(0.0215)
    idle = groups()
    memory, torque, w_comp, desired, done, touchdown = idle
    assert memory[-2:].tolist() == [-1.0, float(SwingMode.NONE)]
    assert memory[:-2].tobytes() == held[0][:-2].tobytes()
    assert torque.tobytes() == np.zeros(12).tobytes() and w_comp.tobytes() == np.zeros(6).tobytes()
    assert done.tolist() == [0.0] and math.isnan(touchdown[0])
    assert desired.tobytes() == held[3].tobytes()
    sim.AdvanceTo(0.0255)
    assert all(a.tobytes() == b.tobytes() for a, b in zip(groups(), idle))
    swing.GetInputPort("legs_in_stance").FixValue(sim.get_context(), [1.0, 0.0])
    swing.GetInputPort("swing_mode").FixValue(sim.get_context(), [float(SwingMode.PRE_SWING)])
    sim.AdvanceTo(0.0265)
    expected = np.zeros(12)
    expected[6 * 1 + 2] = SwingParams().pre_swing_hip_torque
    after = groups()
    assert after[1].tobytes() == expected.tobytes()
    assert all(a.tobytes() == b.tobytes() for k, (a, b) in enumerate(zip(after, idle)) if k != 1)


def test_the_knee_floor_starts_a_straight_rear_legs_swing_bent():
    """A rear leg pulled straight (knee 0, hip extended 0.36 rad, ankle -0.40) begins its swing
    toward a step 0.7 m ahead. At the straight knee the leg's length does not change with the
    knee to first order, so the IK warm-started there barely bends it on the first tick: a few
    N m of knee torque. Started from a knee bent ik_knee_floor = 0.1 rad, it bends it at once:
    hundreds of N m of flexion (positive), the swing's gains of walking."""
    plant = controller_plant()
    instance = plant.GetModelInstanceByName("m2v2")
    x = standing_state(plant, instance, Posture(), ground_clearance=0.0)
    iq = joint_position_indices(plant, instance)
    x[iq[2]], x[iq[3]], x[iq[4]] = 0.36, 0.0, -0.40      # the left leg's hip pitch, knee, ankle pitch
    knee = []
    for floor in (0.0, 0.1):
        params = SwingParams(kp=[100.0, 1000.0, 1500.0, 1500.0, 15.0, 15.0],
                             kd=[1.0, 20.0, 40.0, 20.0, 0.15, 0.15], ik_knee_floor=floor)
        swing = SwingController(plant, DT, params)
        ctx = _swing_context(swing, x, [0.0, 1.0], SwingMode.STEP, [0.4, 0.09, 0.0])
        sim = Simulator(swing, ctx)
        sim.AdvanceTo(0.0015)
        knee.append(float(swing.GetOutputPort("swing_torque").Eval(sim.get_context())[3]))
    assert abs(knee[0]) < 20.0
    assert knee[1] > 200.0
