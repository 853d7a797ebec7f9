"""Closed loop, a push while walking (Sec. 5.2): 15 N s to the left at the hips early in a
left swing (the paper's push), on the ground-truth state so that the controller's mechanism is
pinned down apart from the estimator's (with the estimator in the loop the paper's run
recovers on 8 of 20 noise seeds: BUILD_NOTES.md, "Push recovery while walking")."""

import numpy as np

from m2v2.control.gait import ControllerState
from m2v2.experiments.runner import run_scenario
from m2v2.experiments.scenario import load_scenario

from conftest import DIAGRAMS

# The true-state gait's second left swing runs 3.86-4.58 s undisturbed: the push starts 27 %
# into it.
PUSH = "pushes: [{start: 4.05, duration: 0.05, impulse: 15.0, direction: [0.0, 1.0, 0.0]}]"


def test_a_sideways_push_in_swing_is_taken_by_one_moved_faster_step():
    data = ["duration: 6.0", "estimator: {use_ground_truth_state: true}", PUSH]
    result = run_scenario(load_scenario(DIAGRAMS / "walk_push.yaml", data=data))
    assert result.stood, result.summary()
    logs = result.logs
    t, state = logs.t("controller_state"), logs["controller_state"][:, 0]
    # The swing under way when pushed lands by 4.4 s (undisturbed: 4.58 s): the step was moved
    # and swung faster, and it lands to the left of where it was planned.
    touchdown = t[(t > 4.05) & (state == ControllerState.LEFT_LOADING_RIGHT_PRE_SWING)][0]
    assert touchdown < 4.4
    k = np.searchsorted(logs.t("foot_reference_points"), touchdown)
    left_foot = logs["foot_reference_points"][k, :2]
    k_plan = np.searchsorted(logs.t("planned_step"), 4.04)
    assert left_foot[1] > logs["planned_step"][k_plan, 1] + 0.03
    # ... and it walks on: more steps after the push.
    assert result.steps_taken >= 5


def test_the_papers_first_push_is_taken_with_the_estimator_in_the_loop():
    """The paper's run with the estimator, to 3.25 s after its first push: still walking. With
    the single-support yaw limit on tau_z alone the stance foot spun 0.7 rad about its toe
    corner in the pushed swing and the robot fell at 6.40 s (BUILD_NOTES.md, "The yaw moment
    about the CoP on a rigid sole")."""
    result = run_scenario(load_scenario(DIAGRAMS / "walk_push.yaml", data=["duration: 7.0"]))
    assert result.stood, result.summary()
    logs = result.logs
    t, state = logs.t("controller_state"), logs["controller_state"][:, 0]
    loadings = (ControllerState.LEFT_LOADING_RIGHT_PRE_SWING, ControllerState.RIGHT_LOADING_LEFT_PRE_SWING)
    landed = np.isin(state[1:], loadings) & ~np.isin(state[:-1], loadings)
    assert landed[t[1:] > 3.75].sum() >= 3        # three steps since the push, walking on
