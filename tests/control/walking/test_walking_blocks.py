"""The walking task's numerics and LeafSystems through their ports: the command schedule,
the walking footstep calculator (Sec. 4.3.2, Eq. 3) and the walking state machine (Fig. 3)."""

import copy
import math

import numpy as np
import pytest
import shapely
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from shapely.geometry import Point, box

from m2v2.control.gait import ControllerState, SwingMode
from m2v2.control.swing_controller import SwingParams, touchdown_distance
from m2v2.control.walking.commands import WalkCommand, WalkSchedule
from m2v2.control.walking.controller import WalkingController
from m2v2.control.walking.footstep_calculator import (
    WalkingFootstepCalculator,
    WalkingStepParams,
    guide_point,
    landing_lead_limit,
    predicted_icp,
    step_was_moved,
    toward_icp,
    walking_step,
)
from m2v2.control.walking.state_machine import (
    WalkingMemory,
    WalkingStateMachine,
    WalkingTaskParams,
    desired_icp_for_walking,
    legs_in_stance,
    soonest_landing,
    swing_mode,
    toe_point,
    walking_transition,
)
from m2v2.control.walking.toe_off import ToeOffSupport, toe_strip
from m2v2.model import Side

from conftest import stepping_on_the_left


def test_schedule_interpolates_and_holds():
    s = WalkSchedule([WalkCommand(0.0, 0.0, 0.0), WalkCommand(2.0, 0.4, 1.0)])
    assert s.at(1.0) == pytest.approx((0.2, 0.5))
    assert s.at(5.0) == pytest.approx((0.4, 1.0))
    assert WalkSchedule().at(3.0) == (0.0, 0.0)
    with pytest.raises(ValueError, match=r"commands.keyframes\[1\].time"):
        WalkSchedule([WalkCommand(1.0), WalkCommand(1.0)]).validate("commands")


def test_step_length_is_gain_times_speed_and_width_is_constant():
    p = WalkingStepParams(step_time_gain=1.0, step_width=0.2, max_step_length=0.4)
    ref, yaw = walking_step(np.array([0.0, 0.1]), 0.0, Side.RIGHT, 0.35, 0.0, p)
    assert ref == pytest.approx([0.35, -0.1]) and yaw == 0.0
    ref, _ = walking_step(np.array([0.0, -0.1]), 0.0, Side.LEFT, 0.35, 0.0, p)
    assert ref == pytest.approx([0.35, 0.1])
    ref, _ = walking_step(np.zeros(2), 0.0, Side.LEFT, 2.0, 0.0, p)       # clamped
    assert ref[0] == pytest.approx(0.4)
    ref, _ = walking_step(np.zeros(2), 0.0, Side.LEFT, 0.0, 0.0, p)       # closing step
    assert ref == pytest.approx([0.0, 0.2])


def test_the_step_after_a_recovery_step_limits_the_swing_foots_travel():
    """Planned from the swing foot too, the step is shortened so that the foot travels at
    most max_travel_after_recovery forward, and never lands behind the stance foot; a swing
    foot no further behind than usual gets the ordinary step."""
    p = WalkingStepParams(step_time_gain=1.0, step_width=0.2, max_travel_after_recovery=0.7)
    stance = np.array([1.0, 0.1])
    ordinary, _ = walking_step(stance, 0.0, Side.RIGHT, 0.35, 0.0, p)
    off = WalkingStepParams(step_time_gain=1.0, step_width=0.2)      # the default: not limited
    assert walking_step(stance, 0.0, Side.RIGHT, 0.35, 0.0, off, swing_reference=np.array([0.1, -0.1]))[0] == \
        pytest.approx(ordinary)
    ref, _ = walking_step(stance, 0.0, Side.RIGHT, 0.35, 0.0, p, swing_reference=np.array([0.65, -0.1]))
    assert ref == pytest.approx(ordinary)
    ref, _ = walking_step(stance, 0.0, Side.RIGHT, 0.35, 0.0, p, swing_reference=np.array([0.4, 0.0]))
    assert ref == pytest.approx([1.1, -0.1])     # 0.6 m behind: 0.1 m ahead of the stance foot
    ref, _ = walking_step(stance, 0.0, Side.RIGHT, 0.35, 0.0, p, swing_reference=np.array([0.1, -0.1]))
    assert ref == pytest.approx([1.0, -0.1])     # beside it, not behind
    # Along the walking direction: turned 90 degrees, "behind" is -y.
    ref, _ = walking_step(stance, math.pi / 2, Side.RIGHT, 0.35, math.pi / 2, p,
                          swing_reference=np.array([1.2, -0.5]))
    assert ref == pytest.approx([1.2, 0.2])


def test_step_yaw_turns_toward_the_heading_at_most_max_turn():
    p = WalkingStepParams(max_turn=0.3)
    _, yaw = walking_step(np.zeros(2), 0.0, Side.LEFT, 0.3, math.pi / 2, p)
    assert yaw == pytest.approx(0.3)
    _, yaw = walking_step(np.zeros(2), 0.1, Side.LEFT, 0.3, 0.2, p)
    assert yaw == pytest.approx(0.2)
    # The lateral offset is in the frame halfway between the feet's yaws.
    ref, yaw = walking_step(np.zeros(2), 0.0, Side.LEFT, 0.0, 1.0, WalkingStepParams(step_width=0.2))
    assert ref == pytest.approx(0.2 * np.array([-math.sin(0.15), math.cos(0.15)]))


def test_guide_point_is_ahead_and_inside_of_the_planned_step():
    # A left step at yaw 0: 'inside' is toward the right (stance) foot, -y.
    g = guide_point(np.array([0.3, 0.1]), 0.0, Side.LEFT, 0.4, kxx=0.1, kxy=0.05)
    assert g == pytest.approx([0.34, 0.08])
    g = guide_point(np.array([0.3, -0.1]), math.pi / 2, Side.RIGHT, 0.4, kxx=0.1, kxy=0.05)
    assert g == pytest.approx([0.3 - 0.02, -0.1 + 0.04])


def _t(state, feet, memory, icp, t=1.0, time_in_state=1.0, speed=0.35, height=math.inf, done=False,
       params=WalkingTaskParams()):
    return walking_transition(state, time_in_state, t, np.asarray(icp, dtype=float), feet, memory, params,
                              speed, height, done)


