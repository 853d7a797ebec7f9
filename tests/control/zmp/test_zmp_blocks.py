"""The ZMP-preview baseline's LeafSystems through their ports (FixValue, no plant in the loop):
ZmpWalkPlanner plans once at its first tick and feeds back the CoM; ZmpGaitSequencer plays
the plan's gait phases and latches a sensed landing."""

import math

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator

from m2v2.control.gait import ControllerState, SwingMode
from m2v2.control.support_geometry import controller_plant, feet_state
from m2v2.control.walking.commands import WalkCommand, WalkSchedule
from m2v2.control.walking.footstep_calculator import WalkingStepParams
from m2v2.control.zmp.plan import ZmpGaitParams, make_plan
from m2v2.control.zmp.preview import ZmpWalkPlanner, feet_yaws
from m2v2.control.zmp.sequencer import ZmpGaitSequencer
from m2v2.model import Posture, Side, nominal_com_height, standing_state

WALK = WalkSchedule([WalkCommand(0.0, 0.0), WalkCommand(0.2, 0.0), WalkCommand(0.21, 0.35)])
PERIOD = 0.01


@pytest.fixture(scope="module")
def standing():
    plant = controller_plant()
    instance = plant.GetModelInstanceByName("m2v2")
    x0 = standing_state(plant, instance, Posture(), ground_clearance=0.0)
    ctx = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(ctx, x0)
    return feet_state(plant, ctx), plant.CalcCenterOfMassPositionInWorld(ctx), nominal_com_height(
        plant, instance, Posture())


def test_planner_ports(standing):
    feet, com, z0 = standing
    planner = ZmpWalkPlanner(PERIOD, WALK, ZmpGaitParams(), WalkingStepParams(), z0)
    sim = Simulator(planner)
    ctx = sim.get_mutable_context()
    planner.GetInputPort("feet").FixValue(ctx, AbstractValue.Make(feet))
    planner.GetInputPort("com").FixValue(ctx, com)
    planner.GetInputPort("com_velocity").FixValue(ctx, np.zeros(3))
    assert planner.GetOutputPort("plan").Eval(ctx) is None           # nothing planned before the first tick
    assert planner.GetOutputPort("preview_cop").Eval(ctx) == pytest.approx(com[:2])
    assert np.isnan(planner.GetOutputPort("desired_zmp").Eval(ctx)).all()
    sim.AdvanceTo(0.5 * PERIOD)
    plan = planner.GetOutputPort("plan").Eval(ctx)
    assert plan is not None and plan.walks
    # planned from the feet where they are
    assert plan.initial_reference == pytest.approx(feet.reference[:, :2])
    assert plan.initial_yaw == pytest.approx(feet_yaws(feet.rotation), abs=1e-12)
    assert plan.walk_start == pytest.approx(0.21, abs=0.011)
    # standing at the start: the desired ZMP is the feet's midpoint, the ICP the CoM
    assert planner.GetOutputPort("desired_zmp").Eval(ctx) == pytest.approx(feet.reference[:, :2].mean(axis=0))
    assert planner.GetOutputPort("icp").Eval(ctx) == pytest.approx(com[:2])
    # the same plan as the function's, and the CoP its feedback gives
    direct = make_plan(feet.reference[:, :2], feet_yaws(feet.rotation), com, np.zeros(3), WALK,
                       ZmpGaitParams(), WalkingStepParams(), z0)
    assert [s.touchdown for s in plan.steps] == pytest.approx([s.touchdown for s in direct.steps])
    t = plan.steps[1].lift_off + 0.2
    sim.AdvanceTo(t)
    com_v = np.array([0.3, -0.1, 0.0])
    planner.GetInputPort("com_velocity").FixValue(ctx, com_v)
    x = np.r_[com[:2], com_v[:2]]
    expected = direct.planner.comdd_to_cop(x, direct.planner.ComputeOptimalCoMdd(t, x))
    assert planner.GetOutputPort("preview_cop").Eval(ctx) == pytest.approx(expected)
    assert planner.GetOutputPort("nominal_com").Eval(ctx) == pytest.approx(direct.planner.get_nominal_com(t))
    # it plans once: new inputs later do not replan
    planner.GetInputPort("com").FixValue(ctx, com + [1.0, 0.0, 0.0])
    sim.AdvanceTo(t + 3 * PERIOD)
    kept = planner.GetOutputPort("plan").Eval(ctx)
    assert kept.planner.get_nominal_com(t) == pytest.approx(direct.planner.get_nominal_com(t))


