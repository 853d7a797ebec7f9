"""StateEstimator through its ports: against the two-pass Jacobian computation it replaced
(feet on their fixed contact reference points), and on a foot that rolls onto its toes."""

import numpy as np
import pytest
from pydrake.math import RollPitchYaw
from pydrake.multibody.tree import JacobianWrtVariable

from m2v2.control.support_geometry import controller_plant
from m2v2.estimation.state_estimator import (
    SOLE_CORNERS,
    StateEstimator,
    StateEstimatorParams,
    grounded_weights,
    rolling_contact_point,
    upright_weights,
)
from m2v2.model import (
    FOOT_BODIES,
    JOINT_NAMES,
    NUM_JOINTS,
    Posture,
    Side,
    contact_reference_point_in_foot,
    joint_position_indices,
    joint_velocity_indices,
    standing_state,
)


def _reference(plant, instance, previous, anchors, previous_contact, quat, w, joints, contact, dt, alpha):
    """The estimator's update as first written: pelvis at the origin for the feet (positions
    and translational Jacobians), then a second pass at the estimate for the CoM."""
    ctx = plant.CreateDefaultContext()
    nq, nv = plant.num_positions(), plant.num_velocities()
    iq, iv = joint_position_indices(plant, instance), joint_velocity_indices(plant, instance)
    point = contact_reference_point_in_foot().reshape(3, 1)
    frames = [plant.GetBodyByName(FOOT_BODIES[s]).body_frame() for s in Side]
    q, v = np.zeros(nq), np.zeros(nv)
    q[:4], q[iq] = quat, joints[:NUM_JOINTS]
    v[:3], v[iv] = w, joints[NUM_JOINTS:]
    plant.SetPositions(ctx, q)
    plant.SetVelocities(ctx, v)
    W = plant.world_frame()
    rel_p = [plant.CalcPointsPositions(ctx, f, point, W)[:, 0] for f in frames]
    rel_v = [plant.CalcJacobianTranslationalVelocity(ctx, JacobianWrtVariable.kV, f, point, W, W) @ v
             for f in frames]
    anchors = anchors.copy()
    for i in range(2):
        if contact[i] and not previous_contact[i]:
            anchors[i] = previous[4:7] + rel_p[i]
    pelvis_p = np.mean([anchors[i] - rel_p[i] for i in range(2) if contact[i]], axis=0)
    raw = np.mean([-rel_v[i] for i in range(2) if contact[i]], axis=0)
    pelvis_v = previous[nq + 3:nq + 6] + alpha * (raw - previous[nq + 3:nq + 6])
    q[4:7], v[3:6] = pelvis_p, pelvis_v
    plant.SetPositions(ctx, q)
    plant.SetVelocities(ctx, v)
    return (np.concatenate([q, v]), plant.CalcCenterOfMassPositionInWorld(ctx),
            plant.CalcCenterOfMassTranslationalVelocityInWorld(ctx), anchors)


@pytest.mark.parametrize("contact", [(1, 1), (1, 0), (0, 1)])
def test_update_equals_the_two_pass_jacobian_computation(contact):
    plant = controller_plant()
    instance = plant.GetModelInstanceByName("m2v2")
    x0 = standing_state(plant, instance, Posture())
    est = StateEstimator(plant, instance, 0.001, x0, StateEstimatorParams(rolling_contact=0.0, feet_on_ground=False))
    ctx = est.CreateDefaultContext()
    rng = np.random.default_rng(1)
    q = RollPitchYaw(0.05, -0.08, 0.3).ToQuaternion()
    quat = np.array([q.w(), q.x(), q.y(), q.z()])
    w = rng.normal(0, 0.3, 3)
    joints = np.concatenate([Posture().joint_positions() + rng.normal(0, 0.05, NUM_JOINTS),
                             rng.normal(0, 0.5, NUM_JOINTS)])
    est.GetInputPort("pelvis_orientation").FixValue(ctx, quat)
    est.GetInputPort("pelvis_angular_velocity").FixValue(ctx, w)
    est.GetInputPort("joint_state").FixValue(ctx, joints)
    est.GetInputPort("feet_in_contact").FixValue(ctx, np.array(contact, dtype=float))
    # One update from the initial state, then a second (anchors kept, feet now known).
    previous_contact = np.ones(2, dtype=bool)
    ctx_ref = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(ctx_ref, x0)
    anchors = np.array([plant.CalcPointsPositions(
        ctx_ref, plant.GetBodyByName(FOOT_BODIES[s]).body_frame(),
        contact_reference_point_in_foot().reshape(3, 1), plant.world_frame())[:, 0] for s in Side])
    previous = x0
    alpha = 1.0 - np.exp(-2 * np.pi * 25.0 * 0.001)
    for _ in range(2):
        updated = est.EvalUniquePeriodicDiscreteUpdate(ctx)
        ctx.SetDiscreteState(updated)
        x, com, com_v, anchors = _reference(plant, instance, previous, anchors, previous_contact, quat, w,
                                            joints, np.array(contact) > 0.5, 0.001, alpha)
        previous, previous_contact = x, np.array(contact) > 0.5
        assert est.GetOutputPort("estimated_state").Eval(ctx) == pytest.approx(x, abs=1e-12)
        assert est.GetOutputPort("com").Eval(ctx) == pytest.approx(com, abs=1e-12)
        assert est.GetOutputPort("com_velocity").Eval(ctx) == pytest.approx(com_v, abs=1e-12)
    assert not est.HasAnyDirectFeedthrough()