def test_the_walking_cycle(feet):
    S = ControllerState
    left_ref = feet.reference[Side.LEFT, :2]
    # A stop starts walking once commanded and at least min_stop_time has passed.
    assert _t(S.STOP_IN_DOUBLE_SUPPORT, feet, WalkingMemory(), left_ref, speed=0.0)[0] == S.STOP_IN_DOUBLE_SUPPORT
    assert _t(S.STOP_IN_DOUBLE_SUPPORT, feet, WalkingMemory(), left_ref, time_in_state=0.1)[0] == \
        S.STOP_IN_DOUBLE_SUPPORT
    state, m = _t(S.STOP_IN_DOUBLE_SUPPORT, feet, WalkingMemory(), left_ref)
    assert state == S.TRANSFER_TO_LEFT
    state, m = _t(state, feet, m, left_ref)
    assert state == S.LEFT_LOADING_RIGHT_PRE_SWING
    # Loading: nothing happens while the ICP is behind the front foot's middle ...
    behind = left_ref - [0.03, 0.0]
    state, m = _t(state, feet, m, behind, t=2.0, time_in_state=0.1)
    assert math.isnan(m.pre_swing_since) and swing_mode(state, m) == SwingMode.NONE
    assert list(legs_in_stance(state, m)) == [1.0, 1.0]
    # ... then pre-swing: the right leg stops supporting, for pre_swing_time.
    state, m = _t(state, feet, m, left_ref + [0.03, 0.0], t=2.0)
    assert m.pre_swing_since == 2.0 and swing_mode(state, m) == SwingMode.PRE_SWING
    assert list(legs_in_stance(state, m)) == [1.0, 0.0]
    state, m = _t(state, feet, m, left_ref + [0.03, 0.0], t=2.02)
    assert state == S.LEFT_LOADING_RIGHT_PRE_SWING
    state, m = _t(state, feet, m, left_ref + [0.03, 0.0], t=2.06)
    assert state == S.LEFT_MID_STANCE_RIGHT_MID_SWING and m.swing_since == 2.06 and not m.closing
    assert swing_mode(state, m) == SwingMode.STEP
    # Mid swing -> terminal swing when the trajectory is done; an early low foot is not a
    # touchdown before touchdown_min_time.
    assert _t(state, feet, m, left_ref, t=2.1, height=0.0)[0] == state
    state, m = _t(state, feet, m, left_ref, t=2.5, done=True)
    assert state == S.LEFT_TERMINAL_STANCE_RIGHT_TERMINAL_SWING and swing_mode(state, m) == SwingMode.TERMINAL
    # Touchdown of the right foot: the right leg loads, one step taken.
    state, m = _t(state, feet, m, left_ref, t=2.6, time_in_state=0.1, height=0.005)
    assert state == S.RIGHT_LOADING_LEFT_PRE_SWING and m.steps_taken == 1


def test_a_stop_command_closes_with_one_step_then_stops(feet):
    S = ControllerState
    m = WalkingMemory(pre_swing_since=1.0)
    state, m = _t(S.RIGHT_LOADING_LEFT_PRE_SWING, feet, m, feet.reference[Side.RIGHT, :2], t=1.1, speed=0.0)
    assert state == S.RIGHT_MID_STANCE_LEFT_MID_SWING and m.closing
    state, m = _t(state, feet, m, feet.reference[Side.RIGHT, :2], t=1.6, height=0.0, speed=0.0)
    assert state == S.LEFT_LOADING_RIGHT_PRE_SWING
    state, m = _t(state, feet, m, feet.reference[Side.LEFT, :2], t=1.7, speed=0.0)
    assert state == S.STOP_IN_DOUBLE_SUPPORT


def test_terminal_swing_times_out(feet):
    p = WalkingTaskParams(touchdown_timeout=0.4)
    state, m = _t(ControllerState.LEFT_TERMINAL_STANCE_RIGHT_TERMINAL_SWING, feet,
                  WalkingMemory(swing_since=0.0), feet.reference[0, :2], t=1.0, time_in_state=0.41, params=p)
    assert state == ControllerState.RIGHT_LOADING_LEFT_PRE_SWING


def test_footstep_calculator_plans_at_swing_start_and_moves_only_when_it_must(feet):
    calc = WalkingFootstepCalculator(0.001, WalkingStepParams(step_time_gain=1.0, step_width=0.2,
                                                              region_margin=0.02))
    ctx = stepping_on_the_left(calc, feet)
    sim = Simulator(calc, ctx)
    sim.AdvanceTo(0.01)
    out = lambda name: calc.GetOutputPort(name).Eval(sim.get_context())  # noqa: E731
    ref = feet.reference[Side.LEFT, :2] + [0.3, -0.2]
    assert out("planned_step") == pytest.approx([*ref, 0.0])
    assert out("step_target") == pytest.approx([ref[0] - 0.04, ref[1], 0.0])       # the ankle
    assert out("guide_point") == pytest.approx(ref + [0.1 * 0.3, 0.1 * 0.3])      # inside: +y
    # The command changing mid swing does not re-plan; a capture region that excludes the
    # step moves it inside by the margin (Fig. 20).
    calc.GetInputPort("walking_command").FixValue(sim.get_context(), [0.0, 1.0])
    calc.GetInputPort("capture_region").FixValue(sim.get_context(), AbstractValue.Make(
        box(ref[0] - 0.5, ref[1] - 0.5, ref[0] + 0.5, ref[1] - 0.1)))
    sim.AdvanceTo(0.02)
    assert out("planned_step") == pytest.approx([*ref, 0.0])
    assert out("step_target")[1] == pytest.approx(ref[1] - 0.12)
    # Out of the swing, no step.
    calc.GetInputPort("stepping").FixValue(sim.get_context(), [0.0])
    sim.AdvanceTo(0.03)
    assert np.isnan(out("step_target")[:2]).all() and np.isnan(out("guide_point")).all()


def test_state_machine_ports_from_a_stop(feet):
    machine = WalkingStateMachine(0.001, WalkingTaskParams(min_stop_time=0.1))
    ctx = machine.CreateDefaultContext()
    machine.GetInputPort("feet").FixValue(ctx, AbstractValue.Make(feet))
    machine.GetInputPort("icp").FixValue(ctx, feet.reference[:, :2].mean(axis=0))
    machine.GetInputPort("trajectory_done").FixValue(ctx, [0.0])
    machine.GetInputPort("walking_command").FixValue(ctx, [0.3, 0.0])
    machine.GetInputPort("guide_point").FixValue(ctx, [math.nan, math.nan])
    machine.GetInputPort("step_target").FixValue(ctx, [math.nan, math.nan, math.nan])
    sim = Simulator(machine, ctx)
    out = lambda name: machine.GetOutputPort(name).Eval(sim.get_context())  # noqa: E731
    assert out("controller_state")[0] == ControllerState.STOP_IN_DOUBLE_SUPPORT
    assert out("desired_icp") == pytest.approx(feet.reference[:, :2].mean(axis=0))
    sim.AdvanceTo(0.2)
    assert out("controller_state")[0] == ControllerState.LEFT_LOADING_RIGHT_PRE_SWING
    # Loading: the desired ICP is near the toes of the front (left) foot, inside it.
    d = out("desired_icp")
    assert feet.polygons[Side.LEFT].contains(Point(d))
    assert d[0] > feet.reference[Side.LEFT, 0] and d[1] < feet.reference[Side.LEFT, 1]
    assert out("legs_in_stance") == pytest.approx([1.0, 1.0]) and out("toe_off")[0] == 0.0
    assert out("desired_pelvis_rpy") == pytest.approx([0.0, 0.0, 0.0])


