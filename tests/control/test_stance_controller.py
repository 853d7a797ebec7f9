"""Stance sub-controller modules (Sec. 4.5) with hand-computed cases, and the
Jacobian-transpose statics checked on the simulated robot."""

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from pydrake.geometry import AddContactMaterial, HalfSpace, ProximityProperties
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlantConfig
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from shapely.geometry import Point, box

from m2v2.control import planar
from m2v2.control.stance_controller import (
    StanceParams,
    arrival_gain,
    connecting_edges,
    flat_foot_torque,
    height_force,
    icp_control_arrival,
    icp_control_inside,
    icp_control_outside,
    leg_wrench,
    orientation_torque,
    rigid_sole_yaw_arm,
    single_support_yaw_limit,
    single_support_yaw_torque,
    sole_yaw_arm,
    sole_yaw_moment,
    virtual_toe_points,
    vtp_jacobian,
    yaw_torque_held_at_cop,
)
from m2v2.control.support_geometry import controller_plant
from m2v2.model import Posture, add_m2v2, joint_velocity_indices, standing_state
from m2v2.robot.contact_observer import center_of_pressure

LEFT = box(-0.07, 0.037, 0.15, 0.147)    # feet side by side, 0.184 m apart
RIGHT = box(-0.07, -0.147, 0.15, -0.037)


# ---------------------------------------------------------------- 4.5.1 and 4.5.2
def test_height_force():
    assert height_force(430.0, 1.02, 1.0, 0.0, 1.0, 1000.0, 100.0) == pytest.approx(438.6)
    # 1 cm low and sinking at 0.1 m/s: +10 N and +10 N; W_comp adds its z-force.
    assert height_force(430.0, 1.0, 0.99, -0.1, 1.0, 1000.0, 100.0, 5.0) == pytest.approx(455.0)


def test_orientation_torque_pushes_back_toward_the_desired_orientation():
    R = RollPitchYaw(0.1, 0.0, 0.0).ToRotationMatrix().matrix()   # rolled 0.1 rad about x
    tau = orientation_torque(R, np.eye(3), np.zeros(3), np.array([400.0, 400, 100]), np.zeros(3))
    assert tau == pytest.approx([-40.0, 0.0, 0.0], abs=1e-9)
    tau = orientation_torque(np.eye(3), np.eye(3), np.array([0, 0.5, 0]), np.zeros(3),
                             np.array([10.0, 20.0, 30.0]), np.array([1.0, 2.0, 3.0]))
    assert tau == pytest.approx([1.0, -8.0, 3.0])
    # Errors are about the desired frame: yawed desired frame, pitch error about its y-axis.
    Rd = RotationMatrix.MakeZRotation(math.pi / 2).matrix()
    Ra = Rd @ RotationMatrix.MakeYRotation(0.05).matrix()
    tau = orientation_torque(Ra, Rd, np.zeros(3), np.array([0.0, 100.0, 0.0]), np.zeros(3))
    assert tau == pytest.approx(Rd @ np.array([0, -5.0, 0]), abs=1e-9)


# ---------------------------------------------------------------- 4.5.3 ICP control
def test_eq2_inside_keeps_the_tentative_cop():
    """Fig. 10a: r_ic = (0.05, 0), desired (0.04, 0), k = 1.5: CoP = 0.05 + 1.5 * 0.01 = 0.065."""
    cop = icp_control_inside(np.array([0.05, 0.0]), np.array([0.04, 0.0]), 1.5, box(-0.1, -0.1, 0.1, 0.1))
    assert cop == pytest.approx([0.065, 0.0])


def test_eq2_projects_along_the_icp_line_onto_the_edge():
    """Fig. 10b: r_ic = (0.08, 0.02), desired (0, 0), k = 1: tentative (0.16, 0.04) is beyond
    the edge x = 0.1; moving back along the line through r_ic and r_ic,des (slope 1/4) it
    meets the edge at (0.1, 0.025)."""
    cop = icp_control_inside(np.array([0.08, 0.02]), np.zeros(2), 1.0, box(-0.1, -0.1, 0.1, 0.1))
    assert cop == pytest.approx([0.1, 0.025])