def test_rolling_contact_point_is_the_edge_or_corner_the_sole_stands_on():
    flat = np.eye(3)
    assert rolling_contact_point(flat, 0.0002) == pytest.approx(contact_reference_point_in_foot(), abs=1e-12)
    toes_down = RollPitchYaw(0, 0.2, 0.4).ToRotationMatrix().matrix()   # +pitch lowers +x
    toe_edge = SOLE_CORNERS[SOLE_CORNERS[:, 0] == SOLE_CORNERS[:, 0].max()].mean(axis=0)
    assert rolling_contact_point(toes_down, 0.0002) == pytest.approx(toe_edge, abs=1e-9)
    heel_down = RollPitchYaw(0, -0.1, 0).ToRotationMatrix().matrix()
    heel_edge = SOLE_CORNERS[SOLE_CORNERS[:, 0] == SOLE_CORNERS[:, 0].min()].mean(axis=0)
    assert rolling_contact_point(heel_down, 0.0002) == pytest.approx(heel_edge, abs=1e-9)
    on_a_corner = RollPitchYaw(0.1, 0.1, 0).ToRotationMatrix().matrix()
    z = SOLE_CORNERS @ on_a_corner[2]
    assert rolling_contact_point(on_a_corner, 0.0002) == pytest.approx(SOLE_CORNERS[np.argmin(z)], abs=1e-9)
    assert rolling_contact_point(toes_down, 0.0) == pytest.approx(contact_reference_point_in_foot())


def test_a_foot_rolling_on_its_toes_gives_the_velocity_of_its_toe_edge():
    """The left foot stands pitched onto its toes and the ankle keeps pitching it: the pelvis
    moves as the toe edge (which stays put) says, not as the sole's centroid (which rises and
    moves back) would."""
    plant = controller_plant()
    instance = plant.GetModelInstanceByName("m2v2")
    x0 = standing_state(plant, instance, Posture())
    est = StateEstimator(plant, instance, 0.001, x0, StateEstimatorParams(velocity_cutoff=0.0, rolling_contact=0.0002))
    ctx = est.CreateDefaultContext()
    iq, iv = joint_position_indices(plant, instance), joint_velocity_indices(plant, instance)
    joints_q = Posture().joint_positions().copy()
    joints_v = np.zeros(NUM_JOINTS)
    # Pitch the left ankle so that the foot's toes point down, and keep pitching it.
    pitch = JOINT_NAMES.index("l_ankle_pitch")
    joints_q[pitch] += 0.25
    joints_v[pitch] = 1.0
    quat = np.array([1.0, 0, 0, 0])
    est.GetInputPort("pelvis_orientation").FixValue(ctx, quat)
    est.GetInputPort("pelvis_angular_velocity").FixValue(ctx, np.zeros(3))
    est.GetInputPort("joint_state").FixValue(ctx, np.concatenate([joints_q, joints_v]))
    est.GetInputPort("feet_in_contact").FixValue(ctx, np.array([1.0, 0.0]))
    ctx.SetDiscreteState(est.EvalUniquePeriodicDiscreteUpdate(ctx))
    v_est = est.GetOutputPort("estimated_state").Eval(ctx)[plant.num_positions():][3:6]

    # The truth by Jacobians, pelvis at the origin: the toe edge that is lowest.
    c = plant.CreateDefaultContext()
    q, v = np.zeros(plant.num_positions()), np.zeros(plant.num_velocities())
    q[:4], q[iq], v[iv] = quat, joints_q, joints_v
    plant.SetPositions(c, q)
    plant.SetVelocities(c, v)
    foot = plant.GetBodyByName(FOOT_BODIES[Side.LEFT]).body_frame()
    R = plant.CalcRelativeTransform(c, plant.world_frame(), foot).rotation().matrix()
    z = SOLE_CORNERS @ R[2]
    edge = SOLE_CORNERS[np.argsort(z)[:2]].mean(axis=0)
    assert edge[0] == pytest.approx(SOLE_CORNERS[:, 0].max())        # it is the toe edge
    W = plant.world_frame()

    def point_velocity(p):
        J = plant.CalcJacobianTranslationalVelocity(c, JacobianWrtVariable.kV, foot, p.reshape(3, 1), W, W)
        return J @ v

    assert v_est == pytest.approx(-point_velocity(edge), abs=1e-9)
    centroid = -point_velocity(contact_reference_point_in_foot())
    assert np.linalg.norm(centroid - v_est) > 0.05     # the fixed point would be 5+ cm/s off