def test_toe_strip_is_the_front_of_the_sole(feet):
    from m2v2.model import SOLE_X
    sole = feet.corners[Side.LEFT]
    strip = toe_strip(sole, 0.04)
    full = shapely.Polygon(sole)
    cut = shapely.Polygon(strip)
    assert cut.is_valid and shapely.Polygon(strip).exterior.is_ccw
    assert cut.area == pytest.approx(full.area * 0.04 / (SOLE_X[1] - SOLE_X[0]), rel=1e-9)
    assert full.buffer(1e-9).contains(cut)
    # Its far edge is the toe edge: the two toe corners are kept.
    assert strip[0] == pytest.approx(sole[0]) and strip[3] == pytest.approx(sole[3])
    assert toe_strip(sole, 1.0) == pytest.approx(sole)


def test_toe_off_support_cuts_only_the_stance_foot_in_terminal_stance(feet):
    block = ToeOffSupport(0.04)
    ctx = block.CreateDefaultContext()
    block.GetInputPort("feet").FixValue(ctx, AbstractValue.Make(feet))
    block.GetInputPort("support_side").FixValue(ctx, [float(Side.RIGHT)])
    block.GetInputPort("toe_off").FixValue(ctx, [0.0])
    same = block.GetOutputPort("feet").Eval(ctx)                      # not in terminal stance
    assert all(a.equals(b) for a, b in zip(same.polygons, feet.polygons))
    block.GetInputPort("toe_off").FixValue(ctx, [1.0])
    out = block.GetOutputPort("feet").Eval(ctx)
    assert out.polygons[Side.LEFT].equals(feet.polygons[Side.LEFT])
    assert out.polygons[Side.RIGHT].area == pytest.approx(feet.polygons[Side.RIGHT].area * 0.04 / 0.22)
    assert out.vertices(Side.RIGHT) == [tuple(c) for c in toe_strip(feet.corners[Side.RIGHT], 0.04).tolist()]
    assert feet.polygons[Side.RIGHT].area == pytest.approx(0.22 * 0.11)   # the input is untouched


def test_a_stop_command_in_loading_stops_on_both_feet(feet):
    S = ControllerState
    between = feet.reference[:, :2].mean(axis=0)       # the ICP inside both feet
    state, m = _t(S.LEFT_LOADING_RIGHT_PRE_SWING, feet, WalkingMemory(), between, t=2.0, speed=0.0)
    assert state == S.STOP_IN_DOUBLE_SUPPORT and m.steps_taken == 0
    # The ICP already out past the front foot's toes: no stop there, the step goes on.
    beyond = feet.reference[Side.LEFT, :2] + [0.3, 0.0]
    state, m = _t(S.LEFT_LOADING_RIGHT_PRE_SWING, feet, WalkingMemory(), beyond, t=2.0, speed=0.0)
    assert state == S.LEFT_LOADING_RIGHT_PRE_SWING


def test_soonest_landing_is_the_bang_bang_time():
    """From rest 0.5 m from the step at 12 m/s^2: 2 sqrt(0.5 / 12) = 0.408 s. Already moving
    toward it at 1.2 m/s: (-1.2 + 2 sqrt(0.72 + 6)) / 12 = 0.332 s; moving across at 1.2
    m/s adds 1.2 / 12 = 0.1 s. The target is the ankle: its contact reference point is 4 cm
    ahead at yaw 0."""
    target = np.array([0.5 - 0.04, 0.0, 0.0])
    assert soonest_landing(np.zeros(2), np.zeros(2), target, 12.0) == pytest.approx(2 * math.sqrt(0.5 / 12))
    assert soonest_landing(np.zeros(2), np.array([1.2, 0.0]), target, 12.0) == \
        pytest.approx((-1.2 + 2 * math.sqrt(0.72 + 6.0)) / 12)
    assert soonest_landing(np.zeros(2), np.array([0.0, 1.2]), target, 12.0) == \
        pytest.approx(2 * math.sqrt(0.5 / 12) + 0.1)


def test_soonest_landing_is_when_the_sole_meets_the_ground_short_of_the_target():
    """The walking swing lowers its sole to 1 cm below the ground at 0.6 m per metre left, so
    it is on the ground 1/60 m short of the target: sqrt(2 / 60 / 12) = 0.0527 s before the
    0.408 s bang-bang time from rest 0.5 m away at 12 m/s^2; a step already within that
    distance lands now."""
    swing = WalkingController().swing
    assert touchdown_distance(swing) == pytest.approx(1.0 / 60.0)
    assert touchdown_distance(SwingParams(landing_height=0.0)) == 0.0
    target = np.array([0.5 - 0.04, 0.0, 0.0])
    d = touchdown_distance(swing)
    assert soonest_landing(np.zeros(2), np.zeros(2), target, 12.0, d) == \
        pytest.approx(2 * math.sqrt(0.5 / 12) - math.sqrt(2 * d / 12))
    near = np.array([0.005 - 0.04, 0.0, 0.0])
    assert soonest_landing(np.zeros(2), np.zeros(2), near, 12.0, d) == 0.0
    with pytest.raises(ValueError, match=r"^touchdown_distance: "):
        WalkingStateMachine(0.001, touchdown_distance=-0.01)


def test_a_step_toward_the_icp_keeps_its_width_and_reach():
    """Right foot in stance at the origin, heading +x, the left leg steps: toward an ICP at
    (0.2, 0.3) it goes there; at (0.2, 0.05), across no line: 0.15 m to the left; at (0.8, 0.4)
    no further than 0.55 m."""
    stance = np.zeros(2)
    assert toward_icp(np.array([0.2, 0.3]), stance, 0.0, Side.LEFT, 0.15, 0.55) == pytest.approx([0.2, 0.3])
    assert toward_icp(np.array([0.2, 0.05]), stance, 0.0, Side.LEFT, 0.15, 0.55) == pytest.approx([0.2, 0.15])
    far = toward_icp(np.array([0.8, 0.4]), stance, 0.0, Side.LEFT, 0.15, 0.55)
    assert np.hypot(*far) == pytest.approx(0.55) and far[1] / far[0] == pytest.approx(0.5)
    # Turned by 90 degrees the same geometry turns with the stance foot.
    turned = toward_icp(np.array([-0.05, 0.2]), stance, math.pi / 2, Side.LEFT, 0.15, 0.55)
    assert turned == pytest.approx([-0.15, 0.2])


