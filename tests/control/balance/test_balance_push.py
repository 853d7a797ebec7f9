"""Closed loop, Sec. 5.1: balancing on one leg, pushed at the hips, one recovery step into the
capture region, then standing in double support. SEA model and sensor noise on."""

import numpy as np
import pytest

from m2v2.control.gait import ControllerState
from m2v2.experiments.runner import run_scenario
from m2v2.experiments.scenario import load_scenario

from conftest import DIAGRAMS, push


def _pushed(direction, impulse, duration=0.1, seconds=6.5):
    start = load_scenario(DIAGRAMS / "balance_push.yaml").pushes[0].start
    scenario = load_scenario(DIAGRAMS / "balance_push.yaml",
                             data=[f"duration: {seconds}", push(start, impulse, direction, duration)])
    return run_scenario(scenario), start


@pytest.mark.parametrize("direction", [(1.0, 0.0), (0.0, -1.0)], ids=["forward", "sideways_toward_lifted_leg"])
def test_recovers_from_21_newton_seconds_with_one_step(direction):
    result, t_push = _pushed(direction, 21.0)
    assert result.stood, result.summary()
    logs = result.logs
    t = logs.t("controller_state")
    state = logs["controller_state"][:, 0]
    before = (t > t_push - 0.5) & (t < t_push)
    assert np.all(state[before] == ControllerState.LEFT_MID_STANCE_RIGHT_MID_SWING)  # on one leg
    assert logs["steps_taken"][-1, 0] == 1.0                                          # one step
    assert state[-1] == ControllerState.STOP_IN_DOUBLE_SUPPORT                        # and stopped
    # The push really needed the step (the margin collapsed), and at the end the robot is at
    # rest (true CoM velocity) with its ICP near the desired one.
    margin = logs["capturability_margin"][:, 0]
    assert margin[(t > t_push) & (t < t_push + 0.3)].min() < 0.5 * margin[before].mean()
    assert np.linalg.norm(logs["com_velocity_true"][-1, :2]) < 0.05
    err = np.linalg.norm(logs["icp"][-1] - logs["desired_icp"][-1])
    assert err < 0.05


def test_a_push_far_beyond_the_bound_is_a_fall_with_logs():
    result, t_push = _pushed((1.0, 0.0), 90.0, seconds=5.0)
    assert result.fell
    assert result.fall_time > t_push
    assert result.logs.t("icp")[-1] == pytest.approx(result.fall_time, abs=0.01)
    assert "FELL" in result.summary() and "90.0 N s" in result.summary()