def test_planner_waits_for_a_finite_estimate(standing):
    feet, com, z0 = standing
    planner = ZmpWalkPlanner(PERIOD, WALK, ZmpGaitParams(), WalkingStepParams(), z0)
    sim = Simulator(planner)
    ctx = sim.get_mutable_context()
    planner.GetInputPort("feet").FixValue(ctx, AbstractValue.Make(feet))
    planner.GetInputPort("com").FixValue(ctx, np.full(3, math.nan))
    planner.GetInputPort("com_velocity").FixValue(ctx, np.zeros(3))
    sim.AdvanceTo(2.5 * PERIOD)
    assert planner.GetOutputPort("plan").Eval(ctx) is None
    planner.GetInputPort("com").FixValue(ctx, com)
    sim.AdvanceTo(3.5 * PERIOD)
    assert planner.GetOutputPort("plan").Eval(ctx) is not None


def test_sequencer_ports(standing):
    feet, com, z0 = standing
    gait = ZmpGaitParams()
    plan = make_plan(feet.reference[:, :2], feet_yaws(feet.rotation), com, np.zeros(3), WALK, gait,
                     WalkingStepParams(), z0)
    seq = ZmpGaitSequencer(PERIOD, gait)
    sim = Simulator(seq)
    ctx = sim.get_mutable_context()
    seq.GetInputPort("plan").FixValue(ctx, AbstractValue.Make(plan))
    seq.GetInputPort("trajectory_done").FixValue(ctx, [0.0])
    seq.GetInputPort("feet").FixValue(ctx, AbstractValue.Make(feet))
    out = lambda name: seq.GetOutputPort(name).Eval(ctx)  # noqa: E731
    assert out("controller_state")[0] == ControllerState.STOP_IN_DOUBLE_SUPPORT
    assert out("legs_in_stance").tolist() == [1, 1] and np.isnan(out("step_target")).all()
    assert out("support_side")[0] == -1
    s0 = plan.steps[0]
    # mid swing of the first step (the right foot): its planned ankle is the target
    ctx.SetTime(s0.lift_off + 0.15)
    assert out("controller_state")[0] == ControllerState.LEFT_MID_STANCE_RIGHT_MID_SWING
    assert out("swing_mode")[0] == SwingMode.STEP and out("stepping")[0] == 1.0
    assert out("legs_in_stance").tolist() == [1, 0] and out("support_side")[0] == Side.LEFT
    assert out("step_target") == pytest.approx(s0.ankle)
    assert out("desired_pelvis_rpy") == pytest.approx(np.zeros(3), abs=1e-9)   # straight walk
    seq.GetInputPort("trajectory_done").FixValue(ctx, [1.0])
    assert out("swing_mode")[0] == SwingMode.TERMINAL
    # the swing foot is down (the standing feet are on the ground) 0.25 s into the swing:
    # the landing is latched and the foot loaded before its scheduled touchdown
    sim.Initialize()
    sim.AdvanceTo(s0.lift_off + gait.pre_swing_time + gait.touchdown_min_time + 0.02)
    assert sim.get_context().get_time() < s0.touchdown
    assert out("legs_in_stance").tolist() == [1, 1] and out("steps_taken")[0] == 1
    assert out("controller_state")[0] == ControllerState.RIGHT_LOADING_LEFT_PRE_SWING