def test_predicted_icp_runs_away_from_the_nearest_sole_point():
    """ICP 0.1 m left of a sole whose left edge is y = 0.05 (CoP there): after t it is
    0.05 + 0.1 e^(omega0 t) to the left, plus the overshoot along the same line."""
    sole = box(-0.1, -0.05, 0.1, 0.05)
    p = predicted_icp(np.array([0.0, 0.15]), sole, 3.0, 0.2)
    assert p == pytest.approx([0.0, 0.05 + 0.1 * math.exp(0.6)])
    assert predicted_icp(np.array([0.0, 0.15]), sole, 3.0, 0.2, overshoot=0.04)[1] == pytest.approx(p[1] + 0.04)
    assert step_was_moved(np.zeros(2), np.array([0.03, 0.04]), 0.04) and not step_was_moved(
        np.zeros(2), np.array([0.03, 0.0]), 0.04)


def test_landing_lead_limit_by_hand():
    """A sole 0.22 x 0.11 m about the origin heading +x, the CoP 0.015 m inside its heel
    (x = -0.095), the ICP at the origin, omega0 3 1/s, the landing 0.5 s away: the ICP gets
    at most to -0.095 + 0.095 e^1.5 = 0.33076 m. With a 0.05 m lead a step at x = 0.5 is
    shortened to 0.38076, keeping its y; a step at 0.3 is left. Turned 90 degrees, the same
    along +y. With the ICP 0.105 m behind the heel line (it runs backward) the step goes back
    to beside the stance foot, not behind it."""
    corners = [(0.11, 0.055), (-0.11, 0.055), (-0.11, -0.055), (0.11, -0.055)]
    origin = np.zeros(2)
    reach = -0.095 + 0.095 * math.exp(1.5)
    limited = landing_lead_limit(np.array([0.5, 0.2]), origin, corners, origin, 0.0, 3.0, 0.5, 0.015, 0.05)
    assert limited == pytest.approx([reach + 0.05, 0.2], abs=1e-12)
    assert reach + 0.05 == pytest.approx(0.38076, abs=1e-5)
    assert landing_lead_limit(np.array([0.3, 0.2]), origin, corners, origin, 0.0, 3.0, 0.5, 0.015, 0.05
                              ).tolist() == [0.3, 0.2]
    turned = [(-y, x) for x, y in corners]
    limited = landing_lead_limit(np.array([-0.2, 0.5]), origin, turned, origin, math.pi / 2, 3.0, 0.5, 0.015,
                                 0.05)
    assert limited == pytest.approx([-0.2, reach + 0.05], abs=1e-12)
    behind = landing_lead_limit(np.array([0.3, 0.2]), np.array([-0.2, 0.0]), corners, origin, 0.0, 3.0, 0.5,
                                0.015, 0.05)
    assert behind == pytest.approx([0.0, 0.2], abs=1e-12)


def test_an_unmoved_step_is_kept_within_the_landing_lead_of_the_icp(feet):
    """max_landing_lead through the port: the ICP at the stance foot's centre and the landing
    0.3 s away, the planned 0.3 m step is further ahead than the ICP can get by then plus the
    lead, so `step_target` is shortened to that (along the stance foot's heading, +x here; the
    width kept) and the step is not counted as moved; with the ICP well ahead it is left."""
    params = WalkingStepParams(step_time_gain=1.0, step_width=0.2, region_margin=0.02, max_landing_lead=0.05)
    calc = WalkingFootstepCalculator(0.001, params, 0.15, omega0=3.0, cop_inset=0.015)
    ctx = stepping_on_the_left(calc, feet)
    left = feet.reference[Side.LEFT, :2]
    calc.GetInputPort("icp").FixValue(ctx, left)
    calc.GetInputPort("time_to_step").FixValue(ctx, [0.3])
    sim = Simulator(calc, ctx)
    out = lambda name: calc.GetOutputPort(name).Eval(sim.get_context())  # noqa: E731
    sim.AdvanceTo(0.01)
    heel = min(float(x) for x, _ in feet.corners[Side.LEFT]) + 0.015
    reach = heel + (float(left[0]) - heel) * math.exp(0.9)
    planned = out("planned_step")
    assert planned[:2] == pytest.approx(left + [0.3, -0.2])
    target = out("step_target")
    assert target[0] + 0.04 == pytest.approx(reach + 0.05, abs=1e-9) and target[0] + 0.04 < planned[0] - 0.1
    assert target[1] == pytest.approx(planned[1]) and out("step_moved")[0] == 0.0
    calc.GetInputPort("icp").FixValue(sim.get_context(), left + [0.15, 0.0])
    sim.AdvanceTo(0.02)
    assert out("step_target")[:2] == pytest.approx([planned[0] - 0.04, planned[1]])