def test_guide_line_control_line_intersection():
    """Fig. 11: foot [-0.1, 0.1]^2, guide line along +x through the origin, ICP at (0.3, 0.02):
    2 cm left of L_g; k_guide = 2 puts L_c at y = 0.04, which meets the foot on x in
    [-0.1, 0.1]; the intersection closest to the ICP is (0.1, 0.04)."""
    foot = box(-0.1, -0.1, 0.1, 0.1)
    cop = icp_control_outside(np.array([0.3, 0.02]), np.zeros(2), np.array([1.0, 0.0]), 2.0, foot)
    assert cop == pytest.approx([0.1, 0.04])
    # L_c misses the foot (ICP 8 cm off L_g -> 16 cm): take the vertex closest to L_c.
    cop = icp_control_outside(np.array([0.3, -0.08]), np.zeros(2), np.array([1.0, 0.0]), 2.0, foot)
    assert cop[1] == pytest.approx(-0.1) and abs(cop[0]) == pytest.approx(0.1)


def test_guide_line_fallback_nearest_to_the_icp():
    """A guide line slanting across the foot (through (0.3, 0.1)) and an ICP 0.1 m left of it,
    ahead of the foot: L_c misses the foot. The paper's fallback is the vertex nearest to L_c,
    the rear left corner (-0.1, 0.1); 'nearest_to_icp' gives the foot point nearest to the
    ICP, the front left corner (0.1, 0.1), 20 cm further forward."""
    foot = box(-0.1, -0.1, 0.1, 0.1)
    guide = np.array([0.3, 0.1])
    d = guide / np.linalg.norm(guide)
    icp = 0.25 * d + 0.1 * np.array([-d[1], d[0]])
    paper = icp_control_outside(icp, np.zeros(2), guide, 2.0, foot)
    assert paper == pytest.approx([-0.1, 0.1])
    nearest = icp_control_outside(icp, np.zeros(2), guide, 2.0, foot, fallback="nearest_to_icp")
    assert nearest == pytest.approx([0.1, 0.1])
    # Where L_c meets the foot both rules are Eq. 4's.
    near_line = 0.25 * d + 0.01 * np.array([-d[1], d[0]])
    assert icp_control_outside(near_line, np.zeros(2), guide, 2.0, foot, fallback="nearest_to_icp") == \
        pytest.approx(icp_control_outside(near_line, np.zeros(2), guide, 2.0, foot))


def test_eq2_near_the_edge_exits_the_full_polygon_on_the_icp_line():
    """ICP (0.095, 0) between the shrunk polygon (|x| <= 0.09) and the full one (|x| <= 0.1),
    desired ICP ahead of it at (0.095, 0.1), k = 1: tentative CoP (0.095, -0.1). Without the
    full polygon the CoP is the shrunk polygon's point nearest to the tentative one,
    (0.09, -0.09), 9 cm from the ICP; with it, where the ICP line leaves the full polygon,
    (0.095, -0.1), straight behind the ICP."""
    shrunk, full = box(-0.09, -0.09, 0.09, 0.09), box(-0.1, -0.1, 0.1, 0.1)
    icp, desired = np.array([0.095, 0.0]), np.array([0.095, 0.1])
    assert icp_control_inside(icp, desired, 1.0, shrunk) == pytest.approx([0.09, -0.09])
    assert icp_control_inside(icp, desired, 1.0, shrunk, full) == pytest.approx([0.095, -0.1])


OMEGA0 = math.sqrt(9.81 / 0.9)


def test_arrival_gain_by_hand():
    """k = 1 / (exp(omega0 T) - 1): omega0 T = ln 2 gives 1, ln 5 gives 1/4; T = 0 and T small
    give k_max (Eq. 2's k_ic); a late swing never has a gain above it."""
    assert arrival_gain(math.log(2.0) / OMEGA0, OMEGA0, 1.5) == pytest.approx(1.0)
    assert arrival_gain(math.log(5.0) / OMEGA0, OMEGA0, 1.5) == pytest.approx(0.25)
    assert arrival_gain(0.0, OMEGA0, 1.5) == 1.5
    assert arrival_gain(0.01, OMEGA0, 1.5) == 1.5
    assert arrival_gain(-1.0, OMEGA0, 1.5) == 1.5


def test_arrival_cop_by_hand():
    """ICP (0.05, 0), desired (0.25, 0.04), omega0 T = ln 5 (k = 1/4): CoP = 0.05 + (0.05 -
    0.25) / 4 = 0, y = -0.01, inside the foot. Far from the foot the nearest point."""
    foot = box(-0.1, -0.1, 0.1, 0.1)
    T = math.log(5.0) / OMEGA0
    cop = icp_control_arrival(np.array([0.05, 0.0]), np.array([0.25, 0.04]), T, OMEGA0, 1.5, foot)
    assert cop == pytest.approx([0.0, -0.01])
    cop = icp_control_arrival(np.array([0.3, 0.0]), np.array([0.6, 0.0]), T, OMEGA0, 1.5, foot)
    assert cop == pytest.approx([0.1, 0.0])     # tentative 0.225: the toe edge


