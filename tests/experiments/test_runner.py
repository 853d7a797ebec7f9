"""The scenario runner: the wiring (station, estimator, chosen controller), what it logs, and
the results that are not a robot standing: an estimator failure, a divergence."""

import numpy as np
import pytest
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import PortDataType

from m2v2.experiments.runner import Outcome, _Monitor, build_scenario_diagram, safe_name
from m2v2.experiments.scenario import load_scenario

from conftest import DIAGRAMS


@pytest.fixture(scope="module")
def built():
    return build_scenario_diagram(load_scenario(DIAGRAMS / "stand.yaml", data="duration: 0.5"))


def _context(built):
    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    plant = built.station.plant
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(context), built.initial_state)
    return simulator, context


def test_every_vector_output_of_the_controller_is_logged(built):
    controller = built.controller
    names = {controller.get_output_port(i).get_name() for i in range(controller.num_output_ports())
             if controller.get_output_port(i).get_data_type() == PortDataType.kVectorValued}
    assert {"desired_torque", "icp", "capturability_margin", "step_target"} <= names
    simulator, context = _context(built)
    simulator.AdvanceTo(0.01)
    logs = built.logger.read(context)
    assert names <= set(logs.data)
    assert {"plant_state", "com_true", "push_force", "com_estimated", "estimated_state"} <= set(logs.data)


def test_the_controller_reads_only_the_estimate_and_the_sensors(built):
    # The station's ground truth goes to the logs only; the controller's inputs come from the
    # estimator (no debug switch in stand.yaml).
    dot = built.diagram.GetGraphvizString(max_depth=1)
    assert "estimator" in dot and "controller" in dot
    for i in range(built.controller.num_input_ports()):
        assert built.controller.get_input_port(i).get_name() in ("estimated_state", "com", "com_velocity")


def test_a_non_finite_estimate_stops_the_run_as_an_estimator_failure(built):
    """A NaN out of the IMU filter (as a broken gyro would give): the state estimator holds its
    last finite estimate and flags it, the controller never sees a NaN, and the run stops as
    an estimator failure at that tick, not with an exception from inside Drake."""
    simulator, context = _context(built)
    monitor = _Monitor(built)
    simulator.set_monitor(monitor.check_state)
    simulator.AdvanceTo(0.05)
    assert monitor.outcome == Outcome.STOOD
    imu = built.estimator.GetSubsystemByName("imu_estimator").GetMyMutableContextFromRoot(context)
    for i in range(imu.num_discrete_state_groups()):
        group = imu.get_mutable_discrete_state(i)
        group.SetFromVector(np.full(group.size(), np.nan))
    simulator.AdvanceTo(0.2)
    assert monitor.outcome == Outcome.ESTIMATOR_FAILED
    assert monitor.time == pytest.approx(0.051)
    estimate = built.estimator.GetOutputPort("estimated_state").Eval(
        built.estimator.GetMyContextFromRoot(context))
    assert np.all(np.isfinite(estimate))


def test_a_runaway_plant_state_is_a_divergence(built):
    simulator, context = _context(built)
    plant = built.station.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    v = plant.GetVelocities(plant_context)
    v[-1] = 5e3
    plant.SetVelocities(plant_context, v)
    monitor = _Monitor(built)
    monitor.check_state(context)
    assert monitor.outcome == Outcome.DIVERGED


def test_exit_codes_are_distinct():
    codes = [o.exit_code for o in Outcome]
    assert len(set(codes)) == len(codes) and Outcome.STOOD.exit_code == 0
    assert not {1, 2} & set(codes)                 # 1: bad input, 2: argparse's usage error


def test_output_names_are_sanitized():
    assert safe_name("../../etc/passwd") == "_.._etc_passwd"
    assert "/" not in safe_name("a/b") and safe_name("") == "scenario" and safe_name("...") == "scenario"


def test_meshcat_listens_on_localhost_only():
    meshcat = Meshcat(MeshcatParams(host="localhost"))
    assert "localhost" in meshcat.web_url() or "127.0.0.1" in meshcat.web_url()