def test_a_stance_foot_above_the_other_counts_for_nothing():
    """Both feet in contact; the left one's standing point 3 cm above the right one's: on flat
    ground it has left it, so the right foot alone places the pelvis. Within the tolerance,
    or with one foot in contact, the weights stay as they are."""
    weight, contact = np.array([0.5, 0.5]), np.array([True, True])
    rel_p = np.array([[0.0, 0.1, -0.87], [0.0, -0.1, -0.90]])
    assert grounded_weights(weight, rel_p, contact, 0.01) == pytest.approx([0.0, 0.5])
    assert grounded_weights(weight, rel_p, contact, 0.05) == pytest.approx(weight)
    assert grounded_weights(np.array([1.0, 0.0]), rel_p, np.array([True, False]), 0.01) == pytest.approx([1.0, 0.0])
    # The other foot still settling (weight 0): nothing to fall back on, keep the weights.
    assert grounded_weights(np.array([1.0, 0.0]), rel_p, contact, 0.01) == pytest.approx([1.0, 0.0])


def test_a_stance_foot_rolled_onto_its_edge_counts_for_nothing():
    """The right foot rolled 0.3 rad about its length, the left flat: the left alone counts.
    Pitched (heel or toe) by 0.3 rad, as a walking foot is, it still counts."""
    weight, contact = np.array([0.5, 0.5]), np.array([True, True])
    flat = np.eye(3)
    rolled = RollPitchYaw(-0.3, 0.0, 0.2).ToRotationMatrix().matrix()
    pitched = RollPitchYaw(0.0, 0.3, 0.2).ToRotationMatrix().matrix()
    assert upright_weights(weight, np.array([flat, rolled]), contact, 0.1) == pytest.approx([0.5, 0.0])
    assert upright_weights(weight, np.array([flat, pitched]), contact, 0.1) == pytest.approx(weight)
    assert upright_weights(weight, np.array([rolled, rolled]), contact, 0.1) == pytest.approx(weight)


