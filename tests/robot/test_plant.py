"""The simulated plant's collision geometry: the legs collide with each other (a swing leg
cannot pass through the stance leg), never with themselves, and the force plate counts only
the ground."""

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from m2v2.model import Side
from m2v2.robot.plant import add_plant


@pytest.fixture(scope="module")
def plant_and_context():
    builder = DiagramBuilder()
    handles = add_plant(builder, MultibodyPlantConfig(time_step=0.001, contact_model="point",
                                                      discrete_contact_approximation="lagged"))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    return handles, diagram, context


def _set_legs(handles, diagram, context, hip_roll: float, knee: float = 0.3):
    """Pelvis 1 m up (feet clear of the ground), both hips rolled by hip_roll toward each
    other's side (positive: the legs cross)."""
    plant = handles.plant
    pc = plant.GetMyMutableContextFromRoot(context)
    q = plant.GetPositions(pc).copy()
    q[:7] = [1, 0, 0, 0, 0, 0, 1.5]
    plant.SetPositions(pc, q)
    for side in Side:
        plant.GetJointByName(f"{side.prefix}_hip_roll", handles.instance).set_angle(pc, -side.sign * hip_roll)
        plant.GetJointByName(f"{side.prefix}_knee", handles.instance).set_angle(pc, knee)
    return plant.get_geometry_query_input_port().Eval(pc)


def _pairs(handles, query):
    inspector = query.inspector()
    bodies = {}
    for pair in query.ComputePointPairPenetration():
        names = tuple(sorted(handles.plant.GetBodyFromFrameId(inspector.GetFrameId(g)).name()
                             for g in (pair.id_A, pair.id_B)))
        bodies[names] = bodies.get(names, 0) + 1
    return bodies


def test_legs_apart_touch_nothing_and_no_leg_touches_itself(plant_and_context):
    handles, diagram, context = plant_and_context
    # Knees bent hard: without the per-leg filter the shin capsule overlaps its own foot at
    # the ankle and the thigh its shin's cap.
    assert _pairs(handles, _set_legs(handles, diagram, context, hip_roll=0.0, knee=2.0)) == {}


def test_crossed_legs_collide(plant_and_context):
    handles, diagram, context = plant_and_context
    pairs = _pairs(handles, _set_legs(handles, diagram, context, hip_roll=0.3))
    assert pairs and all(a.startswith("l_") and b.startswith("r_") for a, b in pairs), pairs
    # Rolled less, the feet (0.11 m wide, 0.184 m apart at the hips) meet first.
    assert ("l_foot", "r_foot") in _pairs(handles, _set_legs(handles, diagram, context, hip_roll=0.08))


def test_a_leg_swung_through_the_other_is_stopped_by_it():
    """Floating in zero gravity, the right leg forward (hip -0.5 rad, knee 1.0 rad) and rolled
    fast toward the left leg, as a cross-over step in front of the stance leg would: its foot
    hits the left shin and stops short of the hip-roll limit it would swing to."""
    builder = DiagramBuilder()
    handles = add_plant(builder, MultibodyPlantConfig(time_step=0.001, contact_model="point",
                                                      discrete_contact_approximation="lagged"),
                        ground=None, gravity=False)
    plant = handles.plant
    diagram = builder.Build()
    simulator = Simulator(diagram)
    pc = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    joint = {n: plant.GetJointByName(n, handles.instance) for n in ("r_hip_pitch", "r_knee", "r_hip_roll")}
    plant.get_actuation_input_port().FixValue(pc, np.zeros(plant.num_actuated_dofs()))
    joint["r_hip_pitch"].set_angle(pc, -0.5)
    joint["r_knee"].set_angle(pc, 1.0)
    joint["r_hip_roll"].set_angular_rate(pc, 3.0)   # +x roll swings the right foot to the left
    touched = set()
    for t in np.arange(0.01, 0.5, 0.01):
        simulator.AdvanceTo(t)
        touched |= set(_pairs(handles, plant.get_geometry_query_input_port().Eval(pc)))
    assert ("l_shin", "r_foot") in touched
    assert joint["r_hip_roll"].get_angle(pc) < 0.35   # free, it reaches its 0.5 rad limit in 0.17 s


def test_the_force_plate_counts_only_contact_with_the_ground():
    from pydrake.geometry import PenetrationAsPointPair
    from pydrake.multibody.plant import PointPairContactInfo
    from pydrake.multibody.tree import BodyIndex

    from m2v2.robot.contact_observer import ground_point_contacts

    def info(a, b, force, point):
        return PointPairContactInfo(BodyIndex(a), BodyIndex(b), np.array(force, float), np.array(point, float),
                                    0.0, 0.0, PenetrationAsPointPair())
    ground = info(0, 7, [0, 0, 300], [0.1, 0.1, 0])
    feet = info(7, 13, [0, 500, 80], [0.1, 0.0, 0.02])   # the right foot pressing on the left
    points, forces = ground_point_contacts([ground, feet])
    assert len(points) == 1 and np.allclose(points[0], [0.1, 0.1, 0]) and np.allclose(forces[0], [0, 0, 300])