@given(st.floats(-0.09, 0.09), st.floats(-0.09, 0.09), st.floats(0.1, 0.4), st.floats(-0.2, 0.2),
       st.floats(0.25, 1.0))
def test_arrival_cop_lands_the_lipm_icp_on_the_desired_one(ix, iy, dx, dy, T):
    """Whenever the CoP the law asks for is inside the foot (and its gain below k_max), the
    3D-LIPM's ICP held on it, r_cop + (r_ic - r_cop) exp(omega0 T), is the desired ICP at T."""
    foot = box(-0.1, -0.1, 0.1, 0.1)
    icp, desired = np.array([ix, iy]), np.array([ix + dx, iy + dy])
    cop = icp_control_arrival(icp, desired, T, OMEGA0, 1.5, foot)
    assume(foot.buffer(-1e-9).contains(Point(*cop)) and arrival_gain(T, OMEGA0, 1.5) < 1.5)
    landed = cop + (icp - cop) * math.exp(OMEGA0 * T)
    assert landed == pytest.approx(desired, abs=1e-9)


@given(st.floats(-0.3, 0.3), st.floats(0.05, 0.6))
def test_arrival_cop_is_continuous_across_the_foot_edge(y, T):
    """An ICP crossing the foot's edge 1 mm at a time moves the CoP by no more than a few mm
    (Eqs. 2 and 4 jumped there: the heel corner inside, the toe outside)."""
    foot = box(-0.1, -0.1, 0.1, 0.1)
    desired = np.array([0.35, -0.15])
    cops = [icp_control_arrival(np.array([x, y]), desired, T, OMEGA0, 1.5, foot)
            for x in np.arange(0.08, 0.12, 0.001)]
    jumps = np.linalg.norm(np.diff(cops, axis=0), axis=1)
    assert jumps.max() <= 0.001 * (1.0 + 1.5) * math.sqrt(2.0) + 1e-9


def test_arrival_cop_at_lift_off_stays_off_the_heel_corner():
    """The walking Monte Carlo's case 80 at lift-off (2.85 s), in the stance foot's frame: the
    ICP on the inner edge 12 cm ahead of the ankle, the guide point 0.39 m ahead and 0.19 m to
    the inside. Eq. 2 (k_ic 1.5) puts the CoP on the heel's outer corner; with the swing's
    0.65 s to go the arrival law keeps it 4 cm behind the ICP, on the inner edge."""
    foot = box(-0.07 + 0.015, -0.055 + 0.015, 0.15 - 0.015, 0.055 - 0.015)   # the shrunk sole
    icp, desired = np.array([0.12, -0.056]), np.array([0.39, -0.16])
    heel = icp_control_inside(icp, desired, 1.5, foot)
    assert heel == pytest.approx([-0.055, 0.04], abs=0.01)
    cop = icp_control_arrival(icp, desired, 0.65, OMEGA0, 1.5, foot)
    assert cop[0] == pytest.approx(0.12 - 0.27 / math.expm1(OMEGA0 * 0.65), abs=1e-9)
    assert cop[1] == pytest.approx(-0.04)


# ---------------------------------------------------------------- 4.5.4 VTPs
def test_connecting_edges_of_side_by_side_feet():
    edges = connecting_edges(LEFT, RIGHT)
    assert len(edges) == 2
    for a, b in edges:
        assert abs(a[0] - b[0]) < 1e-12 and {round(a[1], 3), round(b[1], 3)} == {0.147, -0.147}


def test_vtps_parallel_connecting_edges():
    """Side by side: L1 and L2 (toe and heel edges) are parallel, so L_vtp is parallel to them
    through the CoP (0.02, 0.03); the chords are y in [0.037, 0.147] and [-0.147, -0.037] at
    x = 0.02, midpoints y = +-0.092; w_left = (0.03 + 0.092) / 0.184."""
    v = virtual_toe_points(np.array([0.02, 0.03]), LEFT, RIGHT)
    assert v.points == pytest.approx(np.array([[0.02, 0.092], [0.02, -0.092]]))
    assert v.fractions == pytest.approx([0.122 / 0.184, 0.062 / 0.184])
    assert v.fractions.sum() == pytest.approx(1.0)


def test_vtps_staggered_feet_line_through_the_edge_intersection():
    """Left foot 0.2 m ahead: L1 and L2 meet at a point X; L_vtp runs from X through the CoP,
    so the CoP and both VTPs are collinear (Fig. 12)."""
    left = box(0.13, 0.037, 0.35, 0.147)
    cop = np.array([0.12, 0.0])
    v = virtual_toe_points(cop, left, RIGHT)
    d0, d1 = v.points[0] - cop, v.points[1] - cop
    assert abs(d0[0] * d1[1] - d0[1] * d1[0]) < 1e-12     # collinear
    assert d0 @ d1 < 0                                     # the CoP between the VTPs
    assert left.buffer(1e-9).covers(Point(v.points[0]))
    assert 0 < v.fractions[0] < 1 and v.fractions.sum() == pytest.approx(1.0)


