"""Closed loop, the ZMP-preview baseline on the true state (as the walking controller's
closed-loop tests): it walks a few steps from a stop, at the planned speed, onto its planned
footsteps, with the measured CoP on the preview CoP."""

import numpy as np

from m2v2.analysis.metrics import walking_metrics
from m2v2.capturability.capture_region import omega0_of
from m2v2.control.support_geometry import controller_plant
from m2v2.experiments.runner import run_scenario
from m2v2.experiments.scenario import load_scenario
from m2v2.model import Posture, nominal_com_height

from conftest import DIAGRAMS

TRUE_STATE = "estimator: {use_ground_truth_state: true}"


def test_the_baseline_walks_a_few_steps_onto_its_plan():
    result = run_scenario(load_scenario(DIAGRAMS / "walk_zmp.yaml", data=["duration: 5.0", TRUE_STATE]))
    assert result.stood, result.summary()
    plant = controller_plant()
    m = walking_metrics(result.logs, plant, omega0_of(nominal_com_height(
        plant, plant.GetModelInstanceByName("m2v2"), Posture())))
    print(f"ZMP preview, true state: {m.steps} steps, {m.average_speed:.3f} m/s, "
          f"touchdown error max {m.touchdown_error_max * 100:.1f} cm")
    assert m.steps >= 3
    assert m.average_speed > 0.2
    assert m.touchdown_error_max < 0.03          # the planned footsteps, never moved
    # the CoP the stance controller was asked for is where the force plate measured it
    t = result.logs.t("desired_cop")
    walking = t > 1.5
    err = np.linalg.norm(result.logs["measured_cop"][walking] - result.logs["desired_cop"][walking], axis=1)
    assert np.sqrt(np.mean(err ** 2)) < 0.03