def test_a_lifted_stance_foot_is_no_anchor_with_heights_carried_over():
    """feet_on_ground off (the balancing estimator): both feet in contact, the right knee
    bent 0.1 rad so that the right foot rises off the ground while the left leg, and so the
    pelvis, stay put. With lift_tolerance the left foot alone places the pelvis, where it
    is; without, the pelvis estimate goes half-way toward what the raised foot says."""
    plant = controller_plant()
    instance = plant.GetModelInstanceByName("m2v2")
    x0 = standing_state(plant, instance, Posture())
    joints_q = Posture().joint_positions().copy()
    joints_q[JOINT_NAMES.index("r_knee")] += 0.1
    pelvis = {}
    for tolerance in (0.0, 0.005):
        est = StateEstimator(plant, instance, 0.001, x0,
                             StateEstimatorParams(velocity_cutoff=0.0, lift_tolerance=tolerance))
        ctx = est.CreateDefaultContext()
        est.GetInputPort("pelvis_orientation").FixValue(ctx, x0[:4])
        est.GetInputPort("pelvis_angular_velocity").FixValue(ctx, np.zeros(3))
        est.GetInputPort("joint_state").FixValue(ctx, np.concatenate([joints_q, np.zeros(NUM_JOINTS)]))
        est.GetInputPort("feet_in_contact").FixValue(ctx, np.ones(2))
        ctx.SetDiscreteState(est.EvalUniquePeriodicDiscreteUpdate(ctx))
        pelvis[tolerance] = est.GetOutputPort("estimated_state").Eval(ctx)[4:7]
    assert pelvis[0.005] == pytest.approx(x0[4:7], abs=1e-9)
    assert np.linalg.norm(pelvis[0.0] - x0[4:7]) > 0.005


def test_foothold_correction_is_the_smallest_shift_onto_every_hold():
    """Each foot's reference point must lie in its hold; the shift is the least that does it
    for all at once, none when they already do, and the first foot's alone when they cannot
    all be met."""
    from shapely.geometry import box

    from m2v2.estimation.state_estimator import foothold_correction
    hold = box(0.0, 0.0, 0.1, 0.1)
    assert foothold_correction([np.array([0.05, 0.05])], [hold]) == pytest.approx([0.0, 0.0])
    assert foothold_correction([np.array([0.13, 0.05])], [hold]) == pytest.approx([-0.03, 0.0])
    # The second foot on its hold's front edge: the first may go back only by moving both.
    other = box(0.3, -0.3, 0.5, -0.1)
    d = foothold_correction([np.array([0.13, 0.12]), np.array([0.49, -0.2])], [hold, other])
    assert d == pytest.approx([-0.03, -0.02])
    # The other foot would have to leave its hold: the first foot's correction alone.
    tight = box(0.49, -0.3, 0.5, -0.1)
    d = foothold_correction([np.array([0.13, 0.05]), np.array([0.40, -0.2])], [hold, tight])
    assert d == pytest.approx([-0.03, 0.0])
    assert foothold_correction([], []) == pytest.approx([0.0, 0.0])


def _lift_and_land_left(est, x0, steps: int = 45):
    """Both feet down, the left lifted for one tick and landed again (1 ms ticks); returns
    the context after `steps` more ticks (the left foot settles 30 ms after landing)."""
    ctx = est.CreateDefaultContext()
    est.GetInputPort("pelvis_orientation").FixValue(ctx, x0[:4])
    est.GetInputPort("pelvis_angular_velocity").FixValue(ctx, np.zeros(3))
    est.GetInputPort("joint_state").FixValue(ctx, np.concatenate([Posture().joint_positions(), np.zeros(NUM_JOINTS)]))
    for k in range(steps):
        ctx.SetTime(0.001 * k)
        est.GetInputPort("feet_in_contact").FixValue(ctx, np.array([0.0 if k == 1 else 1.0, 1.0]))
        ctx.SetDiscreteState(est.EvalUniquePeriodicDiscreteUpdate(ctx))
    return ctx


