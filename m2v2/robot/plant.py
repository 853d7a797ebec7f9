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
from pydrake.systems.framework import DiagramBuilder

from m2v2 import params as check
from m2v2.model import DEFAULT_MODEL_URL, FOOT_BODIES, Side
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
class PlantHandles:
    """What a scenario needs to reach inside the plant half of the diagram."""

    plant: MultibodyPlant
    scene_graph: SceneGraph
    instance: ModelInstanceIndex


def add_plant(builder: DiagramBuilder, config: MultibodyPlantConfig,
              model: str = DEFAULT_MODEL_URL, foot_contact: str = "points",
              ground: GroundParams | None = GroundParams(), gravity: bool = True,
              model_error: ModelErrorParams | None = None, terrain=None) -> PlantHandles:
    """Adds a finalized M2V2 plant and its SceneGraph to `builder`.

    foot_contact: "points" uses the four sole-corner spheres (point contact), "box" the
    compliant hydroelastic sole pad; the other set is filtered out of contact.
    ground: None for no ground at all (e.g. floating tests); gravity: False for zero gravity.
    model_error: the simulated robot's inertial error (m2v2.robot.model_error), applied to the
    parsed model before Finalize; None is the nominal model.
    terrain: m2v2.terrain's FlatGround (None: the same) or SteppingStones, registered with
    `ground`'s contact material.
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
    if ground_ids:
        _filter_unused_sole_geometry(plant, scene_graph, instance, foot_contact, ground_ids)
    return PlantHandles(plant, scene_graph, instance)


def _filter_unused_sole_geometry(plant, scene_graph, instance, foot_contact, ground_ids):
    # The URDF carries both sole models; keeping both would double the contact force.
    unused_tag = "sole_box" if foot_contact == "points" else "sole_corner"
    inspector = scene_graph.model_inspector()
    unused = [g for s in Side
              for g in plant.GetCollisionGeometriesForBody(plant.GetBodyByName(FOOT_BODIES[s], instance))
              if unused_tag in inspector.GetName(g)]
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeBetween(GeometrySet(unused), GeometrySet(ground_ids)))