def test_cop_outside_a_foot_gets_fraction_one():
    """A CoP at y = 0.12, beyond the left chord's midpoint (0.092): VTP_left = CoP, w = (1, 0)."""
    v = virtual_toe_points(np.array([0.0, 0.12]), LEFT, RIGHT)
    assert v.points[0] == pytest.approx([0.0, 0.12]) and v.fractions == pytest.approx([1.0, 0.0])
    v = virtual_toe_points(np.array([0.0, -0.14]), LEFT, RIGHT)
    assert v.points[1] == pytest.approx([0.0, -0.14]) and v.fractions == pytest.approx([0.0, 1.0])


@pytest.mark.parametrize("cop", [(0.0, 0.0), (0.1, 0.09), (-0.05, -0.1), (0.14, 0.0), (-0.06, 0.146)])
def test_fractions_are_in_unit_interval_and_sum_to_one(cop):
    v = virtual_toe_points(np.array(cop), LEFT, RIGHT)
    assert np.all(v.fractions >= 0) and np.all(v.fractions <= 1)
    assert v.fractions.sum() == pytest.approx(1.0)
    # Moment balance about the CoP (Eq. 5's interpretation).
    assert np.linalg.norm(v.fractions @ (v.points - np.array(cop))) < 1e-12


# ---------------------------------------------------------------- 4.5.5 statics
def test_leg_wrench_has_no_horizontal_moment_at_the_vtp():
    """Body at (0.05, 0.1, 0.9), VTP at (0.02, 0.09, 0): the leg force must pass the VTP's
    horizontal axes with zero moment while carrying f_z = 400 N and a body torque."""
    p_body = np.array([0.05, 0.1, 0.9])
    p_vtp = np.array([0.02, 0.09, 0.0])
    tau = np.array([3.0, -5.0, 1.0])
    W = leg_wrench(400.0, tau, vtp_jacobian(p_vtp, np.eye(3), p_body))
    assert W[:3] == pytest.approx(tau) and W[5] == pytest.approx(400.0)
    moment_at_vtp = W[:3] + np.cross(p_body - p_vtp, W[3:])
    assert moment_at_vtp[:2] == pytest.approx([0.0, 0.0], abs=1e-9)
    # No body torque: the force points from the VTP at the body (f_x / f_z = dx / dz).
    W0 = leg_wrench(400.0, np.zeros(3), vtp_jacobian(p_vtp, np.eye(3), p_body))
    assert W0[3] / W0[5] == pytest.approx(0.03 / 0.9) and W0[4] / W0[5] == pytest.approx(0.01 / 0.9)


def test_jacobian_transpose_torques_produce_the_wrench_on_the_real_robot():
    """Hold the pelvis fixed (welded), no gravity, left sole on the ground. Apply
    tau = J_leg^T W to the left leg and let it settle: the ground's wrench on the foot,
    moved to the pelvis origin, equals W (the leg transmits W; Eq. 11)."""
    builder = DiagramBuilder()
    cfg = MultibodyPlantConfig(time_step=0.001, contact_model="point", discrete_contact_approximation="lagged")
    plant, scene_graph = AddMultibodyPlant(cfg, builder)
    instance = add_m2v2(plant)
    # Stand the robot on z = 0 and weld the pelvis where it stands.
    scratch = controller_plant()
    x0 = standing_state(scratch, scratch.GetModelInstanceByName("m2v2"), Posture(), ground_clearance=0.0)
    pelvis = plant.GetBodyByName("pelvis")
    plant.WeldFrames(plant.world_frame(), pelvis.body_frame(),
                     RigidTransform(x0[4:7] + np.array([0, 0, -0.0003])))
    props = ProximityProperties()
    AddContactMaterial(dissipation=20.0, point_stiffness=1e9, friction=CoulombFriction(1.0, 1.0), properties=props)
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(), HalfSpace(), "ground", props)
    plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
    plant.Finalize()
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ctx = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    q = plant.GetPositions(ctx)
    q[:] = x0[7:19]
    plant.SetPositions(ctx, q)
    # The wrench on the body: 150 N up, slightly forward, some torque; zero moment at a VTP
    # 2 cm ahead of the sole centre so the sole stays flat.
    foot = plant.GetBodyByName("l_foot").body_frame()
    X_WF = plant.CalcRelativeTransform(ctx, plant.world_frame(), foot)
    p_vtp = X_WF.multiply(np.array([0.06, 0.0, -0.07]))
    p_body = x0[4:7]
    W = leg_wrench(150.0, np.array([1.0, -2.0, 0.5]), vtp_jacobian(p_vtp, X_WF.rotation().matrix(), p_body))
    J = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, pelvis.body_frame(), np.zeros(3),
                                          foot, plant.world_frame())
    iv = joint_velocity_indices(plant, instance)[:6]
    tau = np.zeros(12)
    tau[:6] = J[:, iv].T @ W
    plant.get_actuation_input_port().FixValue(ctx, tau)
    simulator.AdvanceTo(1.0)
    results = plant.get_contact_results_output_port().Eval(ctx)
    force, moment = np.zeros(3), np.zeros(3)
    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        f = info.contact_force() * (1 if plant.get_body(info.bodyB_index()).name() == "l_foot" else -1)
        force += f
        moment += np.cross(info.contact_point() - p_body, f)
    print("W =", W.round(3), "\nground on foot, about the pelvis:", moment.round(3), force.round(3))
    assert force == pytest.approx(W[3:], abs=0.02 * np.linalg.norm(W[3:]))
    assert moment == pytest.approx(W[:3], abs=0.5)
    cop, _ = center_of_pressure(results)
    assert cop == pytest.approx(p_vtp[:2], abs=0.005)