def test_a_settled_foot_off_its_known_stone_moves_the_estimate_back_onto_it():
    """The robot standing; the left foot's stone ends 3 cm short of where the estimate puts
    the left sole's front (a drift of 3 cm), the right foot's stone is large. Once the
    re-landed left foot has settled, the whole estimate moves back by 3 cm less the 5 mm
    slack, and terrain_correction says so. Without stones (flat ground) or with the
    correction off: no terrain_correction port and no shift."""
    from m2v2.terrain import SteppingStones, Stone, sole_about_reference, stone_tops
    plant = controller_plant()
    instance = plant.GetModelInstanceByName("m2v2")
    x0 = standing_state(plant, instance, Posture())
    ctx0 = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(ctx0, x0)
    refs = [plant.EvalBodyPoseInWorld(ctx0, plant.GetBodyByName(FOOT_BODIES[s])).multiply(
        contact_reference_point_in_foot()) for s in Side]
    front = sole_about_reference(0.0)[:, 0].max()
    left, right = refs[Side.LEFT], refs[Side.RIGHT]
    # Left stone 0.30 m long: its front edge 3 cm behind the estimated sole's front.
    stones = SteppingStones(stones=[Stone([left[0] + front - 0.03 - 0.15, left[1]], [0.30, 0.24]),
                                    Stone([right[0], right[1]], [0.60, 0.24])])
    params = StateEstimatorParams(velocity_cutoff=0.0)
    est = StateEstimator(plant, instance, 0.001, x0, params, stone_tops=stone_tops(stones))
    ctx = _lift_and_land_left(est, x0)
    shift = est.GetOutputPort("estimated_state").Eval(ctx)[4:7] - x0[4:7]
    assert shift == pytest.approx([-0.025, 0.0, 0.0], abs=1e-6)
    assert est.GetOutputPort("terrain_correction").Eval(ctx) == pytest.approx([-0.025, 0.0], abs=1e-6)
    # Before the left foot has settled (30 ms after landing at 2 ms): no shift yet.
    early = _lift_and_land_left(est, x0, steps=30)
    assert est.GetOutputPort("estimated_state").Eval(early)[4:7] == pytest.approx(x0[4:7], abs=1e-9)
    for off in (StateEstimator(plant, instance, 0.001, x0, params),
                StateEstimator(plant, instance, 0.001, x0, StateEstimatorParams(velocity_cutoff=0.0,
                               anchor_on_stones=False), stone_tops=stone_tops(stones))):
        assert not off.HasOutputPort("terrain_correction")
        ctx = _lift_and_land_left(off, x0)
        assert off.GetOutputPort("estimated_state").Eval(ctx)[4:7] == pytest.approx(x0[4:7], abs=1e-9)


def test_a_newer_foot_that_slides_in_double_support_takes_the_slide():
    """Both feet down, the left landed later. Their standing points 4 mm further apart in x
    than their anchors: the left anchor moves by those 4 mm, the right stays. Within the
    tolerance, with one foot up, or with the tolerance 0 (off): unchanged."""
    from m2v2.estimation.state_estimator import absorb_new_foot_slip
    anchors = np.array([[0.35, 0.1, 0.0], [0.0, -0.1, 0.0]])
    rel_p = np.array([[0.204, 0.1, -0.9], [-0.15, -0.1, -0.9]])    # 0.354 apart, anchors 0.35
    since, both = np.array([2.0, 1.0]), np.array([True, True])
    out = absorb_new_foot_slip(anchors, rel_p, since, both, 0.001)
    assert out[0] == pytest.approx([0.354, 0.1, 0.0]) and out[1] == pytest.approx(anchors[1])
    # The right foot the newer: it takes the slide the other way.
    out = absorb_new_foot_slip(anchors, rel_p, np.array([1.0, 2.0]), both, 0.001)
    assert out[1] == pytest.approx([-0.004, -0.1, 0.0]) and out[0] == pytest.approx(anchors[0])
    for tol, contact in ((0.005, both), (0.001, np.array([True, False])), (0.0, both)):
        assert absorb_new_foot_slip(anchors, rel_p, since, contact, tol) == pytest.approx(anchors)


def test_a_landed_foot_that_slides_moves_its_anchor_not_the_pelvis():
    """Through the ports: the left foot lifted and landed again and settled in; then the
    left hip flexes so that the left foot's standing point moves about 1 cm forward
    relative to the pelvis, while the right leg is unchanged. Still feet would mean
    the pelvis moved: averaged over both feet it moves half-way. With new_foot_slip the
    left foot (the newer) has slid, and the pelvis stays where the right foot puts it."""
    plant = controller_plant()
    instance = plant.GetModelInstanceByName("m2v2")
    x0 = standing_state(plant, instance, Posture())
    joints = np.concatenate([Posture().joint_positions(), np.zeros(NUM_JOINTS)])
    slid = joints.copy()
    slid[JOINT_NAMES.index("l_hip_pitch")] -= 0.011    # the left foot about 1 cm forward
    pelvis = {}
    for tolerance in (0.0, 0.002):
        est = StateEstimator(plant, instance, 0.001, x0, StateEstimatorParams(velocity_cutoff=0.0,
                                                                               new_foot_slip=tolerance))
        ctx = _lift_and_land_left(est, x0, steps=100)
        before = est.GetOutputPort("estimated_state").Eval(ctx)[4:7].copy()
        est.GetInputPort("joint_state").FixValue(ctx, slid)
        ctx.SetTime(0.1)
        ctx.SetDiscreteState(est.EvalUniquePeriodicDiscreteUpdate(ctx))
        pelvis[tolerance] = est.GetOutputPort("estimated_state").Eval(ctx)[4:7] - before
    assert abs(pelvis[0.0][0]) > 0.003                       # half of the left foot's 1 cm
    assert pelvis[0.002][:2] == pytest.approx(np.zeros(2), abs=2e-4)


