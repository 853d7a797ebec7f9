"""Scenario files: bad input fails before simulating, with a message naming the culprit."""

import pathlib

import pytest

from m2v2.control.balance.controller import BalanceController
from m2v2.control.joint_pd import JointPd
from m2v2.experiments.scenario import Scenario, ScenarioError, dump_scenario, load_scenario

from conftest import DIAGRAMS


def _write(tmp_path: pathlib.Path, text: str) -> pathlib.Path:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("name", sorted(p.name for p in DIAGRAMS.glob("*.yaml")))
def test_every_shipped_scenario_loads(name):
    scenario = load_scenario(DIAGRAMS / name)
    assert isinstance(scenario, Scenario)


def test_missing_scenario_file():
    with pytest.raises(ScenarioError, match="not found.*nowhere.yaml"):
        load_scenario("diagrams/nowhere.yaml")


@pytest.mark.parametrize("text,culprit", [
    ("durration: 3.0", "durration"),
    ("robot: {plant: {time_stp: 0.0}}", "time_stp"),
    ("duration: soon", "duration"),
    ("name: [1, 2]", "name"),
    ("duration: -1.0", "duration"),
    ("duration: .nan", "duration"),
    ("pushes: [{start: 1.0, duration: .nan, impulse: 5.0}]", r"pushes\[0\].duration"),
    ("pushes: [{start: 1.0, duration: -0.1, impulse: 5.0}]", r"pushes\[0\].duration"),
    ("robot: {actuators: {force_max: 0.0}}", r"robot.actuators.force_max"),
    ("robot: {actuators: {moment_arms: [0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, -0.05]}}",
     r"robot.actuators.moment_arms\[11\]"),
    ("robot: {model: models/missing.urdf}", "missing.urdf"),
    ("robot: {foot_contact: wheels}", "robot.foot_contact"),
    ("controller: telepathy", "controller"),
    ("controller: !Telepathy {}", "Telepathy"),
    ("robot: {sensors: {imu: {gyro_noise: -1.0}}}", "robot.sensors.imu.gyro_noise"),
    ("robot: {plant: {time_step: 0.0}}\nsimulator: {max_step_size: 0.01}", "simulator.max_step_size"),
    ("controller: !BalanceController {swing: {kp: [100, 300]}}", r"controller.swing.kp: expected 6 numbers, got 2"),
    ("controller: !BalanceController {capture_region: {z0: -1.0}}", r"controller.capture_region.z0"),
    ("controller: !BalanceController {balance: {x: 1}}", r"controller.balance.*x"),
    ("controller: !BalanceController {balance: {balance_side: up}}", r"controller.balance.balance_side"),
    ("controller: !JointPd {kd: [1, 2, 3, 4, 5, .inf]}", r"controller.kd\[5\]"),
    ("fall: {tilt_max: -1}", "fall.tilt_max"),
    ("log_period: 5", "log_period"),
    ("log_period: 0.0001", "log_period"),
    ("seed: -1", "seed"),
    ("robot: {plant: {contact_model: jelly}}", "robot.plant.*jelly"),
    ("simulator: {integration_scheme: rk99}", "simulator.*rk99"),
    ("estimator: {state: {velocity_cutoff: -5}}", "estimator.state.velocity_cutoff"),
    ("duration: [1", "YAML syntax error at line 1"),
    ("duration: !!python/object/apply:os.system ['true']", "python/object/apply:os.system"),
    ("- 1\n- 2", "expected a mapping"),
    ("initial: {pelvis_xy: [0, 0, 0]}", r"initial.pelvis_xy: expected 2 numbers, got 3"),
])
def test_bad_input_names_the_culprit(tmp_path, text, culprit):
    path = _write(tmp_path, text)
    with pytest.raises(ScenarioError, match=culprit) as info:
        load_scenario(path)
    assert "bad.yaml" in str(info.value)
    assert "\n" not in str(info.value)


def test_nul_bytes_are_refused(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_bytes(b"duration: 1.0\0\n")
    with pytest.raises(ScenarioError, match="NUL"):
        load_scenario(path)


def test_yaml_overrides_keep_the_other_defaults(tmp_path):
    scenario = load_scenario(_write(tmp_path, "robot: {plant: {time_step: 0.0005}, actuators: {bandwidth: 20.0}}"))
    assert scenario.robot.plant.time_step == 0.0005
    assert scenario.robot.plant.contact_model == "point"
    assert scenario.robot.actuators.bandwidth == 20.0
    assert scenario.robot.actuators.force_max == 1300.0


def test_text_overrides_apply_on_top_of_the_file_in_order():
    scenario = load_scenario(DIAGRAMS / "balance_push.yaml", data=[
        "duration: 2.5",
        "controller: !BalanceController {balance: {balance_side: right}}",
        "duration: 3.5",
    ])
    assert scenario.duration == 3.5
    assert isinstance(scenario.controller, BalanceController)
    assert scenario.controller.balance.balance_side == "right"
    assert scenario.controller.balance.balance_start == 0.5      # kept from the file
    assert scenario.pushes[0].impulse == 21.0                      # kept from the file


def test_a_bad_override_is_named_as_the_override():
    with pytest.raises(ScenarioError, match="override.*duration"):
        load_scenario(DIAGRAMS / "stand.yaml", data="duration: -2")


def test_controller_is_chosen_by_tag():
    assert isinstance(load_scenario(DIAGRAMS / "stand_pd.yaml").controller, JointPd)
    assert isinstance(load_scenario(DIAGRAMS / "stand.yaml").controller, BalanceController)


@pytest.mark.parametrize("name", sorted(p.name for p in DIAGRAMS.glob("*.yaml")))
def test_the_dumped_scenario_loads_back_to_the_same_scenario(name):
    scenario = load_scenario(DIAGRAMS / name, data="seed: 7")
    text = dump_scenario(scenario)
    assert dump_scenario(load_scenario(data=text)) == text