def test_flat_foot_torque_turns_a_tilted_sole_back_flat():
    """Rolled or pitched, the torque turns the foot back about the tilt's axis in proportion
    to the tilt angle, whatever the foot's yaw; flat it is zero; the foot's rate is damped
    about the horizontal axes only."""
    kp, kd = 30.0, 0.3
    assert flat_foot_torque(np.eye(3), np.zeros(3), kp, kd) == pytest.approx(np.zeros(3))
    rolled = RotationMatrix.MakeXRotation(0.2).matrix()          # left edge up
    assert flat_foot_torque(rolled, np.zeros(3), kp, kd) == pytest.approx([-kp * 0.2, 0.0, 0.0])
    pitched = RotationMatrix.MakeYRotation(-0.3).matrix()        # toes up
    assert flat_foot_torque(pitched, np.zeros(3), kp, kd) == pytest.approx([0.0, kp * 0.3, 0.0])
    turned = RotationMatrix.MakeZRotation(1.0).multiply(RotationMatrix.MakeXRotation(0.2)).matrix()
    tau = flat_foot_torque(turned, np.zeros(3), kp, kd)
    assert np.linalg.norm(tau) == pytest.approx(kp * 0.2) and tau[2] == 0.0
    assert tau[:2] == pytest.approx(-kp * 0.2 * turned[:2, 0])   # about the foot's own x axis
    assert flat_foot_torque(np.eye(3), np.array([1.0, -2.0, 5.0]), kp, kd) == pytest.approx([-kd, 2 * kd, 0.0])


def test_overlapping_feet_fall_back_to_the_line_between_their_centres():
    """Feet that overlap have no two connecting edges: L_vtp runs through the CoP along the
    centroid line, and the result is still a valid split (no exception mid-simulation)."""
    a, b = box(0.0, 0.0, 0.2, 0.1), box(0.1, 0.05, 0.3, 0.15)
    v = virtual_toe_points(np.array([0.15, 0.075]), a, b)
    assert np.all(np.isfinite(v.points)) and v.fractions.sum() == pytest.approx(1.0)
    assert np.all((v.fractions >= 0) & (v.fractions <= 1))