def test_the_heading_loop_learns_a_constant_gyro_bias_and_leaves_no_yaw_error():
    """The IMU's yaw drifting at a gyro z bias of 0.3 mrad/s and the feet holding theirs:
    with the integral the correction cancels the drift (error under 0.01 mrad after 20 s,
    the bias learnt to 1 %); proportional alone it leaves bias / kp; the error that
    heading_error reports is the weighted, wrapped mean of the feet's."""
    from m2v2.estimation.state_estimator import heading_error, heading_step
    bias, dt = 3e-4, 0.001
    for kp, ki in ((2.0, 1.0), (2.0, 0.0)):
        c = integral = 0.0
        for k in range(20000):
            yaw = bias * k * dt + c                      # the estimate: the IMU's yaw, corrected
            c, integral = heading_step(c, integral, heading_error(np.array([yaw, yaw]), np.zeros(2),
                                                                  np.array([0.5, 0.5])), dt, kp, ki)
        if ki > 0:
            assert abs(bias * 20.0 + c) < 1e-5 and -ki * integral == pytest.approx(bias, rel=0.01)
        else:
            assert bias * 20.0 + c == pytest.approx(bias / kp, rel=0.01)
    # Weighted and wrapped: the left foot 0.1 rad off, the right (weight 0) ignored; across pi.
    assert heading_error(np.array([0.1, 3.0]), np.zeros(2), np.array([1.0, 0.0])) == pytest.approx(-0.1)
    assert heading_error(np.array([np.pi - 0.01, 0.0]), np.array([-np.pi + 0.01, 0.0]),
                         np.array([1.0, 0.0])) == pytest.approx(0.02)
    assert heading_error(np.array([0.1, 0.2]), np.zeros(2), np.zeros(2)) == 0.0


def test_turn_about_z_is_a_world_yaw_premultiplied():
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RotationMatrix

    from m2v2.estimation.state_estimator import turn_about_z
    R = RotationMatrix(RollPitchYaw(0.1, -0.2, 0.3))
    q = R.ToQuaternion().wxyz()
    out, w = turn_about_z(q, np.array([1.0, 0.0, 0.5]), 0.4)
    expected = RotationMatrix.MakeZRotation(0.4).multiply(R)
    assert RotationMatrix(Quaternion(out)).matrix() == pytest.approx(expected.matrix(), abs=1e-12)
    assert w == pytest.approx([np.cos(0.4), np.sin(0.4), 0.5])


def _yaw_of(x):
    """The pelvis yaw [rad] of a state x whose first four entries are its quaternion."""
    w, qx, qy, qz = x[:4]
    return float(np.arctan2(2 * (w * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz)))


