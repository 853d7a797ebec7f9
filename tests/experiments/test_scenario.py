"""Scenario files: bad input fails before simulating, with a message naming the culprit."""

import pathlib

import pytest

from m2v2.experiments.scenario import Scenario, ScenarioError, load_scenario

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
    ("plant: {time_stp: 0.0}", "time_stp"),
    ("duration: soon", "soon"),
    ("name: [1, 2]", "name"),
    ("duration: -1.0", "duration"),
    ("duration: .nan", "duration"),
    ("pushes: [{start: 1.0, duration: .nan, impulse: 5.0}]", r"pushes\[0\].duration"),
    ("pushes: [{start: 1.0, duration: -0.1, impulse: 5.0}]", r"pushes\[0\].duration"),
    ("actuators: {force_max: 0.0}", "force_max"),
    ("actuators: {moment_arms: [0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, -0.05]}",
     "torque limit"),
    ("model: models/missing.urdf", "missing.urdf"),
    ("foot_contact: wheels", "foot_contact"),
    ("controller: telepathy", "controller"),
    ("sensors: {imu: {gyro_noise: -1.0}}", "gyro_noise"),
    ("plant: {time_step: 0.0}\nsimulator: {max_step_size: 0.01}", "max_step_size"),
])
def test_bad_input_names_the_culprit(tmp_path, text, culprit):
    path = _write(tmp_path, text)
    with pytest.raises(ScenarioError, match=culprit) as info:
        load_scenario(path)
    assert "bad.yaml" in str(info.value)


def test_yaml_overrides_keep_the_other_defaults(tmp_path):
    scenario = load_scenario(_write(tmp_path, "plant: {time_step: 0.0005}\nactuators: {bandwidth: 20.0}"))
    assert scenario.plant.time_step == 0.0005
    assert scenario.plant.contact_model == "point"
    assert scenario.actuators.bandwidth == 20.0
    assert scenario.actuators.force_max == 1300.0
