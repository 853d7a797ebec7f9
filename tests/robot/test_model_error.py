"""Model error lives in the simulated plant only; the controller keeps the nominal model."""

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.framework import DiagramBuilder

from m2v2.control.support_geometry import controller_plant
from m2v2.experiments.scenario import ScenarioError, load_scenario
from m2v2.model import PELVIS
from m2v2.robot.model_error import ModelErrorParams
from m2v2.robot.plant import add_plant
from m2v2.robot.station import SimulatedRobot, make_simulated_robot

from conftest import DIAGRAMS


def _bodies(plant):
    instance = plant.GetModelInstanceByName("m2v2")
    return {plant.get_body(i).name(): plant.get_body(i) for i in plant.GetBodyIndices(instance)}


def _plant(error):
    return add_plant(DiagramBuilder(), load_scenario(DIAGRAMS / "stand.yaml").robot.plant, model_error=error).plant


def test_every_link_gets_its_own_mass_and_inertia_factor_within_the_bound():
    nominal, perturbed = _bodies(controller_plant()), _bodies(_plant(ModelErrorParams(0.1, 0.1, seed=3)))
    mass_ratios, inertia_ratios = [], []
    for name, body in nominal.items():
        if body.default_mass() == 0:
            continue
        mass_ratios.append(perturbed[name].default_mass() / body.default_mass())
        i0 = body.default_spatial_inertia().Shift(body.default_com()).CalcRotationalInertia().get_moments()
        i1 = (perturbed[name].default_spatial_inertia().Shift(perturbed[name].default_com())
              .CalcRotationalInertia().get_moments())
        inertia_ratios.append(i1[0] / i0[0])
    assert all(0.9 <= r <= 1.1 for r in mass_ratios + inertia_ratios)
    assert len(set(np.round(mass_ratios, 9))) == len(mass_ratios)   # independent per link
    assert not np.allclose(mass_ratios, inertia_ratios)               # and mass apart from inertia


def test_a_seed_is_one_robot_and_the_pelvis_com_shifts_in_its_frame():
    a = _bodies(_plant(ModelErrorParams(0.1, 0.0, seed=7)))
    b = _bodies(_plant(ModelErrorParams(0.1, 0.0, seed=7)))
    assert all(a[n].default_mass() == b[n].default_mass() for n in a)
    shifted = _bodies(_plant(ModelErrorParams(pelvis_com_shift=[0.02, -0.01, 0.0])))[PELVIS]
    nominal = _bodies(controller_plant())[PELVIS]
    np.testing.assert_allclose(shifted.default_com() - nominal.default_com(), [0.02, -0.01, 0.0], atol=1e-12)
    assert shifted.default_mass() == nominal.default_mass()


def test_the_scenario_field_reaches_the_simulated_plant_but_not_the_controller():
    scenario = load_scenario(DIAGRAMS / "stand.yaml", data="robot: {model_error: {mass_error: 0.1, seed: 1}}")
    station = make_simulated_robot(scenario.robot, [], scenario.control_period)
    mass = station.plant.CalcTotalMass(station.plant.CreateDefaultContext())
    nominal = controller_plant()
    nominal_mass = nominal.CalcTotalMass(nominal.CreateDefaultContext())
    assert mass != pytest.approx(nominal_mass, rel=1e-6)
    assert abs(mass / nominal_mass - 1) < 0.1


@pytest.mark.parametrize("override, culprit", [
    ("{mass_error: 0.7}", "robot.model_error.mass_error"),
    ("{pelvis_com_shift: [0, 0]}", "robot.model_error.pelvis_com_shift"),
    ("{pelvis_com_shift: [0, 0.5, 0]}", "robot.model_error.pelvis_com_shift[1]"),
])
def test_a_bad_model_error_names_its_field(override, culprit):
    pattern = culprit.replace("[", ".").replace("]", ".")
    with pytest.raises(ScenarioError, match=pattern):     # before anything is built
        load_scenario(DIAGRAMS / "stand.yaml", data=f"robot: {{model_error: {override}}}")
    robot = SimulatedRobot(model_error=yaml_load_typed(schema=ModelErrorParams, data=override))
    with pytest.raises(ValueError, match=rf"^{pattern}"):  # and by the station itself
        make_simulated_robot(robot, [], 0.001)


def _contact_properties(handles):
    """{geometry name: (stiffness, dissipation, static friction)} of the robot's collision
    geometry in a built plant (what the parser read from the URDF's drake: elements)."""
    plant, scene_graph = handles.plant, handles.scene_graph
    inspector = scene_graph.model_inspector()
    out = {}
    for b in plant.GetBodyIndices(handles.instance):
        for g in plant.GetCollisionGeometriesForBody(plant.get_body(b)):
            props = inspector.GetProximityProperties(g)
            out[inspector.GetName(g)] = (props.GetPropertyOrDefault("material", "point_contact_stiffness", None),
                                         props.GetPropertyOrDefault("material", "hunt_crossley_dissipation", None),
                                         props.GetProperty("material", "coulomb_friction").static_friction())
    return out


def test_the_perturbed_robot_keeps_its_contact_properties():
    """Only the inertias change: the soles' stiffness, dissipation and friction (Drake's
    namespaced URDF elements) survive the rewrite of the URDF text."""
    config = load_scenario(DIAGRAMS / "stand.yaml").robot.plant
    nominal = _contact_properties(add_plant(DiagramBuilder(), config))
    perturbed = _contact_properties(add_plant(DiagramBuilder(), config, model_error=ModelErrorParams(0.1, 0.1, seed=3)))
    assert perturbed == nominal
    assert nominal["m2v2::l_sole_corner_0"] == (2e5, 20.0, 0.9)
