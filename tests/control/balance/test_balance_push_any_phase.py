"""Closed loop: a push in any phase of the balancing task leads to a step when the ICP leaves
the support polygon -- standing in double support, during the weight transfer, and toward
the stance side in one-leg balance. SEA model and sensor noise on, estimator in the loop."""

import numpy as np
import pytest

from m2v2.control.gait import ControllerState
from m2v2.experiments.runner import run_scenario
from m2v2.experiments.scenario import load_scenario

from conftest import DIAGRAMS, push


def _states(logs):
    return logs.t("controller_state"), logs["controller_state"][:, 0]


@pytest.mark.parametrize("direction", [(1.0, 0.0), (0.0, 1.0)], ids=["forward", "sideways"])
def test_a_20_newton_second_push_in_double_support_is_recovered_with_a_step(direction):
    scenario = load_scenario(DIAGRAMS / "stand.yaml", data=["duration: 3.0", push(1.0, 20.0, direction)])
    result = run_scenario(scenario)
    assert result.stood, result.summary()
    logs = result.logs
    t, state = _states(logs)
    assert np.all(state[t < 1.0] == ControllerState.STOP_IN_DOUBLE_SUPPORT)    # pushed standing
    assert logs["steps_taken"][-1, 0] == 1.0                                     # one step
    assert state[-1] == ControllerState.STOP_IN_DOUBLE_SUPPORT                   # and stopped
    # The step went the push's way, and the robot ended near rest.
    moved = logs["foot_reference_points"][-1] - logs["foot_reference_points"][0]
    assert max(moved[0 + (direction[1] > 0)], moved[3 + (direction[1] > 0)]) > 0.1
    assert np.linalg.norm(logs["com_velocity_true"][-1, :2]) < 0.15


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