def test_a_drifting_imu_yaw_is_held_to_the_single_stance_foot_and_not_in_double_support():
    """Through the ports, standing on the left foot: the IMU's yaw drifts at 0.3 mrad/s (its
    angular velocity says so too). With heading_kp, heading_ki the estimated pelvis yaw stays
    within 0.1 mrad of the foot's after 10 s (off: 3 mrad, the drift), the bias is learnt and
    taken out of the yaw rate; the output is declared only when the loop is on. Then the
    right foot lands and the IMU's yaw jumps 5 mrad: in the double support (0.1 s) and for
    heading_settle_time after the right foot's touchdown the estimate follows it (the feet
    are re-anchored); standing on the right foot after that, it is not pulled back."""
    plant = controller_plant()
    instance = plant.GetModelInstanceByName("m2v2")
    x0 = standing_state(plant, instance, Posture())
    joints = np.concatenate([Posture().joint_positions(), np.zeros(NUM_JOINTS)])
    dt, bias, n = 0.002, 3e-4, 5000

    def tick(est, ctx, k, contact, jump=0.0):
        ctx.SetTime(dt * k)
        est.GetInputPort("feet_in_contact").FixValue(ctx, np.array(contact, dtype=float))
        est.GetInputPort("pelvis_orientation").FixValue(
            ctx, RollPitchYaw(0.0, 0.0, bias * dt * k + jump).ToQuaternion().wxyz())
        ctx.SetDiscreteState(est.EvalUniquePeriodicDiscreteUpdate(ctx))
        return _yaw_of(est.GetOutputPort("estimated_state").Eval(ctx))

    for on in (False, True):
        params = StateEstimatorParams(velocity_cutoff=0.0, heading_kp=10.0 if on else 0.0,
                                      heading_ki=2.0 if on else 0.0)
        est = StateEstimator(plant, instance, dt, x0, params)
        assert est.HasOutputPort("heading_correction") == on
        ctx = est.CreateDefaultContext()
        est.GetInputPort("pelvis_angular_velocity").FixValue(ctx, np.array([0.0, 0.0, bias]))
        est.GetInputPort("joint_state").FixValue(ctx, joints)
        for k in range(n):
            yaw = tick(est, ctx, k, (1, 0))
        if not on:
            assert yaw == pytest.approx(bias * dt * (n - 1), abs=1e-6)
            continue
        assert abs(yaw) < 1e-4
        # The bias learnt, -ki times the integral: 86 % of it after two of the loop's slow
        # time constant kp / ki (5 s).
        assert -2.0 * est.GetOutputPort("heading_correction").Eval(ctx)[1] == pytest.approx(0.86 * bias, rel=0.03)
        assert abs(est.GetOutputPort("estimated_state").Eval(ctx)[plant.num_positions() + 2]) < 0.2 * bias
        for k in range(n, n + 50):                  # double support, the IMU 5 mrad off
            yaw = tick(est, ctx, k, (1, 1), jump=0.005)
        assert yaw == pytest.approx(0.005, abs=3e-4)
        for k in range(n + 50, n + 300):            # on the right foot: 0.1 s in settle, 0.4 s held
            yaw = tick(est, ctx, k, (0, 1), jump=0.005)
            if k == n + 95:
                assert yaw == pytest.approx(0.005, abs=3e-4)
        assert yaw == pytest.approx(0.005, abs=3e-4)
        # A 2 mrad jump is taken for the gyro's and pulled back; 8 mrad more (past
        # heading_turn) for the foot's own turn: re-anchored, not pulled back.
        for jump, held in ((0.007, 0.005), (0.015, 0.013)):
            for k in range(n + 300, n + 550):
                yaw = tick(est, ctx, k, (0, 1), jump=jump)
            assert yaw == pytest.approx(held, abs=3e-4)


def test_the_float_steps_of_the_update_equal_the_array_arithmetic_to_the_bit():
    """The update's rolling contact point and its roll shift on floats: the same bits as the
    array expressions they replaced (w @ SOLE_CORNERS / w.sum(), and np.einsum over both feet),
    on the plant's own rotation arrays (their layout picks BLAS's kernel)."""
    from m2v2.estimation.state_estimator import _rolling_point, _rotate_shift

    rng = np.random.default_rng(7)
    for _ in range(2000):
        Rs = [RollPitchYaw(*rng.uniform(-0.6, 0.6, 3)).ToRotationMatrix().matrix() for _ in range(2)]
        for R in Rs:
            z = SOLE_CORNERS @ R[2]
            w = np.exp(-(z - z.min()) / 0.0002)
            expected = (w @ SOLE_CORNERS / w.sum()).tolist()
            assert _rolling_point(R, 0.0002) == expected
            # On the rotation as the update reads it, a view of the pose's 4 x 4 array.
            M = np.asfortranarray(np.eye(4))
            M[:3, :3] = R
            assert _rolling_point(M[:3, :3], 0.0002) == expected
        d = rng.normal(0.0, 10.0 ** rng.integers(-6, -1), (2, 3))
        shift = np.einsum("fij,fj->fi", np.array(Rs), d)
        assert [_rotate_shift(R.tolist(), list(di)) for R, di in zip(Rs, d.tolist())] == shift.tolist()