def test_a_moved_step_swings_faster_aims_at_the_icp_and_is_committed_near_its_target(feet):
    """A capture region that excludes the planned step moves it by more than moved_threshold:
    `step_moved` and the recovery `swing_speed_scale` come on and stay on for the swing; the
    step goes to the region's point nearest to the ICP's prediction rather than the one
    nearest to the planned step; once the swing foot is within commit_distance the step no
    longer moves. (The ICP is put behind the stance foot, where max_landing_lead would pull the
    unmoved step back beside it: off here, the projection alone.)"""
    params = WalkingStepParams(step_time_gain=1.0, step_width=0.2, region_margin=0.0, recovery_overshoot=0.0,
                               max_landing_lead=0.0)
    calc = WalkingFootstepCalculator(0.001, params, 0.15, omega0=3.0)
    ctx = stepping_on_the_left(calc, feet)
    left = feet.reference[Side.LEFT, :2]
    calc.GetInputPort("icp").FixValue(ctx, left)          # over the stance foot: stays there
    calc.GetInputPort("time_to_step").FixValue(ctx, [0.3])
    sim = Simulator(calc, ctx)
    out = lambda name: calc.GetOutputPort(name).Eval(sim.get_context())  # noqa: E731
    sim.AdvanceTo(0.01)
    assert out("step_moved")[0] == 0.0 and out("swing_speed_scale")[0] == 1.0
    planned = out("planned_step")[:2]
    # A region 0.5 m to the side of the plan, the ICP moving toward its middle.
    region = box(planned[0] - 0.6, planned[1] - 0.9, planned[0] + 0.2, planned[1] - 0.5)
    calc.GetInputPort("capture_region").FixValue(sim.get_context(), AbstractValue.Make(region))
    calc.GetInputPort("icp").FixValue(sim.get_context(), left + [-0.3, -0.7])
    # Moved for less than disturbance_time: the paper's projection (the region's point nearest
    # to the plan), not yet a recovery step.
    sim.AdvanceTo(0.01 + 0.5 * params.disturbance_time)
    assert out("step_moved")[0] == 0.0 and out("swing_speed_scale")[0] == 1.0
    nearest = np.array(region.exterior.interpolate(region.exterior.project(Point(planned))).coords[0])
    assert out("step_target")[:2] + [0.04, 0.0] == pytest.approx(nearest, abs=1e-6)
    sim.AdvanceTo(0.02 + params.disturbance_time)
    assert out("step_moved")[0] == 1.0 and out("swing_speed_scale")[0] == params.recovery_speed_scale
    goal = predicted_icp(left + [-0.3, -0.7], feet.polygons[Side.LEFT], 3.0, 0.3)
    want = np.array(region.exterior.interpolate(region.exterior.project(Point(goal))).coords[0]) \
        if not region.covers(Point(goal)) else goal
    ref = out("step_target")[:2] + [0.04, 0.0]
    assert ref == pytest.approx(want, abs=1e-6)
    # The planned step back inside the region: still a recovery step for this swing.
    calc.GetInputPort("capture_region").FixValue(sim.get_context(), AbstractValue.Make(box(-1, -1, 1, 1)))
    sim.AdvanceTo(0.03 + params.disturbance_time)
    assert out("swing_speed_scale")[0] == params.recovery_speed_scale
    # The swing foot within commit_distance of the step: it stays put whatever the region does.
    moved_feet = copy.deepcopy(feet)
    moved_feet.reference[Side.RIGHT, :2] = out("step_target")[:2] + [0.04 - 0.05, 0.0]
    held = out("step_target").copy()
    calc.GetInputPort("feet").FixValue(sim.get_context(), AbstractValue.Make(moved_feet))
    calc.GetInputPort("capture_region").FixValue(sim.get_context(), AbstractValue.Make(region.buffer(-0.1)))
    sim.AdvanceTo(0.04 + params.disturbance_time)
    assert out("step_target") == pytest.approx(held)


def test_a_step_stays_on_its_own_side_of_the_stance_foot_whatever_the_region(feet):
    """The capture region reaches r_max back toward the stance foot, past A's min_step_width
    (walk_push.yaml with the estimator put the right foot 4 cm beside the left, on its sole):
    a recovery step aimed at an ICP just beside the stance foot goes to the region's part at
    least min_step_width to the swing side, and a region with no such part is an empty one
    (the step goes toward the ICP, at that width)."""
    params = WalkingStepParams(step_time_gain=1.0, step_width=0.2, region_margin=0.0, recovery_overshoot=0.0,
                               disturbance_time=0.0)
    calc = WalkingFootstepCalculator(0.001, params, 0.15, omega0=3.0)
    ctx = stepping_on_the_left(calc, feet)
    left = feet.reference[Side.LEFT, :2]
    calc.GetInputPort("time_to_step").FixValue(ctx, [0.0])
    sim = Simulator(calc, ctx)
    out = lambda name: calc.GetOutputPort(name).Eval(sim.get_context())  # noqa: E731
    sim.AdvanceTo(0.01)
    # A region behind the stance foot and up to its reference point's line; the ICP behind
    # the heel, 3 cm to the swing side: the planned step (0.3 m ahead) is out, the step moved.
    icp = left + [-0.3, -0.03]
    calc.GetInputPort("icp").FixValue(sim.get_context(), icp)
    calc.GetInputPort("capture_region").FixValue(sim.get_context(), AbstractValue.Make(
        box(left[0] - 0.6, left[1] - 0.4, left[0] + 0.1, left[1])))
    sim.AdvanceTo(0.02)
    ref = out("step_target")[:2] + [0.04, 0.0]
    assert out("step_moved")[0] == 1.0
    assert ref[1] - left[1] == pytest.approx(-0.15, abs=1e-9)     # not -0.03, on the stance sole
    assert ref[0] == pytest.approx(predicted_icp(icp, feet.polygons[Side.LEFT], 3.0, 0.0)[0], abs=1e-9)
    # A region wholly within min_step_width of the stance foot: nothing on the swing side,
    # so the step goes toward the ICP (toward_icp), min_step_width to the side.
    calc.GetInputPort("capture_region").FixValue(sim.get_context(), AbstractValue.Make(
        box(left[0] - 0.6, left[1] - 0.1, left[0] + 0.1, left[1])))
    sim.AdvanceTo(0.03)
    ref = out("step_target")[:2] + [0.04, 0.0]
    want = toward_icp(predicted_icp(icp, feet.polygons[Side.LEFT], 3.0, 0.0), left, 0.0, Side.RIGHT, 0.15,
                      params.max_recovery_step)
    assert ref == pytest.approx(want, abs=1e-9)
    assert ref[1] - left[1] == pytest.approx(-0.15, abs=1e-9)


def test_loading_steps_on_when_a_push_carries_the_icp_out_toward_the_rear_foot(feet):
    """Left foot in front, loading: an ICP beside it toward the right (rear) foot, outside
    both feet for pushed_time, lifts the right foot; the same ICP inside the feet waits for it (until
    max_loading_time). Out on the left foot's own side, lifting the right foot would not help:
    it waits."""
    S = ControllerState
    left, right = feet.reference[Side.LEFT, :2], feet.reference[Side.RIGHT, :2]
    behind_out = np.array([left[0] - 0.25, 0.5 * (left[1] + right[1])])     # behind both heels
    p = WalkingTaskParams()
    state, m = _t(S.LEFT_LOADING_RIGHT_PRE_SWING, feet, WalkingMemory(), behind_out, t=2.0, time_in_state=0.1)
    assert math.isnan(m.pre_swing_since) and m.outside_since == 2.0
    # Out for less than pushed_time, then back in (the estimate's touchdown transient): waits,
    # and the clock starts again.
    state, m = _t(state, feet, m, behind_out, t=2.0 + 0.5 * p.pushed_time, time_in_state=0.11)
    assert math.isnan(m.pre_swing_since)
    _, back = _t(state, feet, m, 0.5 * (left + right), t=2.0 + 0.6 * p.pushed_time, time_in_state=0.12)
    assert math.isnan(back.pre_swing_since) and math.isnan(back.outside_since)
    # Out for pushed_time without a break: the right foot lifts.
    state, m = _t(state, feet, m, behind_out, t=2.0 + p.pushed_time, time_in_state=0.13)
    assert m.pre_swing_since == 2.0 + p.pushed_time
    between = 0.5 * (left + right)
    state, m = _t(S.LEFT_LOADING_RIGHT_PRE_SWING, feet, WalkingMemory(), between, t=2.0, time_in_state=0.1)
    assert math.isnan(m.pre_swing_since)
    state, m = _t(S.LEFT_LOADING_RIGHT_PRE_SWING, feet, WalkingMemory(), between, t=2.0, time_in_state=0.5)
    assert m.pre_swing_since == 2.0
    outside = left + [-0.25, 0.2]
    state, m = _t(S.LEFT_LOADING_RIGHT_PRE_SWING, feet, WalkingMemory(), outside, t=2.0, time_in_state=0.1)
    assert math.isnan(m.pre_swing_since)


