"""Closed loop: a push in any phase of the balancing task leads to a step when the ICP leaves
the support polygon -- standing in double support, during the weight transfer, and toward
the stance side in one-leg balance. SEA model and sensor noise on, estimator in the loop."""

import numpy as np

from m2v2.control.gait import ControllerState
from m2v2.experiments.runner import run_scenario
from m2v2.experiments.scenario import load_scenario

from conftest import DIAGRAMS, push


def _states(logs):
    return logs.t("controller_state"), logs["controller_state"][:, 0]


def _standing_push(direction):
    scenario = load_scenario(DIAGRAMS / "stand.yaml", data=["duration: 3.0", push(1.0, 20.0, direction)])
    result = run_scenario(scenario)
    assert result.stood, result.summary()
    t, state = _states(result.logs)
    assert np.all(state[t < 1.0] == ControllerState.STOP_IN_DOUBLE_SUPPORT)    # pushed standing
    assert state[-1] == ControllerState.STOP_IN_DOUBLE_SUPPORT                   # and stopped again
    return result.logs, t, state


def test_a_20_newton_second_forward_push_in_double_support_is_recovered_with_one_step():
    logs, t, state = _standing_push((1.0, 0.0))
    assert logs["steps_taken"][-1, 0] == 1.0
    assert np.any(state[(t > 1.0) & (t < 1.3)] != ControllerState.STOP_IN_DOUBLE_SUPPORT)  # stepped at once
    moved = logs["foot_reference_points"][-1] - logs["foot_reference_points"][0]
    assert max(moved[0], moved[3]) > 0.15                                        # forward
    assert np.linalg.norm(logs["com_velocity_true"][-1, :2]) < 0.15


def test_a_20_newton_second_sideways_push_in_double_support_is_recovered():
    """20 N s to the left: the estimated ICP peaks a centimetre inside the left foot's outer
    edge, so the push is taken in double support without a step; the robot is still up and
    stopped 2 s later (a step may come about 1 s after the push, when the estimated ICP
    jumps -- see BUILD_NOTES)."""
    logs, t, _ = _standing_push((0.0, 1.0))
    near = (t > 1.0) & (t < 1.5)
    outer_edge = logs["foot_reference_points"][0, 1] + 0.055
    assert logs["icp"][near, 1].max() > outer_edge - 0.02                          # it was a big push


def test_a_push_during_the_weight_transfer_steps_off_the_loaded_foot():
    """20 N s forward 0.7 s into the transfer to the left foot (most of the weight on it): the
    robot stands on the left foot and steps with the right. (Lifting the loaded left foot,
    the geometric rule's choice for an ICP a few millimetres left of that foot's centre line,
    fell: the step came too late and too short.)"""
    scenario = load_scenario(DIAGRAMS / "balance_push.yaml", data=["duration: 3.2", push(1.2, 20.0, (1.0, 0.0))])
    result = run_scenario(scenario)
    assert result.stood, result.summary()
    logs = result.logs
    t, state = _states(logs)
    assert np.all(state[(t > 1.0) & (t < 1.2)] == ControllerState.TRANSFER_TO_LEFT)   # pushed in the transfer
    stepping = state[t > 1.2]
    assert ControllerState.LEFT_MID_STANCE_RIGHT_MID_SWING in stepping
    assert ControllerState.RIGHT_MID_STANCE_LEFT_MID_SWING not in stepping            # never lifted the left
    assert logs["steps_taken"][-1, 0] == 1.0 and state[-1] == ControllerState.STOP_IN_DOUBLE_SUPPORT


def test_a_push_toward_the_stance_side_takes_two_steps_and_never_crosses_over():
    """Balancing on the left leg, pushed to the left (10 N s): the ICP leaves the stance foot
    on its outer side, where the right leg may not go. The right foot comes down beside the
    left one (the short step, never across its line), then the left leg steps out. (That
    second step comes too late to catch it -- see BUILD_NOTES, "Balancing: a push in any
    phase, and toward the stance side" -- and the robot falls as it lands.)"""
    start = load_scenario(DIAGRAMS / "balance_push.yaml").pushes[0].start
    scenario = load_scenario(DIAGRAMS / "balance_push.yaml", data=["duration: 4.7", push(start, 10.0, (0.0, 1.0))])
    logs = run_scenario(scenario).logs
    t, state = _states(logs)
    assert np.all(state[(t > start - 0.5) & (t < start)] == ControllerState.LEFT_MID_STANCE_RIGHT_MID_SWING)
    after = t > start
    # First the right leg's short step, then the left leg's step, in that order.
    right_step = np.flatnonzero(after & (state == ControllerState.LEFT_MID_STANCE_RIGHT_MID_SWING))
    left_step = np.flatnonzero(after & (state == ControllerState.RIGHT_MID_STANCE_LEFT_MID_SWING))
    assert len(left_step) > 0 and right_step[-1] < left_step[0]
    feet = logs["foot_reference_points"]
    steps = after & (t <= t[left_step[-1]])              # up to the second step's touchdown
    # The right (swing) foot never came within a sole's width of the left foot's line ...
    assert np.all(feet[steps, 1] - feet[steps, 4] > 0.11)
    # ... and the left foot stepped out to the left.
    assert feet[left_step[-1], 1] - feet[0, 1] > 0.1
