"""The ZMP-preview plan's numerics (m2v2.control.zmp.plan), checked against properties worked
out by hand: the footsteps follow the command, the desired ZMP is inside each planned foot
while it supports, the LQR's CoM plan ends over the last support, and the timed gait phases."""

import math

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from m2v2.control.gait import ControllerState, SwingMode
from m2v2.control.walking.commands import WalkCommand, WalkSchedule
from m2v2.control.walking.footstep_calculator import WalkingStepParams
from m2v2.control.zmp.plan import ZmpGaitParams, gait_phase, landed_now, make_plan, preview_cop, walk_start_time
from m2v2.model import SOLE_HALF_WIDTH, SOLE_X, Side, contact_reference_point_in_foot

Z0 = 0.9377
# The standing feet: contact reference points under the hips (0.184 m apart), yaw 0.
REFERENCE = np.array([[0.04, 0.092], [0.04, -0.092]])
YAW = np.zeros(2)
WALK = WalkSchedule([WalkCommand(0.0, 0.0), WalkCommand(1.0, 0.0), WalkCommand(1.01, 0.35),
                     WalkCommand(5.0, 0.35), WalkCommand(5.01, 0.0)])


def sole(reference, yaw) -> Polygon:
    """The sole rectangle of a level foot whose contact reference point is `reference`."""
    ankle = np.asarray(reference) - contact_reference_point_in_foot()[0] * np.array([math.cos(yaw), math.sin(yaw)])
    c, s = math.cos(yaw), math.sin(yaw)
    corners = [(x, y) for x in SOLE_X for y in (-SOLE_HALF_WIDTH, SOLE_HALF_WIDTH)]
    pts = [(ankle[0] + c * x - s * y, ankle[1] + s * x + c * y) for x, y in corners]
    return Polygon(pts).convex_hull


@pytest.fixture(scope="module")
def plan():
    com = np.array([0.033, 0.0, Z0])
    return make_plan(REFERENCE, YAW, com, np.zeros(3), WALK, ZmpGaitParams(), WalkingStepParams(), Z0)


def test_walk_starts_when_the_command_first_exceeds_the_start_speed():
    assert walk_start_time(WALK, 0.02) == pytest.approx(1.01, abs=0.011)
    assert walk_start_time(WalkSchedule([WalkCommand(0.0, 0.0)]), 0.02) == math.inf


def test_footsteps_follow_the_command_and_alternate(plan):
    g, f = ZmpGaitParams(), WalkingStepParams()
    steps = plan.steps
    assert steps[0].side == Side.RIGHT      # the first stance leg is the left
    assert [s.side for s in steps[:4]] == [Side.RIGHT, Side.LEFT, Side.RIGHT, Side.LEFT]
    # lift-off to lift-off: one single plus one double support
    period = g.single_support_time + g.double_support_time
    assert np.diff([s.lift_off for s in steps]) == pytest.approx(period)
    assert steps[0].lift_off == pytest.approx(plan.walk_start + g.transfer_time)
    # every step while walking lands gain x speed ahead of the other foot, step_width aside
    ref, _ = plan.feet_at_step(0)
    for k, s in enumerate(steps[:-1]):
        stance = ref[s.side.other]
        assert s.reference[0] - stance[0] == pytest.approx(f.step_time_gain * 0.35)
        assert abs(s.reference[1] - stance[1]) == pytest.approx(f.step_width)
        ref, _ = plan.feet_at_step(k + 1)
    # the command stops at 5 s: the first step lifting off after it closes beside the stance foot
    last = steps[-1]
    assert last.closing and all(not s.closing for s in steps[:-1])
    assert steps[-2].lift_off <= 5.0 < last.lift_off
    assert last.reference[0] == pytest.approx(plan.feet_at_step(len(steps) - 1)[0][last.side.other][0])


def test_the_desired_zmp_is_inside_the_supporting_foot(plan):
    g = ZmpGaitParams()
    for k, s in enumerate(plan.steps):
        ref, yaw = plan.feet_at_step(k)
        stance = s.side.other
        foot = sole(ref[stance], yaw[stance])
        for t in np.linspace(s.lift_off, s.touchdown, 9):
            y = plan.zmp.value(t)[:, 0]
            assert foot.buffer(1e-9).contains(Point(y)), (k, t, y)
        # in the double support after it, inside the hull of both feet
        ref2, yaw2 = plan.feet_at_step(k + 1)
        both = sole(ref2[0], yaw2[0]).union(sole(ref2[1], yaw2[1])).convex_hull
        for t in np.linspace(s.touchdown, s.touchdown + g.double_support_time, 5):
            assert both.buffer(1e-9).contains(Point(plan.zmp.value(t)[:, 0]))