def _left_foot_ahead(feet, ahead):
    """`feet` with the left foot moved `ahead` [m] forward (the left foot in front)."""
    from shapely import affinity

    from m2v2.control.support_geometry import FeetState
    ref = feet.reference.copy()
    ref[Side.LEFT, 0] += ahead
    corners = feet.corners.copy()
    corners[Side.LEFT, :, 0] += ahead
    polygons = [affinity.translate(feet.polygons[Side.LEFT], ahead, 0.0), feet.polygons[Side.RIGHT]]
    return FeetState(polygons, ref, feet.reference_velocity.copy(), feet.rotation.copy(), corners)


def test_loading_waits_while_the_icp_is_between_the_feet_on_the_rear_foots_side(feet):
    """Left foot 0.5 m in front, loading, the ICP outside both feet toward the right (rear)
    foot, behind the left heel and ahead of the right toes: with pushed_time 0 the rule lifts
    the right foot at once; with pushed_wait_between it waits there, and once the ICP is past
    the heel line it lifts only after pushed_wait_between without a break (a 5 ms excursion
    does not); max_loading_time still ends the wait."""
    S = ControllerState
    ahead = _left_foot_ahead(feet, 0.5)
    left, right = ahead.reference[Side.LEFT, :2], ahead.reference[Side.RIGHT, :2]
    between = np.array([left[0] - 0.17, right[1] + 0.01])
    assert not shapely.MultiPoint([*ahead.polygons[0].exterior.coords, *ahead.polygons[1].exterior.coords]
                                  ).convex_hull.covers(Point(*between))
    loading = S.LEFT_LOADING_RIGHT_PRE_SWING
    _, m = _t(loading, ahead, WalkingMemory(), between, t=2.0, time_in_state=0.01,
              params=WalkingTaskParams(pushed_time=0.0))
    assert m.pre_swing_since == 2.0
    P = WalkingTaskParams(pushed_time=0.0, pushed_wait_between=0.03)
    _, m = _t(loading, ahead, WalkingMemory(), between, t=2.0, time_in_state=0.01, params=P)
    assert math.isnan(m.pre_swing_since) and m.waited and math.isnan(m.outside_since)
    past_heel = between + [0.08, 0.0]
    _, m = _t(loading, ahead, m, past_heel, t=2.01, time_in_state=0.02, params=P)
    assert math.isnan(m.pre_swing_since) and m.outside_since == 2.01
    _, m = _t(loading, ahead, m, between, t=2.015, time_in_state=0.025, params=P)
    assert math.isnan(m.pre_swing_since) and math.isnan(m.outside_since)
    _, m = _t(loading, ahead, m, past_heel, t=2.02, time_in_state=0.03, params=P)
    _, m = _t(loading, ahead, m, past_heel, t=2.04, time_in_state=0.05, params=P)
    assert math.isnan(m.pre_swing_since)
    _, m = _t(loading, ahead, m, past_heel, t=2.05, time_in_state=0.06, params=P)
    assert m.pre_swing_since == 2.05 and not m.waited
    _, m = _t(loading, ahead, WalkingMemory(), between, t=2.0, time_in_state=P.max_loading_time, params=P)
    assert m.pre_swing_since == 2.0


def test_after_a_recovery_step_loading_needs_the_icp_over_the_front_foot_only(feet):
    """A touchdown of a moved step is remembered; in that loading the ICP over the front
    foot's sole behind its middle (past its rear quarter) lifts the other foot, where after an
    ordinary step it waits. The swing that follows still knows it follows a recovery step (its
    step may be planned from the swing foot too) until the touchdown of an unmoved step."""
    S = ControllerState
    swing = S.RIGHT_MID_STANCE_LEFT_MID_SWING
    state, m = _t(swing, feet, WalkingMemory(swing_since=1.0), feet.reference[Side.LEFT, :2], t=1.5,
                  time_in_state=0.5, height=0.0)
    assert state == S.LEFT_LOADING_RIGHT_PRE_SWING and not m.recovery
    state, m = walking_transition(swing, 0.5, 1.5, feet.reference[Side.LEFT, :2], feet, WalkingMemory(swing_since=1.0),
                                  WalkingTaskParams(), 0.35, 0.0, False, step_moved=True)
    assert state == S.LEFT_LOADING_RIGHT_PRE_SWING and m.recovery
    behind_middle = feet.reference[Side.LEFT, :2] - [0.03, 0.0]
    _, ordinary = _t(state, feet, WalkingMemory(), behind_middle, t=2.0, time_in_state=0.05)
    assert math.isnan(ordinary.pre_swing_since)
    at_heel = feet.reference[Side.LEFT, :2] - [0.09, 0.0]        # the sole begins 0.11 m behind
    _, waiting = _t(state, feet, m, at_heel, t=2.0, time_in_state=0.05)
    assert math.isnan(waiting.pre_swing_since)
    _, after = _t(state, feet, m, behind_middle, t=2.0, time_in_state=0.05)
    assert after.pre_swing_since == 2.0
    state, after = _t(state, feet, after, behind_middle, t=2.06, time_in_state=0.1)
    assert state == S.LEFT_MID_STANCE_RIGHT_MID_SWING and after.recovery and not after.holding
    state, after = _t(state, feet, after, behind_middle, t=2.8, time_in_state=0.75, height=0.0)
    assert state == S.RIGHT_LOADING_LEFT_PRE_SWING and not after.recovery


