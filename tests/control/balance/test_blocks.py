"""The balance controller's LeafSystems through their ports: SupportGeometry, StateMachine,
StanceController, SwingController, FootstepCalculator."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from shapely.geometry import Point, box

from m2v2.control.balance.footstep_calculator import FootstepCalculator, FootstepParams
from m2v2.control.balance.state_machine import BalanceTaskParams, StateMachine
from m2v2.control.footsteps import no_cross_over_region
from m2v2.control.gait import ControllerState, SwingMode
from m2v2.control.stance_controller import (
    StanceController,
    StanceParams,
    icp_control_arrival,
    icp_control_inside,
    rigid_sole_yaw_arm,
    sole_yaw_arm,
    sole_yaw_moment,
)
from m2v2.control.support_geometry import SupportGeometry, controller_plant, feet_state
from m2v2.control.swing_controller import SwingController
from m2v2.model import Posture, Side, standing_state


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
    machine.GetInputPort("trajectory_done").FixValue(ctx, [0.0])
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
    # ICP outside the foot, no planned step: the CoP goes to the (shrunk) foot edge toward the ICP.
    ctx = _stance_context(stance, plant, x0, [1, 0], centre + [0.3, 0.0], centre)
    cop = stance.GetOutputPort("desired_cop").Eval(ctx)
    edge = feet.polygons[0].bounds[2] - StanceParams().polygon_shrink
    assert cop[0] == pytest.approx(edge) and cop[1] == pytest.approx(centre[1])



def test_stance_single_support_arrival_reads_the_time_to_touchdown(plant, x0):
    """One foot, the ICP at the sole's middle, the desired ICP (walking's guide point) 0.38 m
    ahead and 0.16 m to the right. With single_support_arrival and the swing's
    time_to_touchdown at 0.65 s the CoP is icp_control_arrival's on the shrunk sole, a few cm
    behind the ICP; with it NaN (not stepping) or the option off, Eq. 2's, on the heel's
    corner. Without omega0 the option is refused."""
    omega0 = 3.3
    params = StanceParams(single_support_arrival=True)
    arrival = StanceController(plant, params, omega0)
    feet = _feet(plant, x0)
    centre = np.array(feet.polygons[0].centroid.coords[0])
    desired = centre + [0.38, -0.16]
    shrunk = feet.polygons[0].buffer(-params.polygon_shrink, join_style="mitre")

    def cop(stance, time_left):
        ctx = _stance_context(stance, plant, x0, [1, 0], centre, desired)
        if time_left is not None:
            stance.GetInputPort("time_to_touchdown").FixValue(ctx, [time_left])
        return stance.GetOutputPort("desired_cop").Eval(ctx)

    timed = cop(arrival, 0.65)
    assert timed == pytest.approx(icp_control_arrival(centre, desired, 0.65, omega0, params.k_ic, shrunk), abs=1e-9)
    assert 0.02 < np.linalg.norm(timed - centre) < 0.06
    paper = icp_control_inside(centre, desired, params.k_ic, shrunk)
    assert np.linalg.norm(paper - centre) > 0.1                      # the heel's corner
    assert cop(arrival, np.nan) == pytest.approx(paper, abs=1e-9)
    assert cop(StanceController(plant, StanceParams(), omega0), 0.65) == pytest.approx(paper, abs=1e-9)
    with pytest.raises(ValueError, match="omega0"):
        StanceController(plant, params)


def test_stance_yaw_torque_is_held_to_what_the_sole_holds_at_the_cop(plant, x0):
    """One foot, a yaw error of 0.3 rad (the PD asks 45 N m, over the fixed arm's 0.025 f_z):
    with the CoP at the sole's middle the fixed arm binds; with the desired ICP far ahead the
    CoP goes to the shrunk heel corner, where single_support_yaw_friction times the sole's
    yaw arm there is the tighter limit."""
    params = StanceParams(single_support_yaw_friction=0.35)
    stance = StanceController(plant, params)
    feet = _feet(plant, x0)
    centre = np.array(feet.polygons[0].centroid.coords[0])

    def yaw_torque_and_cop(desired_icp):
        ctx = _stance_context(stance, plant, x0, [1, 0], centre, desired_icp)
        stance.GetInputPort("desired_pelvis_rpy").FixValue(ctx, [0.0, 0.0, 0.3])
        fz = stance.GetOutputPort("fz").Eval(ctx)[0]
        return stance.GetOutputPort("body_torque").Eval(ctx)[2], stance.GetOutputPort("desired_cop").Eval(ctx), fz

    tau, cop, fz = yaw_torque_and_cop(centre)
    assert cop == pytest.approx(centre)
    assert tau == pytest.approx(params.single_support_yaw_arm * fz)
    tau, cop, fz = yaw_torque_and_cop(centre + [0.38, -0.16])     # ahead and to the right
    corner = np.array([feet.polygons[0].bounds[0], feet.polygons[0].bounds[3]]) + [1, -1] * np.array(
        params.polygon_shrink)
    assert np.linalg.norm(cop - corner) < 0.01                      # Eq. 2 on the heel's outer corner
    u, v = cop - centre
    expected = 0.35 * sole_yaw_arm(float(u), float(v)) * fz
    assert expected < params.single_support_yaw_arm * fz
    assert tau == pytest.approx(expected)


def test_stance_yaw_moment_about_the_cop_is_held_on_a_rigid_sole(plant, x0):
    """The same heel corner CoP with yaw_limit_about_cop on the rigid sole's capacity: the
    yaw torque is set so that the sole's whole moment about the CoP, the torque's and the
    leg force's (sole_yaw_moment), sits at 0.35 f_z rigid_sole_yaw_arm there, not tau_z."""
    params = StanceParams(single_support_yaw_friction=0.35, single_support_yaw_arm=1.0,
                          sole_yaw_capacity="rigid", sole_cop_error=0.01, yaw_limit_about_cop=True)
    stance = StanceController(plant, params)
    feet = _feet(plant, x0)
    centre = np.array(feet.polygons[0].centroid.coords[0])
    ctx = _stance_context(stance, plant, x0, [1, 0], centre, centre + [0.38, -0.16])
    # 0.1 rad of roll and pitch error besides the yaw: 40 N m each, whose leg force at the
    # corner CoP has a moment about it.
    stance.GetInputPort("desired_pelvis_rpy").FixValue(ctx, [0.1, 0.1, 0.3])
    fz = stance.GetOutputPort("fz").Eval(ctx)[0]
    torque = stance.GetOutputPort("body_torque").Eval(ctx)
    cop = stance.GetOutputPort("desired_cop").Eval(ctx)
    u, v = cop - centre
    limit = 0.35 * rigid_sole_yaw_arm(float(u), float(v), 0.01) * fz
    assert 0.0 < limit < 0.35 * sole_yaw_arm(float(u), float(v)) * fz   # the corner holds less
    plant_ctx = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(plant_ctx, x0)
    p_body = plant.EvalBodyPoseInWorld(plant_ctx, plant.GetBodyByName("pelvis")).translation()
    cop3 = [cop[0], cop[1], feet.reference[0, 2]]
    moment = sole_yaw_moment(fz, torque, feet.rotation[0], cop3, p_body)
    assert moment == pytest.approx(limit, rel=1e-9)                  # the PD asks +45 N m
    assert abs(torque[2] - moment) > 1.0                              # the force's part is real


def test_state_machine_steps_when_the_icp_leaves_the_foot_and_stops_at_touchdown(plant, x0):
    """One-leg balance on the left: ICP out of the foot -> a step (mid swing, swing_mode STEP,
    time_to_step counting down); trajectory done -> terminal swing; the right sole's estimated
    height below touchdown_height -> stop in double support, one step taken, no re-transfer."""
    feet = _feet(plant, x0)
    params = BalanceTaskParams(balance_side="left", balance_start=0.0, transfer_min_time=0.0,
                               transfer_settle_time=0.0, min_swing_time=0.4)
    machine = StateMachine(0.001, params)
    ctx = _machine_context(machine, feet, np.array(feet.polygons[0].centroid.coords[0]))
    sim = Simulator(machine, ctx)
    out = lambda name: machine.GetOutputPort(name).Eval(sim.get_context())  # noqa: E731
    sim.AdvanceTo(0.01)
    assert ControllerState(int(out("controller_state")[0])) == ControllerState.LEFT_MID_STANCE_RIGHT_MID_SWING
    assert out("swing_mode")[0] == SwingMode.HOLD and out("time_to_step")[0] == pytest.approx(0.4)
    machine.GetInputPort("icp").FixValue(sim.get_context(), [0.4, 0.1])      # pushed forward
    sim.AdvanceTo(0.1)
    assert out("swing_mode")[0] == SwingMode.STEP and out("stepping")[0] == 1.0
    assert 0.3 < out("time_to_step")[0] < 0.4
    lifted = _feet(plant, x0)
    lifted.reference[1, 2] = 0.05                       # the swing sole is still up
    machine.GetInputPort("feet").FixValue(sim.get_context(), AbstractValue.Make(lifted))
    machine.GetInputPort("trajectory_done").FixValue(sim.get_context(), [1.0])
    sim.AdvanceTo(0.12)
    assert ControllerState(int(out("controller_state")[0])) == \
        ControllerState.LEFT_TERMINAL_STANCE_RIGHT_TERMINAL_SWING
    assert out("swing_mode")[0] == SwingMode.TERMINAL
    machine.GetInputPort("feet").FixValue(sim.get_context(), AbstractValue.Make(feet))  # landed,
    machine.GetInputPort("icp").FixValue(sim.get_context(), feet.reference[:, :2].mean(axis=0))  # captured
    sim.AdvanceTo(0.15)
    assert ControllerState(int(out("controller_state")[0])) == ControllerState.STOP_IN_DOUBLE_SUPPORT
    assert out("steps_taken")[0] == 1.0 and out("legs_in_stance") == pytest.approx([1, 1])
    sim.AdvanceTo(0.5)
    assert ControllerState(int(out("controller_state")[0])) == ControllerState.STOP_IN_DOUBLE_SUPPORT


def test_allowable_regions_forbid_cross_over_in_single_support(plant, x0):
    feet = _feet(plant, x0)
    machine = StateMachine(0.001, BalanceTaskParams(balance_side="left", balance_start=0.0,
                                                    transfer_min_time=0.0, transfer_settle_time=0.0))
    ctx = _machine_context(machine, feet, np.array(feet.polygons[0].centroid.coords[0]))
    (double,) = machine.GetOutputPort("allowable_cop_regions").Eval(ctx)
    assert double.covers(Point(0.0, 0.2)) and double.covers(Point(0.0, -0.2))
    sim = Simulator(machine, ctx)
    sim.AdvanceTo(0.01)
    (single,) = machine.GetOutputPort("allowable_cop_regions").Eval(sim.get_context())
    assert single.covers(Point(0.1, -0.1)) and not single.covers(Point(0.1, 0.05))


def _swing_simulator(plant, x0, mode):
    """A SwingController on its own: standing state, right leg swinging, in `mode`."""
    swing = SwingController(plant, 0.001)
    ctx = swing.CreateDefaultContext()
    swing.GetInputPort("estimated_state").FixValue(ctx, x0)
    swing.GetInputPort("legs_in_stance").FixValue(ctx, [1.0, 0.0])
    swing.GetInputPort("swing_mode").FixValue(ctx, [float(mode)])
    swing.GetInputPort("step_target").FixValue(ctx, [0.25, -0.12, 0.0])
    return swing, Simulator(swing, ctx)


def test_swing_controller_holds_then_steps_through_its_ports(plant, x0):
    swing, sim = _swing_simulator(plant, x0, SwingMode.HOLD)
    sim.AdvanceTo(0.5)
    out = lambda name: swing.GetOutputPort(name).Eval(sim.get_context())  # noqa: E731
    tau = out("swing_torque")
    assert np.all(tau[:6] == 0.0) and np.all(np.isfinite(tau))
    desired = out("swing_foot_desired")
    feet = _feet(plant, x0)
    assert desired[:2] == pytest.approx(feet.reference[1, :2] - [0.04, 0.0], abs=1e-3)  # ankle stays
    assert desired[2] == pytest.approx(0.06 + 0.07)                                      # lifted
    w = out("w_comp")
    assert w[5] > 8.0 * 9.81                 # carries about the leg's weight (9.9 kg) at rest
    swing.GetInputPort("swing_mode").FixValue(sim.get_context(), [float(SwingMode.STEP)])
    sim.AdvanceTo(1.5)
    assert out("swing_foot_desired")[:2] == pytest.approx([0.25, -0.12], abs=1e-6)
    assert out("trajectory_done")[0] == 1.0


def test_footstep_calculator_plans_toward_the_icp_within_the_capture_region(plant, x0):
    feet = _feet(plant, x0)
    calc = FootstepCalculator(0.001, FootstepParams(step_length=0.3, region_margin=0.02))
    ctx = calc.CreateDefaultContext()
    calc.GetInputPort("feet").FixValue(ctx, AbstractValue.Make(feet))
    calc.GetInputPort("support_side").FixValue(ctx, [0.0])
    calc.GetInputPort("icp").FixValue(ctx, [0.3, 0.092])
    # The capture region as the capture-region calculator gives it: cut to the allowable CoP
    # region, which keeps the right foot 0.15 m to the right of the left (stance) foot.
    allowable = no_cross_over_region(feet.reference[0, :2], 0.0, Side.RIGHT, 0.15, 1.0)
    region = box(-1, -1, 1, 1).intersection(allowable)
    calc.GetInputPort("capture_region").FixValue(ctx, AbstractValue.Make(region))
    calc.GetInputPort("stepping").FixValue(ctx, [1.0])
    sim = Simulator(calc, ctx)
    sim.AdvanceTo(0.05)
    target = calc.GetOutputPort("step_target").Eval(sim.get_context())
    ankle = feet.reference[0, :2] - [0.04, 0.0]
    # Eq. 1 straight ahead would cross over onto the stance foot's line; kept 0.15 m + margin aside.
    assert target[0] == pytest.approx(ankle[0] + 0.3, abs=0.02)
    assert target[1] <= feet.reference[0, 1] - 0.15 - 0.02 + 1e-9
    guide = calc.GetOutputPort("guide_point").Eval(sim.get_context())
    assert guide == pytest.approx(target[:2] + [0.04, 0.0], abs=1e-6)
    # After adjust_time the direction is frozen even if the ICP moves.
    sim.AdvanceTo(0.2)
    frozen = calc.GetOutputPort("step_target").Eval(sim.get_context()).copy()
    calc.GetInputPort("icp").FixValue(sim.get_context(), [0.0, -0.4])
    sim.AdvanceTo(0.3)
    assert calc.GetOutputPort("step_target").Eval(sim.get_context()) == pytest.approx(frozen)


def test_pre_swing_applies_only_the_constant_hip_torque(plant, x0):
    swing, sim = _swing_simulator(plant, x0, SwingMode.PRE_SWING)
    sim.AdvanceTo(0.01)
    tau = swing.GetOutputPort("swing_torque").Eval(sim.get_context())
    expected = np.zeros(12)
    expected[8] = -8.0
    assert tau == pytest.approx(expected)


def test_a_push_out_of_double_support_steps_outward_at_once(plant, x0):
    from m2v2.control.balance.state_machine import BalanceMemory, balance_transition, stance_for_a_step
    feet = _feet(plant, x0)
    left, right = (np.array(feet.polygons[s].centroid.coords[0]) for s in Side)
    # Forward: either leg can step; the nearer foot stands. Sideways: the leg on the push's side steps.
    assert stance_for_a_step(feet.polygons, left + [0.3, 0.0]) == Side.LEFT
    assert stance_for_a_step(feet.polygons, left + [0.0, 0.2]) == Side.RIGHT
    assert stance_for_a_step(feet.polygons, right + [0.0, -0.2]) == Side.LEFT
    params = BalanceTaskParams(balance_side="left")
    for state in (ControllerState.STOP_IN_DOUBLE_SUPPORT, ControllerState.TRANSFER_TO_LEFT):
        nxt, m = balance_transition(state, 0.5, 2.0, left + [0.0, 0.2], feet.polygons, BalanceMemory(), params)
        assert nxt == ControllerState.RIGHT_MID_STANCE_LEFT_MID_SWING and m.step_start == 2.0
    # Inside the polygon nothing changes.
    nxt, _ = balance_transition(ControllerState.STOP_IN_DOUBLE_SUPPORT, 0.5, 0.2, 0.5 * (left + right),
                                feet.polygons, BalanceMemory(), params)
    assert nxt == ControllerState.STOP_IN_DOUBLE_SUPPORT


def test_the_transfer_times_out_onto_the_foot_once_the_icp_is_in_it(plant, x0):
    from m2v2.control.balance.state_machine import BalanceMemory, balance_transition
    feet = _feet(plant, x0)
    params = BalanceTaskParams(balance_side="left", transfer_tolerance=0.01, transfer_timeout=2.0)
    off_target = np.array(feet.polygons[Side.LEFT].centroid.coords[0]) + [0.03, 0.0]   # in the foot, 3 cm off
    state = ControllerState.TRANSFER_TO_LEFT
    assert balance_transition(state, 1.9, 2.4, off_target, feet.polygons, BalanceMemory(), params)[0] == state
    assert balance_transition(state, 2.0, 2.5, off_target, feet.polygons, BalanceMemory(), params)[0] == \
        ControllerState.LEFT_MID_STANCE_RIGHT_MID_SWING


def test_the_state_machine_on_vertices_equals_it_on_shapely_polygons(plant, x0):
    """The state machine's support polygon, desired ICP and transitions computed from the
    feet's corners equal those from the shapely polygons (to the bit where shapely computes
    a number), in every state, for feet moved off the standing pose."""
    import math

    from shapely.geometry import Polygon

    from m2v2.control.balance.state_machine import (
        BalanceMemory,
        _desired_icp_of,
        _support_of,
        balance_transition,
        desired_icp_for_balancing,
        support_polygon_of,
    )
    from m2v2.control.gait import ControllerState
    from m2v2.control.support_geometry import FeetState, LazyPolygons

    rng = np.random.default_rng(3)
    params = BalanceTaskParams(balance_side="left")
    for k in range(40):
        x = x0.copy()
        x[4:7] += rng.normal(0.0, 0.02, 3)      # the pelvis moved, the legs bent
        x[7:19] += rng.normal(0.0, 0.1, 12)
        feet = _feet(plant, x)
        assert isinstance(feet.polygons, LazyPolygons)
        shapely_only = FeetState(list(feet.polygons), feet.reference, feet.reference_velocity, feet.rotation)
        for state in ControllerState:
            S = _support_of(state, feet)
            assert isinstance(S, Polygon)
            assert list(S.exterior.coords) == list(support_polygon_of(state, feet.polygons).exterior.coords)
            assert np.array_equal(_desired_icp_of(state, feet), desired_icp_for_balancing(state, feet.polygons))
            assert np.array_equal(_desired_icp_of(state, shapely_only), desired_icp_for_balancing(state, feet.polygons))
            icp = feet.reference[:, :2].mean(axis=0) + rng.normal(0.0, 0.12, 2)
            memory = BalanceMemory(step_start=math.nan if k % 2 else 1.0)
            for t_in in (0.0, 0.5, 3.0):
                a = balance_transition(state, t_in, 2.0 + t_in, icp, feet.polygons, memory, params, 0.05)
                b = balance_transition(state, t_in, 2.0 + t_in, icp, feet.polygons, memory, params, 0.05,
                                       feet=feet)
                assert a[0] == b[0] and str(a[1]) == str(b[1])


def test_the_transfer_ends_once_the_unloading_foot_has_left_the_ground(plant, x0):
    """On a robot whose true leg is lighter than the model, the unloaded leg's gravity
    compensation floats its foot up in the transfer: once that foot is transfer_lift_height
    above the support foot, the robot stands on the support foot, settled or not."""
    from m2v2.control.balance.state_machine import BalanceMemory, balance_transition
    feet = _feet(plant, x0)
    params = BalanceTaskParams(balance_side="left", transfer_lift_height=0.01)
    state = ControllerState.TRANSFER_TO_LEFT
    far = np.array(feet.polygons[Side.LEFT].centroid.coords[0]) + [0.03, 0.0]   # not settled
    assert balance_transition(state, 0.3, 0.8, far, feet.polygons, BalanceMemory(), params,
                              unloading_lift=0.009)[0] == state
    assert balance_transition(state, 0.3, 0.8, far, feet.polygons, BalanceMemory(), params,
                              unloading_lift=0.011)[0] == ControllerState.LEFT_MID_STANCE_RIGHT_MID_SWING


def test_the_state_machine_measures_the_unloading_foot_from_the_support_foot(plant, x0):
    """Through the ports: the right foot raised 2 cm above the left in the transfer to the
    left ends the transfer; raised 5 mm it does not."""
    params = BalanceTaskParams(balance_side="left", balance_start=0.0, transfer_min_time=10.0)
    for rise, expected in ((0.005, ControllerState.TRANSFER_TO_LEFT),
                           (0.02, ControllerState.LEFT_MID_STANCE_RIGHT_MID_SWING)):
        feet = _feet(plant, x0)
        feet.reference[Side.RIGHT, 2] += rise
        machine = StateMachine(0.001, params)
        target = np.array(feet.polygons[Side.LEFT].centroid.coords[0]) + [0.03, 0.0]
        sim = Simulator(machine, _machine_context(machine, feet, target))
        sim.AdvanceTo(0.05)
        assert ControllerState(int(machine.GetOutputPort("controller_state").Eval(sim.get_context())[0])) == expected


def test_a_step_that_meets_the_ground_in_mid_swing_has_landed(plant, x0):
    """A step whose swing sole comes down below touchdown_height in mid swing, at least
    touchdown_min_time after the step began, has landed (a sideways step touching down short
    of its target); at lift-off, before that time, the sole on the ground is no landing."""
    from m2v2.control.balance.state_machine import BalanceMemory, balance_transition
    feet = _feet(plant, x0)
    params = BalanceTaskParams(balance_side="left", touchdown_height=0.008, touchdown_min_time=0.2)
    state = ControllerState.LEFT_MID_STANCE_RIGHT_MID_SWING
    out = np.array([0.4, 0.1])                           # the ICP out of the stance foot
    stepping = BalanceMemory(step_start=1.0)
    assert balance_transition(state, 1.0, 1.1, out, feet.polygons, stepping, params,
                              swing_sole_height=0.002)[0] == state           # just lifting
    assert balance_transition(state, 1.0, 1.3, out, feet.polygons, stepping, params,
                              swing_sole_height=0.02)[0] == state            # still up
    nxt, m = balance_transition(state, 1.0, 1.3, out, feet.polygons, stepping, params, swing_sole_height=0.005)
    assert nxt == ControllerState.STOP_IN_DOUBLE_SUPPORT and m.steps_taken == 1 and np.isnan(m.step_start)
    # Off (inf): only terminal swing lands, as before.
    never = BalanceTaskParams(balance_side="left", touchdown_min_time=float("inf"))
    assert balance_transition(state, 1.0, 1.3, out, feet.polygons, stepping, never,
                              swing_sole_height=0.005)[0] == state
    # One-leg balance with the swing leg held (no step under way): never a landing.
    assert balance_transition(state, 1.0, 1.3, feet.reference[0, :2], feet.polygons, BalanceMemory(), params,
                              swing_sole_height=0.005)[0] == state



def test_allowable_cop_regions_in_double_support_are_unbounded_grounds_box_to_the_bit():
    # The state machines' per-tick regions in double support are unbounded_ground's box about
    # the feet's mean reference point, vertex for vertex (near the origin too, where
    # unbounded_ground snaps tiny coordinates); on one foot they are no_cross_over_region's, whose
    # own test holds it to its plain form.
    import shapely
    from pydrake.math import RollPitchYaw, RotationMatrix

    from m2v2.capturability.geometry import unbounded_ground
    from m2v2.control.footsteps import allowable_cop_regions

    rng = np.random.default_rng(3)
    for i in range(300):
        reference = rng.uniform(-3.0, 3.0, (2, 3))
        if i % 30 == 0:
            reference[:, :2] = [[1e-120, 0.0], [-1e-120, 0.0]]
        rotation = np.array([RotationMatrix(RollPitchYaw(*rng.uniform(-0.2, 0.2, 2), rng.uniform(-4.0, 4.0))).matrix()
                             for _ in range(2)])
        for width, size in ((0.15, 1.0), (0.13, 0.5), (0.0, 2.0)):
            a = allowable_cop_regions(reference, rotation, None, width, size)
            b = unbounded_ground(reference[:, :2].mean(axis=0), size)
            assert [shapely.to_wkb(p) for p in a] == [shapely.to_wkb(p) for p in b]