def test_the_com_plan_ends_over_the_last_support(plan):
    final_ref, _ = plan.feet_at_step(len(plan.steps))
    middle = final_ref.mean(axis=0)
    end = plan.end_time
    assert plan.planner.get_nominal_com(end) == pytest.approx(middle, abs=0.005)
    assert np.linalg.norm(plan.planner.get_nominal_comd(end)) < 0.01
    # and on the way it passes over the stance feet: at each touchdown the CoM lies between
    # the stance foot and the landing foot
    for s in plan.steps[:-1]:
        com = plan.planner.get_nominal_com(s.touchdown)
        assert min(s.reference[0], plan.feet_at_step(0)[0][0][0]) - 0.35 < com[0] < s.reference[0]


def test_the_preview_cop_is_the_planned_zmp_on_plan_and_corrects_off_plan(plan):
    t = plan.steps[2].lift_off + 0.3
    c, v = plan.planner.get_nominal_com(t), plan.planner.get_nominal_comd(t)
    on = preview_cop(plan, t, np.r_[c, Z0], np.r_[v, 0.0])
    # on the nominal state the LQR's CoP is the nominal one, within 2 cm of the desired ZMP (r = 1e-3)
    assert np.linalg.norm(on - plan.zmp.value(t)[:, 0]) < 0.02
    # the CoM 5 cm ahead of the plan: the CoP moves ahead of it too (to slow it down)
    ahead = preview_cop(plan, t, np.r_[c + [0.05, 0.0], Z0], np.r_[v, 0.0])
    assert ahead[0] > on[0] + 0.05
    # LIPM: y = c - z0/g u
    u = plan.planner.ComputeOptimalCoMdd(t, np.r_[c, v])
    assert on == pytest.approx(c - Z0 / 9.81 * u, abs=1e-9)


def test_gait_phases_run_on_the_schedule(plan):
    g = ZmpGaitParams()
    s0, s1 = plan.steps[0], plan.steps[1]
    assert gait_phase(plan, 0.5, False).state == ControllerState.STOP_IN_DOUBLE_SUPPORT
    p = gait_phase(plan, plan.walk_start + 0.1, False)
    assert p.state == ControllerState.TRANSFER_TO_LEFT and p.legs_in_stance.tolist() == [1, 1]
    p = gait_phase(plan, s0.lift_off + 0.5 * g.pre_swing_time, False)
    assert p.swing_mode == SwingMode.PRE_SWING and p.legs_in_stance.tolist() == [1, 0] and p.step == 0
    p = gait_phase(plan, s0.lift_off + 0.3, False)
    assert p.state == ControllerState.LEFT_MID_STANCE_RIGHT_MID_SWING and p.swing_mode == SwingMode.STEP
    assert gait_phase(plan, s0.lift_off + 0.3, True).swing_mode == SwingMode.TERMINAL
    p = gait_phase(plan, s0.touchdown + 0.01, False)
    assert p.state == ControllerState.RIGHT_LOADING_LEFT_PRE_SWING and p.steps_taken == 1
    assert p.legs_in_stance.tolist() == [1, 1] and p.swing_mode == SwingMode.NONE
    assert gait_phase(plan, s1.lift_off + 0.3, False).support_side == Side.RIGHT
    # a landing sensed early loads the foot at once; the schedule itself does not move
    early = gait_phase(plan, s0.touchdown - 0.1, False, sensed_landings=1)
    assert early.state == ControllerState.RIGHT_LOADING_LEFT_PRE_SWING and early.legs_in_stance.tolist() == [1, 1]
    assert gait_phase(plan, s1.lift_off + 0.01, False, sensed_landings=1).swing_mode == SwingMode.PRE_SWING
    assert gait_phase(plan, plan.stop_time + 0.1, False).state == ControllerState.STOP_IN_DOUBLE_SUPPORT
    assert gait_phase(plan, plan.stop_time + 0.1, False).steps_taken == len(plan.steps)


def test_a_landing_is_sensed_only_after_the_minimum_swing_time(plan):
    g = ZmpGaitParams()
    start = plan.steps[0].lift_off + g.pre_swing_time
    swinging = gait_phase(plan, start + 0.1, False)
    assert not landed_now(plan, swinging, start + 0.1, 0.0, g)             # too early in the swing
    late = gait_phase(plan, start + 0.3, False)
    assert landed_now(plan, late, start + 0.3, 0.005, g)
    assert not landed_now(plan, late, start + 0.3, 0.02, g)               # still in the air


def test_bad_gait_parameters_name_the_field():
    with pytest.raises(ValueError, match=r"gait\.pre_swing_time"):
        ZmpGaitParams(pre_swing_time=1.0).validate()
    with pytest.raises(ValueError, match=r"gait\.r"):
        ZmpGaitParams(r=0.0).validate()


def test_the_baseline_refuses_the_walking_stance_cop_it_cannot_use():
    """The ZMP baseline's stance controller tracks the preview CoP: single_support_arrival
    (walking's CoP timed to the landing) has no landing time to read there, and is refused by
    its YAML path rather than ignored."""
    from m2v2.control.stance_controller import StanceParams
    from m2v2.control.zmp.controller import ZmpPreviewController
    with pytest.raises(ValueError, match=r"controller\.stance\.single_support_arrival"):
        ZmpPreviewController(stance=StanceParams(single_support_arrival=True)).validate()
