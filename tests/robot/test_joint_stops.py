"""The plant builder's joint stops (continuous plants only) through their numerics and port."""

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

from m2v2.model import JOINT_NAMES
from m2v2.robot.plant import JointStopParams, JointStops, add_plant, joint_stop_torque


def test_a_stop_pushes_back_only_past_its_limit_and_never_pulls():
    lower, upper = np.array([0.0, 0.0, 0.0, 0.0]), np.array([1.0, 1.0, 1.0, 1.0])
    q = np.array([-0.01, 0.5, 1.02, -0.01])
    v = np.array([-0.5, 3.0, 0.2, 10.0])    # the last leaves the stop fast: 1e4 * 0.01 - 20 * 10 < 0
    tau = joint_stop_torque(q, v, lower, upper, 1.0e4, 20.0)
    assert tau == pytest.approx([1.0e4 * 0.01 + 20 * 0.5, 0.0, -(1.0e4 * 0.02 + 20 * 0.2), 0.0])


def _plant(time_step: float):
    builder = DiagramBuilder()
    handles = add_plant(builder, MultibodyPlantConfig(time_step=time_step, stiction_tolerance=1e-3))
    return builder, handles


@pytest.mark.parametrize("time_step, stops", [(0.0, True), (0.001, False)])
def test_stops_are_added_to_a_continuous_plant_only(time_step, stops):
    # A discrete plant enforces the URDF's limits as constraints; a continuous one ignores them.
    builder, _ = _plant(time_step)
    assert any(s.get_name() == "joint_stops" for s in builder.GetSystems()) == stops


def test_joint_stops_port_gives_the_knee_its_stop_torque():
    _, handles = _plant(0.0)
    plant, instance = handles.plant, handles.instance
    stops = JointStops(plant, instance, JointStopParams())
    context = stops.CreateDefaultContext()
    plant_context = plant.CreateDefaultContext()
    knee = plant.GetJointByName(JOINT_NAMES[3], instance)     # l_knee, 0 ... 2.3 rad
    q = plant.GetPositions(plant_context)
    q[knee.position_start()] = -0.01                            # 10 mrad hyperextended
    plant.SetPositions(plant_context, q)
    stops.get_input_port().FixValue(context, plant.GetPositionsAndVelocities(plant_context))
    tau = stops.get_output_port().Eval(context)
    assert tau.shape == (plant.num_velocities(),)
    expected = np.zeros(plant.num_velocities())
    expected[knee.velocity_start()] = 1.0e4 * 0.01
    assert tau == pytest.approx(expected)


def test_bad_stop_parameters_are_refused_by_name():
    with pytest.raises(ValueError, match="robot.joint_stops.*stiffness"):
        JointStopParams(stiffness=0.0).validate()