# ------------------------------------------------- closed forms against what they replaced
def test_float_forms_equal_the_drake_and_numpy_versions():
    from m2v2.control.stance_controller import leg_wrench_at, rotation_from_rpy
    rng = np.random.default_rng(3)
    kp, kd = np.array([400.0, 400.0, 150.0]), np.array([40.0, 40.0, 15.0])
    for _ in range(200):
        rpy_a, rpy_d = rng.uniform(-0.6, 0.6, 3), rng.uniform(-0.6, 0.6, 3)
        assert rotation_from_rpy(*rpy_d) == pytest.approx(RollPitchYaw(rpy_d).ToRotationMatrix().matrix(), abs=0)
        Ra, Rd = (RollPitchYaw(r).ToRotationMatrix().matrix() for r in (rpy_a, rpy_d))
        w, comp = rng.normal(size=3), rng.normal(size=3)
        # Sec. 4.5.2 as first written, on Drake's RotationMatrix and RollPitchYaw.
        err = RollPitchYaw(RotationMatrix(Rd.T @ Ra)).vector()
        expected = Rd @ (-kp * err - kd * (Rd.T @ w)) + comp
        assert orientation_torque(Ra, Rd, w, kp, kd, comp) == pytest.approx(expected, abs=1e-9)
        p_body, p_vtp = rng.normal(size=3) + [0, 0, 1], rng.normal(size=3) * 0.1
        fz, tau = rng.uniform(100, 500), rng.normal(size=3) * 5
        # Eqs. 7-10 with numpy's solve, as first written.
        J = vtp_jacobian(p_vtp, Ra, p_body)
        fxy = -np.linalg.solve(J[[3, 4], :].T, J[[5, 0, 1, 2], :].T @ np.concatenate([[fz], tau]))
        expected = np.concatenate([tau, fxy, [fz]])
        assert leg_wrench_at(fz, tau, Ra, p_vtp, p_body) == pytest.approx(expected, rel=1e-10, abs=1e-9)
        assert leg_wrench(fz, tau, J) == pytest.approx(expected, rel=1e-10, abs=1e-9)


# ---------------------------------------------------------------- the sole's yaw friction
def test_sole_yaw_arm_by_hand():
    """0.22 x 0.11 m sole: at the centre each corner carries a quarter at the half diagonal;
    at the middle of the heel edge the two heel corners carry half each at 0.055 m; at a
    corner that corner carries everything at zero arm."""
    assert sole_yaw_arm(0.0, 0.0) == pytest.approx(math.hypot(0.11, 0.055))
    assert sole_yaw_arm(-0.11, 0.0) == pytest.approx(0.055)
    assert sole_yaw_arm(-0.11, -0.055) == pytest.approx(0.0, abs=1e-12)
    assert sole_yaw_arm(-0.5, 0.0) == pytest.approx(0.055)          # outside: the nearest sole point
    # 1.5 cm in from the heel's inner corner both ways (the shrunk polygon's corner).
    u, v = 0.015 / 0.22, 0.015 / 0.11
    by_hand = ((1 - u) * (1 - v) * math.hypot(0.015, 0.015) + u * (1 - v) * math.hypot(0.205, 0.015)
               + (1 - u) * v * math.hypot(0.015, 0.095) + u * v * math.hypot(0.205, 0.095))
    assert sole_yaw_arm(-0.095, -0.04) == pytest.approx(by_hand)


@given(st.floats(-0.11, 0.11), st.floats(-0.055, 0.055))
def test_sole_yaw_arm_is_symmetric_and_largest_at_the_centre(u, v):
    arm = sole_yaw_arm(u, v)
    assert 0.0 <= arm <= sole_yaw_arm(0.0, 0.0) + 1e-12
    for mirrored in (sole_yaw_arm(-u, v), sole_yaw_arm(u, -v), sole_yaw_arm(-u, -v)):
        assert mirrored == pytest.approx(arm, abs=1e-12)


def test_single_support_yaw_limit_takes_the_tighter_of_the_fixed_and_the_soles_arm():
    """A foot yawed 90 deg with its reference point at (1, 2): a CoP at the reference point
    is the sole's centre (the fixed arm binds); one 0.11 m along the foot's x (world +y) and
    0.055 m along its y (world -x) is the sole's toe-left corner, which holds no yaw."""
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    ref = np.array([1.0, 2.0, 0.0])
    assert single_support_yaw_limit(400.0, 0.025, 0.35, ref[:2], ref, R) == pytest.approx(10.0)
    assert single_support_yaw_limit(400.0, 0.025, 0.35, [0.945, 2.11], ref, R) == pytest.approx(0.0, abs=1e-9)
    assert single_support_yaw_limit(400.0, 0.025, 0.0, [0.945, 2.11], ref, R) == pytest.approx(10.0)
    assert single_support_yaw_limit(-5.0, 0.025, 0.35, ref[:2], ref, R) == 0.0


