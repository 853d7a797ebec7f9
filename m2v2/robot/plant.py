"""The simulated M2V2: MultibodyPlant + SceneGraph on the scenario's terrain (flat ground by
default, or stepping stones: m2v2.terrain), used by every scenario."""


import logging
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import (
    AddContactMaterial,
    AddRigidHydroelasticProperties,
    CollisionFilterDeclaration,
    GeometrySet,
    ProximityProperties,
    SceneGraph,
)
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem

from m2v2 import params as check
from m2v2.model import DEFAULT_MODEL_URL, FOOT_BODIES, LEG_JOINTS, Side
from m2v2.robot.model_error import ModelErrorParams, add_m2v2_with_error
from m2v2.terrain import FlatGround, register_terrain

FOOT_CONTACT_CHOICES = ("points", "box")


class _NoDeformableHalfSpaceWarning(logging.Filter):
    """Drake warns that a half space takes no part in *deformable* contact, which m2v2 does
    not use; without this every run would print it."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "not currently supported for deformable contact" not in record.getMessage()


logging.getLogger("drake").addFilter(_NoDeformableHalfSpaceWarning())


@dataclass
class GroundParams:
    """The ground's contact material (flat ground, or the stones and the floor under them).
    friction: Coulomb coefficient (static = dynamic)."""

    friction: float = 0.9
    stiffness: float = 1.0e9       # N/m; nearly rigid, so the sole spheres set the compliance
    dissipation: float = 20.0      # s/m, Hunt-Crossley

    def validate(self, where: str = "robot.ground") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        check.positive(where, "friction", self.friction)
        check.positive(where, "stiffness", self.stiffness)
        check.nonnegative(where, "dissipation", self.dissipation)


@dataclass
class JointStopParams:
    """The joints' mechanical stops on a continuous plant (a discrete plant enforces the URDF's
    limits itself, as constraints; a continuous MultibodyPlant ignores them).

    Past a limit a one-sided spring-damper pushes the joint back: stiffness [N m/rad],
    damping [N m s/rad], never pulling it in. 1e4 N m/rad: the 78 N m of a knee SEA presses
    8 mrad into the stop, and the stiffest stop's period (the 0.0023 kg m^2 foot about its
    ankle, 3 ms) is 30 steps of the 0.1 ms integrator. 20 N m s/rad: the foot's stop is
    overdamped, the swinging shank's about the knee (~0.3 kg m^2) rebounds at ~0.5 of its
    speed, as a rubber bumper would. Without stops, walking with the estimator the trailing
    knee hyperextended 0.3 rad past its straight-knee limit, the swing IK (clipped to the
    limits) then asked for 0.3 rad at once, the knee's 450 N m command kicked the leg and the
    integration diverged (BUILD_NOTES.md, "Walking on flat ground").
    """

    enabled: bool = True
    stiffness: float = 1.0e4
    damping: float = 20.0

    def validate(self, where: str = "robot.joint_stops") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        check.positive(where, "stiffness", self.stiffness)
        check.nonnegative(where, "damping", self.damping)


def joint_stop_torque(q: np.ndarray, v: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                      stiffness: float, damping: float) -> np.ndarray:
    """Torques [N m] of the stops on joints at q [rad] moving at v [rad/s]: past `lower`
    k (lower - q) - d v but never negative, past `upper` likewise mirrored, zero between."""
    below = np.maximum(stiffness * (lower - q) - damping * v, 0.0) * (q < lower)
    above = np.minimum(stiffness * (upper - q) - damping * v, 0.0) * (q > upper)
    return below + above


class JointStops(LeafSystem):
    """The leg joints' mechanical stops (`joint_stop_torque`) on a continuous plant.

    Input `state` (the plant's [q; v]); output `generalized_force` (nv) [N m] for the plant's
    applied generalized force input: zero on the floating base, the stops' torques on the
    model's one-degree-of-freedom joints (the twelve leg joints; limits from the model).
    """

    def __init__(self, plant: MultibodyPlant, instance: ModelInstanceIndex, params: JointStopParams):
        super().__init__()
        joints = [plant.get_joint(i) for i in plant.GetJointIndices(instance)]
        joints = [j for j in joints if j.num_positions() == 1 and j.num_velocities() == 1]
        self._iq = np.array([j.position_start() for j in joints])
        self._iv = plant.num_positions() + np.array([j.velocity_start() for j in joints])
        self._ov = np.array([j.velocity_start() for j in joints])
        self._lower = np.array([j.position_lower_limits()[0] for j in joints])
        self._upper = np.array([j.position_upper_limits()[0] for j in joints])
        self._k, self._d = params.stiffness, params.damping
        self._nv = plant.num_velocities()
        self._state = self.DeclareVectorInputPort("state", plant.num_multibody_states())
        self.DeclareVectorOutputPort("generalized_force", self._nv, self._calc)

    def _calc(self, context, output: BasicVector):
        x = self._state.Eval(context)
        q = x[self._iq]
        tau = np.zeros(self._nv)
        # Between the limits (almost always) nothing to compute.
        if np.any(q < self._lower) or np.any(q > self._upper):
            tau[self._ov] = joint_stop_torque(q, x[self._iv], self._lower, self._upper, self._k, self._d)
        output.SetFromVector(tau)


@dataclass
class PlantHandles:
    """What a scenario needs to reach inside the plant half of the diagram."""

    plant: MultibodyPlant
    scene_graph: SceneGraph
    instance: ModelInstanceIndex


def add_plant(builder: DiagramBuilder, config: MultibodyPlantConfig,
              model: str = DEFAULT_MODEL_URL, foot_contact: str = "points",
              ground: GroundParams | None = GroundParams(), gravity: bool = True,
              model_error: ModelErrorParams | None = None, terrain=None,
              joint_stops: JointStopParams | None = JointStopParams()) -> PlantHandles:
    """Adds a finalized M2V2 plant and its SceneGraph to `builder`.

    foot_contact: "points" uses the four sole-corner spheres (point contact), "box" the
    compliant hydroelastic sole pad; the other set is filtered out of contact.
    ground: None for no ground at all (e.g. floating tests); gravity: False for zero gravity.
    model_error: the simulated robot's inertial error (m2v2.robot.model_error), applied to the
    parsed model before Finalize; None is the nominal model.
    terrain: m2v2.terrain's FlatGround (None: the same) or SteppingStones, registered with
    `ground`'s contact material.
    joint_stops: the joints' mechanical stops (JointStops), added to a continuous plant only
    (a discrete plant has the URDF's limits as constraints); None or disabled: none.
    """
    if foot_contact not in FOOT_CONTACT_CHOICES:
        raise ValueError(f"foot_contact '{foot_contact}' must be one of {FOOT_CONTACT_CHOICES}")
    plant, scene_graph = AddMultibodyPlant(config, builder)
    instance = add_m2v2_with_error(plant, model, model_error)
    ground_ids = []
    if ground is not None:
        props = ProximityProperties()
        AddContactMaterial(dissipation=ground.dissipation, point_stiffness=ground.stiffness,
                           friction=CoulombFriction(ground.friction, ground.friction),
                           properties=props)
        if foot_contact == "box":
            AddRigidHydroelasticProperties(props)
        ground_ids = register_terrain(plant, terrain if terrain is not None else FlatGround(), props)
    if not gravity:
        plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
    plant.Finalize()
    if joint_stops is not None and joint_stops.enabled and plant.time_step() == 0:
        _add_joint_stops(builder, plant, instance, joint_stops)
    if ground_ids:
        _filter_unused_sole_geometry(plant, scene_graph, instance, foot_contact, ground_ids)
    _filter_collisions_within_each_leg(plant, scene_graph, instance)
    return PlantHandles(plant, scene_graph, instance)


def _filter_collisions_within_each_leg(plant, scene_graph, instance):
    # The legs collide with each other (thigh and shin capsules, feet), so a swing leg that
    # crosses the stance leg hits it; within one leg the capsules overlap at the joints by
    # construction (Drake filters only parent-child pairs, not shin-foot across the ankle's
    # two joints).
    manager = scene_graph.collision_filter_manager()
    for side in Side:
        bodies = [plant.GetJointByName(f"{side.prefix}_{j}", instance).child_body() for j in LEG_JOINTS]
        geometries = [g for b in bodies for g in plant.GetCollisionGeometriesForBody(b)]
        manager.Apply(CollisionFilterDeclaration().ExcludeWithin(GeometrySet(geometries)))


def _filter_unused_sole_geometry(plant, scene_graph, instance, foot_contact, ground_ids):
    # The URDF carries both sole models; keeping both would double the contact force.
    unused_tag = "sole_box" if foot_contact == "points" else "sole_corner"
    inspector = scene_graph.model_inspector()
    unused = [g for s in Side
              for g in plant.GetCollisionGeometriesForBody(plant.GetBodyByName(FOOT_BODIES[s], instance))
              if unused_tag in inspector.GetName(g)]
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeBetween(GeometrySet(unused), GeometrySet(ground_ids)))


def _add_joint_stops(builder, plant, instance, joint_stops: JointStopParams):
    joint_stops.validate()
    stops = builder.AddNamedSystem("joint_stops", JointStops(plant, instance, joint_stops))
    builder.Connect(plant.get_state_output_port(), stops.get_input_port())
    builder.Connect(stops.get_output_port(), plant.get_applied_generalized_force_input_port())