def test_after_a_recovery_step_the_rear_foot_may_lift_at_once_and_be_held_until_the_icp_moves_on(feet):
    """With recovery_lift_fraction 0.5 and recovery_hold, the ICP anywhere over the front
    sole lifts the other foot after a recovery step, and the swing holds that foot up while
    the ICP is behind the sole's rear quarter, then steps; a hold ends at the latest
    max_loading_time into the swing."""
    S = ControllerState
    P = WalkingTaskParams(recovery_lift_fraction=0.5, recovery_hold=True)
    loading = S.LEFT_LOADING_RIGHT_PRE_SWING
    m = WalkingMemory(recovery=True)
    at_heel = feet.reference[Side.LEFT, :2] - [0.09, 0.0]
    _, after = _t(loading, feet, m, at_heel, t=2.0, time_in_state=0.05, params=P)
    assert after.pre_swing_since == 2.0
    _, off_the_sole = _t(loading, feet, m, at_heel - [0.03, 0.0], t=2.0, time_in_state=0.05, params=P)
    assert math.isnan(off_the_sole.pre_swing_since)
    state, after = _t(loading, feet, after, at_heel, t=2.06, time_in_state=0.1, params=P)
    assert state == S.LEFT_MID_STANCE_RIGHT_MID_SWING and after.recovery and after.holding
    assert swing_mode(state, after) == SwingMode.HOLD
    # Held: no touchdown while the foot is near the ground; released once the ICP is past the
    # rear quarter (5.5 cm behind the middle).
    state, after = _t(state, feet, after, at_heel, t=2.3, time_in_state=0.25, height=0.0, params=P)
    assert state == S.LEFT_MID_STANCE_RIGHT_MID_SWING and after.holding
    behind_middle = feet.reference[Side.LEFT, :2] - [0.03, 0.0]
    state, after = _t(state, feet, after, behind_middle, t=2.35, time_in_state=0.3, params=P)
    assert not after.holding and swing_mode(state, after) == SwingMode.STEP and after.recovery
    # The ICP past the rear quarter when the swing begins: no hold at all.
    _, m2 = _t(loading, feet, WalkingMemory(pre_swing_since=2.0, recovery=True), behind_middle, t=2.06,
               time_in_state=0.1, params=P)
    assert not m2.holding
    held = WalkingMemory(swing_since=2.0, recovery=True, holding=True)
    _, m3 = _t(S.LEFT_MID_STANCE_RIGHT_MID_SWING, feet, held, at_heel, t=2.0 + P.max_loading_time,
               time_in_state=0.5, params=P)
    assert not m3.holding


def test_after_a_recovery_step_the_desired_icp_leads_only_as_the_swing_foot_nears_its_step(feet):
    """With recovery_lead_distance, the swing after a recovery step keeps the desired ICP at
    the stance foot's reference point while the swing foot is farther than that from its
    step, and leads it toward the guide point as the foot comes closer; an ordinary swing
    (or the default 0) leads all the way from the start."""
    S = ControllerState
    state = S.LEFT_MID_STANCE_RIGHT_MID_SWING
    ref = feet.reference[Side.LEFT, :2]
    guide = ref + np.array([0.4, -0.1])
    swing_ref = feet.reference[Side.RIGHT, :2]
    near, far = (np.array([*(swing_ref + d - np.array([0.04, 0.0])), 0.0]) for d in ([0.25, 0.0], [0.6, 0.0]))
    P = WalkingTaskParams(recovery_lead_distance=0.5)
    after = WalkingMemory(swing_since=1.0, recovery=True)
    ordinary = WalkingMemory(swing_since=1.0)
    assert desired_icp_for_walking(state, feet, ordinary, guide, P, far) == pytest.approx(guide)
    assert desired_icp_for_walking(state, feet, after, guide, WalkingTaskParams(), far) == pytest.approx(guide)
    assert desired_icp_for_walking(state, feet, after, guide, P, far) == pytest.approx(ref)
    lead = desired_icp_for_walking(state, feet, after, guide, P, near)
    assert lead == pytest.approx(ref + 0.5 * (guide - ref), abs=2e-3)


def test_an_empty_region_sends_the_step_toward_the_icp_only_once_it_stays_empty(feet):
    """The capture region empty for less than disturbance_time (the estimate's noise at the
    end of a swing): the step is held where it was, not a recovery step. Empty for longer (a
    push): the step goes toward the ICP and is a recovery step."""
    params = WalkingStepParams(step_time_gain=1.0, step_width=0.2, recovery_overshoot=0.0)
    calc = WalkingFootstepCalculator(0.001, params, 0.15, omega0=3.0)
    ctx = stepping_on_the_left(calc, feet)
    left = feet.reference[Side.LEFT, :2]
    icp = left + [0.1, -0.3]
    calc.GetInputPort("icp").FixValue(ctx, icp)
    calc.GetInputPort("time_to_step").FixValue(ctx, [0.0])
    sim = Simulator(calc, ctx)
    out = lambda name: calc.GetOutputPort(name).Eval(sim.get_context())  # noqa: E731
    sim.AdvanceTo(0.01)
    held = out("step_target").copy()
    calc.GetInputPort("capture_region").FixValue(sim.get_context(), AbstractValue.Make(shapely.Polygon()))
    sim.AdvanceTo(0.01 + 0.5 * params.disturbance_time)
    assert out("step_target") == pytest.approx(held) and out("step_moved")[0] == 0.0
    # Back for a tick: the clock starts again.
    calc.GetInputPort("capture_region").FixValue(sim.get_context(), AbstractValue.Make(box(-1, -1, 1, 1)))
    sim.AdvanceTo(0.012 + 0.5 * params.disturbance_time)
    calc.GetInputPort("capture_region").FixValue(sim.get_context(), AbstractValue.Make(shapely.Polygon()))
    sim.AdvanceTo(0.012 + 1.4 * params.disturbance_time)
    assert out("step_target") == pytest.approx(held) and out("step_moved")[0] == 0.0
    sim.AdvanceTo(0.014 + 1.5 * params.disturbance_time)
    assert out("step_moved")[0] == 1.0
    want = toward_icp(icp, left, 0.0, Side.RIGHT, 0.15, params.max_recovery_step)
    assert out("step_target")[:2] + [0.04, 0.0] == pytest.approx(want, abs=1e-6)


def test_intercept_time_is_the_soonest_landing_on_where_the_icp_will_be():
    """A fixed goal 0.5 m from a foot at rest, at 12 m/s^2: the bang-bang time 2 sqrt(0.5 / 12)
    = 0.408 s, the next step of the 10 ms grid. A goal running away as 0.2 e^(2 T): met at the
    first grid time the foot can reach it; one that runs away faster than the foot: None."""
    from m2v2.control.walking.footstep_calculator import INTERCEPT_STEP, intercept_time, landing_time
    rest = np.zeros(2)
    fixed = intercept_time(lambda T: np.array([0.5, 0.0]), rest, rest, 12.0)
    assert fixed == pytest.approx(0.41)
    goal = lambda T: np.array([0.2 * math.exp(2.0 * T), 0.0])   # noqa: E731
    T = intercept_time(goal, rest, rest, 12.0)
    assert T == pytest.approx(0.37, abs=0.03)
    assert landing_time(rest, rest, goal(T), 12.0) <= T
    assert landing_time(rest, rest, goal(T - INTERCEPT_STEP), 12.0) > T - INTERCEPT_STEP
    assert intercept_time(lambda T: np.array([0.2 * math.exp(8.0 * T), 0.0]), rest, rest, 12.0) is None