def test_rigid_sole_yaw_arm_by_hand():
    """A rigid 0.22 x 0.11 m sole on four corner springs: the centre's arm is the half
    diagonal and a corner's 0, as on sole_yaw_arm. Near the centre all four corners carry
    shares linear in their coordinates; toward the toe-left corner, with the CoP 1 cm further
    out, the heel-right corner has lifted and the other three carry the CoP by its
    barycentric coordinates."""
    a, b = 0.11, 0.055
    assert rigid_sole_yaw_arm(0.0, 0.0) == pytest.approx(math.hypot(a, b))
    assert rigid_sole_yaw_arm(-a, -b) == pytest.approx(0.0, abs=1e-12)
    assert rigid_sole_yaw_arm(0.5, 0.0) == pytest.approx(b)        # outside: the nearest sole point
    # Four contacts at (0.02, -0.01): shares 1/4 (1 + x_i u / a^2 + y_i v / b^2).
    u, v = 0.02, -0.01
    four = sum(0.25 * (1 + cx * u / a**2 + cy * v / b**2) * math.hypot(cx - u, cy - v)
               for cx in (-a, a) for cy in (-b, b))
    assert rigid_sole_yaw_arm(u, v) == pytest.approx(four)
    # Three contacts at (0.055, 0.04) moved 1 cm: (0.065, 0.05), 0.065 / a + 0.05 / b > 1.
    x, y = 0.065, 0.05
    w_side, w_end = (b - y) / (2 * b), (a - x) / (2 * a)      # the toe-right and heel-left corners
    three = ((1 - w_side - w_end) * math.hypot(a - x, b - y) + w_side * math.hypot(a - x, b + y)
             + w_end * math.hypot(a + x, b - y))
    assert rigid_sole_yaw_arm(0.055, 0.04, 0.01) == pytest.approx(three)
    # The bilinear shares hold more there, and far more near the toe corner.
    assert sole_yaw_arm(0.055, 0.04) > three + 0.01
    assert rigid_sole_yaw_arm(0.093, 0.045, 0.01) < 0.5 * sole_yaw_arm(0.093, 0.045)


@given(st.floats(-0.11, 0.11), st.floats(-0.055, 0.055), st.floats(0.0, 0.02))
def test_rigid_sole_yaw_arm_is_symmetric_bounded_and_continuous_where_a_corner_lifts(u, v, e):
    arm = rigid_sole_yaw_arm(u, v, e)
    assert 0.0 <= arm <= math.hypot(0.11, 0.055) + 1e-12
    for mirrored in (rigid_sole_yaw_arm(-u, v, e), rigid_sole_yaw_arm(u, -v, e), rigid_sole_yaw_arm(-u, -v, e)):
        assert mirrored == pytest.approx(arm, abs=1e-12)
    # Either side of the line |u|/a + |v|/b = 1 where the far corner lifts (at v's height).
    y = min(abs(v), 0.055)
    x = 0.11 * (1.0 - y / 0.055)
    assert rigid_sole_yaw_arm(x - 1e-9, y) == pytest.approx(rigid_sole_yaw_arm(x + 1e-9, y), abs=1e-7)


def test_single_support_yaw_limit_on_the_rigid_sole():
    """The rigid capacity at the sole's centre is the half diagonal's (no CoP error, no fixed
    arm); at (0.055, 0.04) with the CoP's 1 cm it is rigid_sole_yaw_arm's there. A capacity
    or a flag of the wrong kind is refused by its YAML path."""
    R, ref = np.eye(3), np.array([1.0, 2.0, 0.0])
    assert single_support_yaw_limit(400.0, 1.0, 0.35, ref[:2], ref, R, "rigid") == pytest.approx(
        0.35 * 400.0 * math.hypot(0.11, 0.055))
    assert single_support_yaw_limit(400.0, 1.0, 0.35, [1.055, 2.04], ref, R, "rigid", 0.01) == pytest.approx(
        0.35 * 400.0 * rigid_sole_yaw_arm(0.055, 0.04, 0.01))
    with pytest.raises(ValueError, match="stance.sole_yaw_capacity"):
        StanceParams(sole_yaw_capacity="stiff").validate()
    with pytest.raises(ValueError, match="stance.yaw_limit_about_cop"):
        StanceParams(yaw_limit_about_cop="yes").validate()


def test_yaw_torque_held_at_cop_by_hand():
    """sole_yaw_moment_by_hand's case, -22 N m about the CoP for tau_z = -9: held to 10 N m,
    tau_z becomes -9 + 12 = 3; within a 30 N m limit it stays -9."""
    p_body, cop = np.array([0.0, 0.0, 1.0]), [0.13, 0.0, 0.0]
    assert yaw_torque_held_at_cop(1000.0, [100.0, 0.0, -9.0], np.eye(3), cop, p_body, 10.0) == pytest.approx(3.0)
    assert yaw_torque_held_at_cop(1000.0, [100.0, 0.0, -9.0], np.eye(3), cop, p_body, 30.0) == -9.0


