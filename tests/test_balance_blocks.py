"""The balance controller's LeafSystems through their ports: SupportGeometry, StateMachine,
StanceController, SwingLegHold."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator

from m2v2.joint_pd import SwingHoldParams, SwingLegHold, lifted_leg_posture
from m2v2.model import NUM_JOINTS, Posture, standing_state
from m2v2.stance_controller import StanceController
from m2v2.state_machine import BalanceTaskParams, ControllerState, StateMachine
from m2v2.support_geometry import SupportGeometry, controller_plant, feet_state


@pytest.fixture(scope="module")
def plant():
    return controller_plant()


@pytest.fixture(scope="module")
def x0(plant):
    return standing_state(plant, plant.GetModelInstanceByName("m2v2"), Posture(), ground_clearance=0.0)


def _feet(plant, x):
    ctx = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(ctx, x)
    return feet_state(plant, ctx)


def test_support_geometry_feet_in_the_standing_pose(plant, x0):
    geo = SupportGeometry(plant)
    ctx = geo.CreateDefaultContext()
    geo.get_input_port().FixValue(ctx, x0)
    feet = geo.GetOutputPort("feet").Eval(ctx)
    refs = geo.GetOutputPort("foot_reference_points").Eval(ctx).reshape(2, 3)
    assert refs[:, 2] == pytest.approx([0.0, 0.0], abs=1e-9)     # soles on the ground
    assert refs[:, 1] == pytest.approx([0.092, -0.092], abs=1e-9)
    for poly, ref in zip(feet.polygons, refs):
        assert poly.area == pytest.approx(0.22 * 0.11)
        assert np.array(poly.centroid.coords[0]) == pytest.approx(ref[:2])


def _machine_context(machine, feet, icp):
    ctx = machine.CreateDefaultContext()
    machine.GetInputPort("feet").FixValue(ctx, AbstractValue.Make(feet))
    machine.GetInputPort("icp").FixValue(ctx, icp)
    return ctx


def test_state_machine_transfers_then_lifts_once_the_icp_has_settled(plant, x0):
    feet = _feet(plant, x0)
    params = BalanceTaskParams(balance_side="right", balance_start=0.2, transfer_min_time=0.5,
                               transfer_settle_time=0.3, transfer_tolerance=0.01)
    machine = StateMachine(0.001, params)
    target = np.array(feet.polygons[1].centroid.coords[0])
    ctx = _machine_context(machine, feet, np.zeros(2))  # ICP between the feet
    sim = Simulator(machine, ctx)
    state = lambda: ControllerState(int(machine.GetOutputPort("controller_state").Eval(sim.get_context())[0]))  # noqa: E731
    assert state() == ControllerState.STOP_IN_DOUBLE_SUPPORT
    assert machine.GetOutputPort("desired_icp").Eval(ctx) == pytest.approx(
        np.array(feet.polygons[0].union(feet.polygons[1]).convex_hull.centroid.coords[0]))
    sim.AdvanceTo(0.3)
    assert state() == ControllerState.TRANSFER_TO_RIGHT
    assert machine.GetOutputPort("desired_icp").Eval(sim.get_context()) == pytest.approx(target)
    sim.AdvanceTo(1.5)                     # the ICP never arrives: no lift
    assert state() == ControllerState.TRANSFER_TO_RIGHT
    machine.GetInputPort("icp").FixValue(sim.get_context(), target + [0.005, 0.0])
    sim.AdvanceTo(1.7)                     # arrived, but not yet settled for 0.3 s
    assert state() == ControllerState.TRANSFER_TO_RIGHT
    sim.AdvanceTo(1.9)
    assert state() == ControllerState.RIGHT_MID_STANCE_LEFT_MID_SWING
    assert machine.GetOutputPort("legs_in_stance").Eval(sim.get_context()) == pytest.approx([0, 1])
    assert machine.GetOutputPort("support_side").Eval(sim.get_context())[0] == 1
    assert machine.GetOutputPort("support_polygon").Eval(sim.get_context()).equals(feet.polygons[1])


def test_state_machine_rejects_a_bad_side():
    with pytest.raises(ValueError, match="balance_side"):
        StateMachine(0.001, BalanceTaskParams(balance_side="middle"))


def _stance_context(stance, plant, x, legs, icp, desired_icp):
    ctx = stance.CreateDefaultContext()
    stance.GetInputPort("estimated_state").FixValue(ctx, x)
    stance.GetInputPort("feet").FixValue(ctx, AbstractValue.Make(_feet(plant, x)))
    stance.GetInputPort("legs_in_stance").FixValue(ctx, legs)
    stance.GetInputPort("icp").FixValue(ctx, icp)
    stance.GetInputPort("desired_icp").FixValue(ctx, desired_icp)
    stance.GetInputPort("guide_point").FixValue(ctx, [np.nan, np.nan])
    stance.GetInputPort("w_comp").FixValue(ctx, np.zeros(6))
    stance.GetInputPort("desired_pelvis_rpy").FixValue(ctx, np.zeros(3))
    stance.GetInputPort("desired_pelvis_height").FixValue(ctx, [x[6]])
    return ctx


def test_stance_controller_double_support_through_its_ports(plant, x0):
    stance = StanceController(plant)
    centre = np.array([0.0358, 0.0])
    ctx = _stance_context(stance, plant, x0, [1, 1], centre + [0.01, 0.0], centre)
    cop = stance.GetOutputPort("desired_cop").Eval(ctx)
    assert cop == pytest.approx(centre + [0.01 * 2.5, 0.0])         # Eq. 2 with k_ic = 1.5
    w = stance.GetOutputPort("leg_support_fractions").Eval(ctx)
    assert w == pytest.approx([0.5, 0.5], abs=1e-6)                  # CoP midway between feet
    fz = stance.GetOutputPort("fz").Eval(ctx)[0]
    assert fz == pytest.approx(plant.CalcTotalMass(plant.CreateDefaultContext()) * 9.81)
    tau = stance.GetOutputPort("stance_torque").Eval(ctx)
    assert np.all(np.isfinite(tau)) and np.abs(tau).max() < 80
    assert tau[:6] == pytest.approx(tau[6:] * np.array([-1, -1, 1, 1, 1, -1]), abs=1e-6)  # mirror


def test_stance_controller_single_support_leaves_the_swing_leg_alone(plant, x0):
    stance = StanceController(plant)
    feet = _feet(plant, x0)
    centre = np.array(feet.polygons[0].centroid.coords[0])
    ctx = _stance_context(stance, plant, x0, [1, 0], centre, centre)
    tau = stance.GetOutputPort("stance_torque").Eval(ctx)
    assert np.all(tau[6:] == 0.0) and np.any(tau[:6] != 0.0)
    assert stance.GetOutputPort("leg_support_fractions").Eval(ctx) == pytest.approx([1.0, 0.0])
    vtp = stance.GetOutputPort("virtual_toe_points").Eval(ctx).reshape(2, 2)
    assert vtp[0] == pytest.approx(centre)
    # ICP outside the foot, no planned step: the CoP goes to the foot edge toward the ICP.
    ctx = _stance_context(stance, plant, x0, [1, 0], centre + [0.3, 0.0], centre)
    cop = stance.GetOutputPort("desired_cop").Eval(ctx)
    assert cop[0] == pytest.approx(feet.polygons[0].bounds[2]) and cop[1] == pytest.approx(centre[1])


def test_swing_leg_hold_lifts_only_the_swing_leg(plant, x0):
    hold = SwingLegHold(plant, 0.001, SwingHoldParams(lift_time=0.2))
    ctx = hold.CreateDefaultContext()
    q = x0[7:19]
    hold.GetInputPort("joint_state").FixValue(ctx, np.concatenate([q, np.zeros(12)]))
    hold.GetInputPort("legs_in_stance").FixValue(ctx, [1, 0])
    hold.GetInputPort("estimated_state").FixValue(ctx, x0)
    sim = Simulator(hold, ctx)
    sim.AdvanceTo(0.5)
    tau = hold.GetOutputPort("swing_torque").Eval(sim.get_context())
    assert np.all(tau[:6] == 0.0)
    # The right leg is pulled toward the lifted posture: the knee flexes (positive torque).
    expected_knee = SwingHoldParams().kp[3] * (lifted_leg_posture(1.1)[3] - q[9])
    assert tau[9] > 0.5 * expected_knee
    w = hold.GetOutputPort("w_comp").Eval(sim.get_context())
    leg_mass = sum(plant.GetJointByName(f"r_{j}").child_body().default_mass()
                   for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll"))
    assert w[5] == pytest.approx(leg_mass * 9.81)
    assert w[0] < 0   # the right leg hangs at -y: carrying it takes a negative roll torque
