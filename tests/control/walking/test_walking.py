"""Closed loop, walking (Sec. 5.2): from a stop, steps, speed, touchdown accuracy, the
estimate's ICP error and a commanded stop, with the SEA model, sensor noise and the estimator
in the loop (diagrams/walk.yaml as it is), and once on the ground-truth state so that the
controller's own figures stay pinned down apart from the estimator's."""

import pytest

from m2v2.analysis.metrics import walking_metrics
from m2v2.capturability.capture_region import omega0_of
from m2v2.control.gait import ControllerState
from m2v2.control.support_geometry import controller_plant
from m2v2.experiments.runner import run_scenario
from m2v2.experiments.scenario import load_scenario
from m2v2.model import Posture, nominal_com_height

from conftest import DIAGRAMS

TRUE_STATE = "estimator: {use_ground_truth_state: true}"


@pytest.fixture(scope="module")
def plant_and_omega0():
    plant = controller_plant()
    return plant, omega0_of(nominal_com_height(plant, plant.GetModelInstanceByName("m2v2"), Posture()))


@pytest.mark.parametrize("state", ["estimated", "true"])
def test_walks_from_a_stop_and_lands_where_it_aims(plant_and_omega0, state):
    data = ["duration: 9.0"] + ([TRUE_STATE] if state == "true" else [])
    result = run_scenario(load_scenario(DIAGRAMS / "walk.yaml", data=data))
    assert result.stood, result.summary()
    m = walking_metrics(result.logs, *plant_and_omega0)
    print(f"walking, {state} state: {m.steps} steps, {m.average_speed:.3f} m/s, heading {m.heading_change:+.3f} rad, "
          f"lateral {m.lateral_drift:+.3f} m, touchdown error max {m.touchdown_error_max * 100:.1f} cm, "
          f"ICP estimate error {m.icp_error_rms * 100:.2f} cm RMS")
    assert m.steps >= 7
    assert m.average_speed > 0.25
    assert m.touchdown_error_max < 0.03
    assert abs(m.heading_change) < 0.2 and abs(m.lateral_drift) < 0.1
    assert m.icp_error_rms < 0.02      # the estimate, logged beside the truth either way



@pytest.mark.parametrize("seed", [101, 102])
def test_walks_on_other_noise_seeds(seed):
    """walk.yaml with other sensor-noise seeds, its first 5 steps: with a yaw torque that
    ignored where the CoP was, the stance foot spun about its heel corner at swing start and
    these two fell at 4.59 and 5.05 s (BUILD_NOTES.md, "Walking on flat ground")."""
    result = run_scenario(load_scenario(DIAGRAMS / "walk.yaml", data=["duration: 6.0", f"seed: {seed}"]))
    assert result.stood, result.summary()
    assert result.steps_taken >= 4

def test_a_robot_off_its_model_walks_past_the_step_it_fell_on():
    """The walking Monte Carlo's case 80 unpushed: links off by up to 10 %, its noise seed.
    With Eqs. 2 and 4 the stance foot's CoP jumped between the heel corner and the toe as the
    ICP crossed the inner edge at lift-off, the ICP ran 10 cm past the toe in the third swing,
    the moved step landed 0.53 m out and the walk fell at 4.42 s; with the CoP timed to the
    landing it walks on (BUILD_NOTES.md, "A single-support CoP timed to the landing")."""
    robot = "robot: {model_error: {mass_error: 0.1, inertia_error: 0.1, seed: 929779}, ground: {friction: 0.992}}"
    result = run_scenario(load_scenario(DIAGRAMS / "walk.yaml", data=["duration: 5.0", "seed: 934227", robot]))
    assert result.stood, result.summary()
    assert result.steps_taken >= 4
    assert result.logs["step_moved"][:, 0].max() < 0.5      # and no step had to be moved


def test_a_commanded_stop_ends_in_double_support():
    stop = ("controller: !WalkingController {commands: {keyframes: [{time: 0, speed: 0}, {time: 1.0, speed: 0}, "
            "{time: 1.01, speed: 0.35}, {time: 4.0, speed: 0.35}, {time: 4.01, speed: 0}]}}")
    result = run_scenario(load_scenario(DIAGRAMS / "walk.yaml", data=["duration: 7.0", stop]))
    assert result.stood, result.summary()
    states = result.logs["controller_state"][:, 0]
    assert result.steps_taken >= 3
    assert states[-1] == ControllerState.STOP_IN_DOUBLE_SUPPORT
    t = result.logs.t("controller_state")
    assert (states[t > 6.0] == ControllerState.STOP_IN_DOUBLE_SUPPORT).all()   # and stays stopped


def test_walks_on_the_continuous_plant_with_the_estimator(plant_and_omega0):
    """The paper's setting (continuous plant, RK3 at 0.1 ms; diagrams/walk_continuous.yaml,
    walk.yaml's controller), estimator in the loop, for its first 7 steps, unpushed: no step
    may be a recovery step. Before the joint stops and the compensated tilt filter this
    diverged at 5.26 s; before the recovery triggers waited for a disturbance to last, the
    estimate's noise made the 4th step a recovery step and the walk fell at 8.24 s
    (BUILD_NOTES.md); the full walk is in benchmarks/walking.py."""
    result = run_scenario(load_scenario(DIAGRAMS / "walk_continuous.yaml", data=["duration: 8.0"]))
    assert result.stood, result.summary()
    m = walking_metrics(result.logs, *plant_and_omega0)
    moved = result.logs["step_moved"][:, 0]
    print(f"continuous plant, estimated state: {m.steps} steps, touchdown error max "
          f"{m.touchdown_error_max * 100:.1f} cm, ICP estimate error {m.icp_error_rms * 100:.2f} cm RMS, "
          f"{int((moved > 0.5).sum())} ticks of a recovery step")
    assert m.steps >= 7
    assert not (moved > 0.5).any()
    assert m.touchdown_error_max < 0.03
    assert m.icp_error_rms < 0.02