def test_single_support_yaw_torque_holds_tau_z_or_the_moment_about_the_cop():
    """The by-hand case above with a 0.01 m fixed arm (10 N m at 1000 N): tau_z = -9 is
    within it alone, but its -22 N m about the CoP is not, and held there tau_z becomes 3."""
    p_body, cop, torque = np.array([0.0, 0.0, 1.0]), [0.13, 0.0, 0.0], [100.0, 0.0, -9.0]
    alone = StanceParams(single_support_yaw_arm=0.01)
    about = StanceParams(single_support_yaw_arm=0.01, yaw_limit_about_cop=True)
    assert single_support_yaw_torque(alone, 1000.0, torque, np.eye(3), cop, cop, p_body) == -9.0
    assert single_support_yaw_torque(about, 1000.0, torque, np.eye(3), cop, cop, p_body) == pytest.approx(3.0)
    assert single_support_yaw_torque(alone, 1000.0, [0.0, 0.0, 25.0], np.eye(3), cop, cop, p_body) == 10.0


@given(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-3.0, 3.0), st.floats(-150.0, 150.0),
       st.floats(-150.0, 150.0), st.floats(-60.0, 60.0), st.floats(0.0, 40.0))
def test_yaw_torque_held_at_cop_puts_the_moment_within_the_limit(roll, pitch, yaw, tx, ty, tz, limit):
    """On a tilted, yawed foot (tau_z then moves the leg force too) the returned tau_z's
    moment about the CoP is within the limit, at it when the torque's own was over."""
    R = RotationMatrix(RollPitchYaw(roll, pitch, yaw)).matrix()
    p_body, cop = np.array([0.02, -0.01, 0.9]), np.array([0.12, 0.05, 0.01])
    held = yaw_torque_held_at_cop(800.0, [tx, ty, tz], R, cop, p_body, limit)
    before = sole_yaw_moment(800.0, [tx, ty, tz], R, cop, p_body)
    after = sole_yaw_moment(800.0, [tx, ty, held], R, cop, p_body)
    assert after == pytest.approx(min(max(before, -limit), limit), abs=1e-6)


def test_sole_yaw_moment_by_hand():
    """Body 1 m above and 0.13 m behind the CoP: r = p_body - cop = (-0.13, 0, 1). 100 N m of
    roll needs f_y = 100 N (and f_z's lean f_x = -130 N), whose moment about the CoP's
    vertical is r_x f_y = -13 N m: with tau_z = -9 the sole must hold -22 N m. Under the body
    with no roll or pitch torque it is tau_z itself."""
    p_body = np.array([0.0, 0.0, 1.0])
    assert sole_yaw_moment(1000.0, [100.0, 0.0, -9.0], np.eye(3), [0.13, 0.0, 0.0], p_body) == pytest.approx(-22.0)
    assert sole_yaw_moment(1000.0, [0.0, 0.0, -9.0], np.eye(3), [0.0, 0.0, 0.0], p_body) == pytest.approx(-9.0)
    # The same from the wrench and its moment about the CoP, for a yawed foot.
    R, cop, tau = RotationMatrix.MakeZRotation(0.7).matrix(), np.array([0.1, -0.05, 0.0]), np.array([30.0, -80.0, 4.0])
    W = leg_wrench(900.0, tau, vtp_jacobian(cop, R, p_body))
    assert sole_yaw_moment(900.0, tau, R, cop, p_body) == pytest.approx((W[:3] + np.cross(p_body - cop, W[3:]))[2])


# ------------------------------------------- the controller's per-tick geometry, to the bit
@st.composite
def _two_soles(draw):
    """Two M2V2 soles as planar.py vertex lists, each moved and turned; sometimes overlapping."""
    sole = [(-0.07, -0.055), (0.15, -0.055), (0.15, 0.055), (-0.07, 0.055)]
    out = []
    for side in (1, -1):
        x, y, yaw = draw(st.floats(-0.25, 0.25)), side * draw(st.floats(0.0, 0.2)), draw(st.floats(-0.6, 0.6))
        c, s = math.cos(yaw), math.sin(yaw)
        out.append([(x + c * u - s * v, y + s * u + c * v) for u, v in sole])
    return out


def _connecting_edges_by_covers(V0, V1, hull):
    """_connecting_edges as first written: planar.covers per hull vertex."""
    on0 = [planar.covers(V0, x, y, tol=1e-9) for x, y in hull]
    n = len(hull)
    return [(hull[i], hull[(i + 1) % n]) for i in range(n) if on0[i] != on0[(i + 1) % n]]


@given(_two_soles())
def test_the_controllers_connecting_edges_equal_the_covers_test_to_the_bit(soles):
    """The stance controller's connecting edges (written for its tick) are exactly those the
    covers test per hull vertex gives."""
    from m2v2.control.stance_controller import _connecting_edges
    V0, V1 = soles
    hull = planar.convex_hull(V0 + V1)
    assert _connecting_edges(V0, V1, hull) == _connecting_edges_by_covers(V0, V1, hull)