def test_with_recovery_intercept_a_step_toward_the_icp_is_timed_by_the_swing_not_the_region(feet):
    """The region empty, the ICP ahead of the stance (left) foot and to the right: the step
    goes toward the ICP predicted for the capture region's time to step (0.6 s here), unless
    recovery_intercept: then for the soonest landing of the right foot, from rest, at the
    recovery acceleration, on where that step goes (0.26 s: 0.34 s sooner, 0.15 m shorter)."""
    from m2v2.control.walking.footstep_calculator import intercept_time
    icp_offset, T_region, a = np.array([0.15, -0.12]), 0.6, 12.0
    left, right = feet.reference[Side.LEFT, :2], feet.reference[Side.RIGHT, :2]
    targets = {}
    for intercept in (False, True):
        params = WalkingStepParams(step_time_gain=1.0, step_width=0.2, recovery_overshoot=0.0,
                                   disturbance_time=0.0, max_recovery_step=1.0, recovery_intercept=intercept)
        calc = WalkingFootstepCalculator(0.001, params, 0.15, omega0=3.0, swing_acceleration=a)
        ctx = stepping_on_the_left(calc, feet)
        calc.GetInputPort("icp").FixValue(ctx, left + icp_offset)
        calc.GetInputPort("time_to_step").FixValue(ctx, [T_region])
        calc.GetInputPort("capture_region").FixValue(ctx, AbstractValue.Make(shapely.Polygon()))
        sim = Simulator(calc, ctx)
        sim.AdvanceTo(0.01)
        targets[intercept] = calc.GetOutputPort("step_target").Eval(sim.get_context())[:2] + [0.04, 0.0]
    reach = lambda g: toward_icp(g, left, 0.0, Side.RIGHT, 0.15, 1.0)   # noqa: E731
    goal = lambda T: predicted_icp(left + icp_offset, feet.polygons[Side.LEFT], 3.0, T)   # noqa: E731
    assert targets[False] == pytest.approx(reach(goal(T_region)), abs=1e-6)
    T = intercept_time(lambda T: reach(goal(T)), right, np.zeros(2), a)
    assert T == pytest.approx(0.26, abs=0.03)
    assert targets[True] == pytest.approx(reach(goal(T)), abs=1e-6)
    assert targets[False][0] - targets[True][0] > 0.1


def test_desired_icp_ramps_from_the_toes_to_the_guide_point_at_swing_start(feet):
    state = ControllerState.LEFT_MID_STANCE_RIGHT_MID_SWING
    memory = WalkingMemory(swing_since=1.0)
    guide = feet.reference[Side.LEFT, :2] + np.array([0.4, -0.2])
    p = WalkingTaskParams(swing_icp_ramp=0.2)
    toe = toe_point(feet, Side.LEFT, p.icp_toe_offset, p.icp_inside_offset)
    at = lambda t, params=p: desired_icp_for_walking(state, feet, memory, guide, params, t=t)  # noqa: E731
    assert at(1.0) == pytest.approx(toe)
    assert at(1.1) == pytest.approx(0.5 * (toe + guide))
    assert at(1.2) == pytest.approx(guide) and at(3.0) == pytest.approx(guide)
    # Without the ramp (the default, the paper's) the desired ICP jumps to the guide point at
    # lift-off.
    assert at(1.0, WalkingTaskParams()) == pytest.approx(guide)


def test_state_machine_state_ports_follow_the_state_through_a_step(feet):
    # The state-only outputs are discrete state the update writes when they change; at every
    # tick through a whole step (stop, transfer, loading, pre-swing, mid and terminal swing,
    # a moved step's touchdown, the loading after it) they must equal what the state and
    # memory say, as the outputs computed when read did.
    machine = WalkingStateMachine(0.001, WalkingTaskParams(min_stop_time=0.05))
    ctx = machine.CreateDefaultContext()
    left_ref = feet.reference[Side.LEFT, :2]
    fix = lambda name, value: machine.GetInputPort(name).FixValue(ctx, value)  # noqa: E731
    fix("feet", AbstractValue.Make(feet))
    fix("icp", feet.reference[:, :2].mean(axis=0))
    fix("trajectory_done", [0.0])
    fix("walking_command", [0.3, 0.0])
    fix("guide_point", [math.nan, math.nan])
    fix("step_target", [math.nan, math.nan, math.nan])
    fix("step_moved", [0.0])
    sim = Simulator(machine, ctx)
    seen = set()

    def check():
        c = sim.get_context()
        x = c.get_discrete_state(0).value()
        state = ControllerState(int(round(x[0])))
        memory = WalkingMemory(x[2], x[3], bool(x[4]), int(x[5]), bool(x[6]), bool(x[7]), x[8], bool(x[9]))
        side = state.support_side
        expected = {"controller_state": [float(state)], "legs_in_stance": legs_in_stance(state, memory),
                    "support_side": [-1.0 if side is None else float(side)],
                    "swing_mode": [float(swing_mode(state, memory))],
                    "stepping": [float(state.single_support)], "steps_taken": [float(memory.steps_taken)],
                    "toe_off": [float(state in (ControllerState.LEFT_TERMINAL_STANCE_RIGHT_TERMINAL_SWING,
                                                ControllerState.RIGHT_TERMINAL_STANCE_LEFT_TERMINAL_SWING))],
                    "after_recovery": [float(memory.recovery)]}
        for name, value in expected.items():
            assert list(machine.GetOutputPort(name).Eval(c)) == list(value), (name, state, c.get_time())
        seen.add((state, swing_mode(state, memory), memory.steps_taken, memory.recovery))

    def run(until):
        while sim.get_context().get_time() < until - 1e-9:
            sim.AdvanceTo(sim.get_context().get_time() + 0.001)
            check()

    check()
    run(0.1)                                    # stop -> transfer -> left loading
    fix("icp", left_ref + [0.03, 0.0])          # the ICP in the front half: pre-swing, then mid swing
    run(0.3)
    fix("trajectory_done", [1.0])               # terminal swing, then touchdown (the feet are
    fix("step_moved", [1.0])                    # down) of a step the capture region moved
    run(0.75)
    states = {s for s, *_ in seen}
    assert {ControllerState.STOP_IN_DOUBLE_SUPPORT, ControllerState.TRANSFER_TO_LEFT,
            ControllerState.LEFT_LOADING_RIGHT_PRE_SWING, ControllerState.LEFT_MID_STANCE_RIGHT_MID_SWING,
            ControllerState.LEFT_TERMINAL_STANCE_RIGHT_TERMINAL_SWING,
            ControllerState.RIGHT_LOADING_LEFT_PRE_SWING} <= states
    assert (ControllerState.LEFT_LOADING_RIGHT_PRE_SWING, SwingMode.PRE_SWING, 0, False) in seen
    assert any(steps == 1 and recovery for _, _, steps, recovery in seen)
