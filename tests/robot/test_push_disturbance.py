"""PushDisturbance: the impulse delivered to the robot equals the scheduled one."""

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from m2v2.model import HIP_MIDPOINT_IN_PELVIS, JOINT_NAMES, PELVIS, Posture, add_m2v2, standing_state
from m2v2.robot.push_disturbance import Push, PushDisturbance, push_force_at


@pytest.mark.parametrize("time_step", [0.0001, 0.0])
def test_momentum_change_equals_impulse_on_a_floating_robot(time_step):
    """No gravity, no ground: total linear momentum changes by exactly the push's impulse.

    Joint limits are lifted and the discrete plant steps at 0.1 ms: the free legs flail, and
    Drake's discrete stepping of a free multibody is momentum-conserving only to O(dt) (at 1 ms
    we measured 1 % drift over these 0.2 s, 2-4 % over 0.5 s), which would test Drake's
    integrator, not the push."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(time_step))
    instance = add_m2v2(plant)
    for name in JOINT_NAMES:
        plant.GetJointByName(name).set_position_limits([-np.inf], [np.inf])
    plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
    plant.Finalize()
    pushes = [Push(start=0.05, duration=0.05, impulse=21.0, direction=[1.0, 1.0, 0.2]),
              Push(start=0.1, duration=0.1, force=[0.0, -150.0, 0.0])]
    push = builder.AddSystem(PushDisturbance(plant.GetBodyByName(PELVIS).index(),
                                             HIP_MIDPOINT_IN_PELVIS, pushes, 0.001))
    builder.Connect(push.GetOutputPort("spatial_forces"), plant.get_applied_spatial_force_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositionsAndVelocities(plant_context, standing_state(plant, instance, Posture()))
    plant.get_actuation_input_port().FixValue(plant_context, np.zeros(12))
    simulator.AdvanceTo(0.205)  # a tick after the last pulse: the discrete plant applies it one step late
    mass = plant.CalcTotalMass(plant_context)
    momentum = mass * plant.CalcCenterOfMassTranslationalVelocityInWorld(plant_context)
    expected = sum(p.impulse_vector() for p in pushes)
    assert np.linalg.norm(momentum - expected) < 0.01 * np.linalg.norm(expected)


def test_force_schedule():
    p = Push(start=1.0, duration=0.1, impulse=20.0, direction=[0, 2, 0])
    assert np.allclose(p.force_vector(), [0, 200, 0])
    assert np.allclose(push_force_at([p], 1.05), [0, 200, 0])
    assert np.allclose(push_force_at([p], 0.99), 0)
    assert np.allclose(push_force_at([p], 1.1), 0)


@pytest.mark.parametrize("push,field", [
    (Push(duration=float("nan")), "duration"), (Push(duration=-0.1), "duration"),
    (Push(start=-1.0), "start"), (Push(impulse=-3.0), "impulse"),
    (Push(impulse=3.0, direction=[0, 0, 0]), "direction"),
    (Push(impulse=3.0, force=[1, 0, 0]), "not both")])
def test_bad_pushes_are_named(push, field):
    with pytest.raises(ValueError, match=field):
        PushDisturbance(0, np.zeros(3), [push], 0.001)
