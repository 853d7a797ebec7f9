"""Closed loop, a push while walking (Sec. 5.2): 15 N s to the left at the hips early in a
left swing (the paper's push), on the ground-truth state so that the controller's mechanism is
pinned down apart from the estimator's (with the estimator in the loop the paper's run still
falls after the recovery step: BUILD_NOTES.md, "Push recovery while walking")."""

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
