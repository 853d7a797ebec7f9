"""Which leg steps and whether one step or two (m2v2.control.balance.step_choice), and the
state machine's and footstep calculator's use of it, on the standing feet."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from shapely.geometry import Point, Polygon

from m2v2.capturability.capture_region import capture_polygons, capture_region, omega0_of
from m2v2.control.balance.footstep_calculator import FootstepCalculator, FootstepParams, balancing_step
from m2v2.control.balance.state_machine import BalanceMemory, BalanceTaskParams, balance_transition, stance_for_a_step
from m2v2.control.balance.step_choice import (
    StepCapturability,
    short_step_region,
    stance_capture_areas,
    stance_for_capture,
)
from m2v2.control.footsteps import no_cross_over_region
from m2v2.control.gait import ControllerState
from m2v2.control.support_geometry import controller_plant, feet_state
from m2v2.model import SOLE_HALF_WIDTH, Posture, Side, nominal_com_height, sole_r_max, standing_state

WIDTH = 0.12   # the balancing task's allowable width: min_step_width less the region margin


@pytest.fixture(scope="module")
def feet():
    plant = controller_plant()
    instance = plant.GetModelInstanceByName("m2v2")
    ctx = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(ctx, standing_state(plant, instance, Posture(), ground_clearance=0.0))
    return feet_state(plant, ctx)


@pytest.fixture(scope="module")
def cap():
    plant = controller_plant()
    z0 = nominal_com_height(plant, plant.GetModelInstanceByName("m2v2"), Posture())
    return StepCapturability(omega0_of(z0), sole_r_max(), 0.45, 0.4)


def _centre(feet, side):
    return np.array(feet.polygons[side].centroid.coords[0])


def test_sideways_out_of_double_support_the_regions_leave_the_choice_to_the_geometric_rule(feet, cap):
    """1 cm outside the left foot: in the 3D-LIPM neither stance has a 1-step region (the
    right leg may not cross over; from the right foot the ICP runs away in 0.4 s), so there
    is nothing to choose by; standing on the left, a short step would lead to a 2-step one."""
    icp = _centre(feet, Side.LEFT) + [0.0, 0.065]
    assert stance_for_capture(feet.polygons, feet.reference, feet.rotation, icp, WIDTH, 0.4, cap) is None
    assert stance_for_a_step(feet.polygons, icp) == Side.RIGHT          # the leg on the push's side steps
    one, two = stance_capture_areas(feet.polygons, feet.reference, feet.rotation, Side.LEFT, icp, WIDTH, 0.4, cap)
    assert one == 0.0 and two > 0.0


def test_a_forward_push_on_the_loaded_foot_stands_on_it(feet, cap):
    """The weight transfer's case: the ICP ahead of the left foot and a little to its outer
    side. The old rule (stance_for_a_step) stood on the right foot and lifted the loaded left
    one, whose step then came too late; the capture regions stand on the left."""
    icp = _centre(feet, Side.LEFT) + [0.12, 0.006]
    assert stance_for_a_step(feet.polygons, icp) == Side.RIGHT
    assert stance_for_capture(feet.polygons, feet.reference, feet.rotation, icp, WIDTH, 0.4, cap) == Side.LEFT


def test_nothing_to_choose_by_far_out(feet, cap):
    icp = _centre(feet, Side.LEFT) + [3.0, 0.0]
    assert stance_for_capture(feet.polygons, feet.reference, feet.rotation, icp, WIDTH, 0.4, cap) is None
    assert stance_capture_areas(feet.polygons, feet.reference, feet.rotation, Side.LEFT, icp, WIDTH, 0.4,
                                cap) == (0.0, 0.0)


def test_a_push_toward_the_stance_side_has_no_one_step_region_but_a_two_step_one(feet, cap):
    """On the left foot with the ICP just past its outer edge: nothing to catch in one step on
    the right leg's side; the short step lands in the 2-step region, on its own side, near
    the stance foot (where the second step starts from)."""
    left = Side.LEFT
    icp = _centre(feet, left) + [0.0, 0.07]
    own = no_cross_over_region(feet.reference[left, :2], 0.0, Side.RIGHT, 0.15, 2.0)
    one = capture_region(capture_polygons(feet.polygons[left], icp, [own], 0.4, cap.omega0, cap.r_max, cap.l_max),
                         feet.reference[left, :2])
    assert one.intersection(own).is_empty
    region = short_step_region(feet.polygons[left], feet.reference[left, :2], icp, own, 0.4, cap)
    assert region.area > 0.0
    assert own.buffer(1e-9).covers(region)                               # never across the stance foot
    nearest = region.exterior.interpolate(region.exterior.project(Point(icp)))
    assert feet.reference[left, 1] - 0.15 - 0.03 < nearest.y <= feet.reference[left, 1] - 0.15 + 1e-9


def test_the_short_step_falls_back_to_the_own_side_when_two_steps_cannot_catch_it(feet, cap):
    left = Side.LEFT
    icp = _centre(feet, left) + [0.0, 0.6]
    own = no_cross_over_region(feet.reference[left, :2], 0.0, Side.RIGHT, 0.15, 2.0)
    region = short_step_region(feet.polygons[left], feet.reference[left, :2], icp, own, 0.4, cap)
    assert region.area == pytest.approx(own.intersection(Point(feet.reference[left, :2]).buffer(0.45)).area,
                                        rel=0.02)


def _calculator(feet, cap, icp, allowed):
    calc = FootstepCalculator(0.001, min_step_width=0.15, capturability=cap)
    ctx = calc.CreateDefaultContext()
    calc.GetInputPort("feet").FixValue(ctx, AbstractValue.Make(feet))
    calc.GetInputPort("support_side").FixValue(ctx, [float(Side.LEFT)])
    calc.GetInputPort("icp").FixValue(ctx, icp)
    calc.GetInputPort("capture_region").FixValue(ctx, AbstractValue.Make(Polygon()))  # nothing in 1 step
    calc.GetInputPort("stepping").FixValue(ctx, [1.0])
    calc.GetInputPort("time_to_step").FixValue(ctx, [0.4])
    calc.GetInputPort("short_step_allowed").FixValue(ctx, [float(allowed)])
    sim = Simulator(calc, ctx)
    sim.AdvanceTo(0.05)
    out = lambda name: calc.GetOutputPort(name).Eval(sim.get_context())  # noqa: E731
    return out("step_target"), out("short_step")[0]


@pytest.mark.parametrize("allowed", [True, False], ids=["short_step", "second_step"])
def test_footstep_calculator_never_crosses_over_toward_the_stance_side(feet, cap, allowed):
    """Balancing on the left, ICP past the foot's outer (left) edge, empty 1-step region:
    Eq. 1's point is across the stance foot. The first step becomes a short one beside the
    stance foot (flagged); a step that may not be short still never crosses its line."""
    icp = _centre(feet, Side.LEFT) + [0.0, 0.07]
    target, short = _calculator(feet, cap, icp, allowed)
    assert short == (1.0 if allowed else 0.0)
    ref_y = target[1]                                  # level foot: the offset is along x only
    stance_y = feet.reference[Side.LEFT, 1]
    if allowed:          # short: right beside the stance foot, the soles 2 cm apart
        assert ref_y == pytest.approx(stance_y - FootstepParams().short_step_width, abs=1e-6)
    else:                # nothing capturable, Eq. 1's point (across, y > stance_y) kept on its side
        assert balancing_step(feet.reference[Side.LEFT, :2] - [0.04, 0.0], icp, 0.3)[1] > stance_y
        assert ref_y == pytest.approx(stance_y - 2.0 * SOLE_HALF_WIDTH, abs=1e-6)


def test_the_second_step_follows_a_short_one(feet):
    params = BalanceTaskParams(balance_side="left", second_step_delay=0.05)
    left = _centre(feet, Side.LEFT)
    outside = left + [0.0, 0.2]
    terminal = ControllerState.LEFT_TERMINAL_STANCE_RIGHT_TERMINAL_SWING
    # The short step lands (the right sole down): a second step is owed, standing on the right.
    nxt, m = balance_transition(terminal, 0.3, 4.0, outside, feet.polygons, BalanceMemory(step_start=3.6),
                                params, swing_sole_height=0.0, short_step=True)
    assert nxt == ControllerState.STOP_IN_DOUBLE_SUPPORT and m.second_step_stance == Side.RIGHT
    assert m.steps_taken == 1
    # Not before the delay; then on the foot just put down, whatever the regions would say.
    nxt, m1 = balance_transition(nxt, 0.02, 4.02, outside, feet.polygons, m, params)
    assert nxt == ControllerState.STOP_IN_DOUBLE_SUPPORT and m1.second_step_stance == Side.RIGHT
    nxt, m2 = balance_transition(nxt, 0.05, 4.05, outside, feet.polygons, m1, params,
                                 choose_stance=lambda: Side.LEFT)
    assert nxt == ControllerState.RIGHT_MID_STANCE_LEFT_MID_SWING and m2.step_start == 4.05
    assert m2.second_step_stance is None
    # Caught by the short step alone (ICP inside): no second step, and none owed any more.
    inside = 0.5 * (left + _centre(feet, Side.RIGHT))
    nxt, m3 = balance_transition(ControllerState.STOP_IN_DOUBLE_SUPPORT, 0.05, 4.05, inside, feet.polygons, m1,
                                 params)
    assert nxt == ControllerState.STOP_IN_DOUBLE_SUPPORT and m3.second_step_stance is None
    # Only a first step is ever short: after the second, nothing more is owed.
    _, m4 = balance_transition(terminal, 0.3, 4.5, outside, feet.polygons,
                               BalanceMemory(step_start=4.1, steps_taken=1), params,
                               swing_sole_height=0.0, short_step=True)
    assert m4.steps_taken == 2 and m4.second_step_stance is None


def test_state_machine_allows_a_short_step_only_before_the_first_step(feet):
    from m2v2.control.balance.state_machine import StateMachine
    machine = StateMachine(0.001, BalanceTaskParams(balance_side="none"))
    ctx = machine.CreateDefaultContext()
    machine.GetInputPort("feet").FixValue(ctx, AbstractValue.Make(feet))
    machine.GetInputPort("icp").FixValue(ctx, _centre(feet, Side.LEFT))
    machine.GetInputPort("trajectory_done").FixValue(ctx, [0.0])
    assert machine.GetOutputPort("short_step_allowed").Eval(ctx)[0] == 1.0
    x = ctx.get_mutable_discrete_state(0)   # the MachineState group
    x.SetAtIndex(4, 1.0)                                   # one step taken
    assert machine.GetOutputPort("short_step_allowed").Eval(ctx)[0] == 0.0
