"""Where the feet are, as the controller believes: sole polygons, contact reference points,
heights and velocities from the estimated state (Sec. 4: the controller's view)."""

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import LeafSystem, ValueProducer
from shapely.geometry import Polygon

from m2v2.model import (FOOT_BODIES, SOLE_DEPTH, Side, add_m2v2, contact_reference_point_in_foot,
                        sole_polygon_in_foot, DEFAULT_MODEL_URL)


def controller_plant(model: str = DEFAULT_MODEL_URL) -> MultibodyPlant:
    """A finalized continuous MultibodyPlant of M2V2 for the controller's own kinematics and
    dynamics (never the simulated plant)."""
    plant = MultibodyPlant(0.0)
    add_m2v2(plant, model)
    plant.Finalize()
    return plant


@dataclass
class FeetState:
    """The two feet (index 0 left, 1 right), world frame, from one estimated state.

    polygons: sole polygons projected on the ground plane [m]; reference: contact reference
    points (2, 3) [m]; reference_velocity (2, 3) [m/s]; rotation (2, 3, 3): world-from-foot.
    """

    polygons: list[Polygon]
    reference: np.ndarray
    reference_velocity: np.ndarray
    rotation: np.ndarray


_SOLE_CORNERS = np.column_stack([sole_polygon_in_foot(), -SOLE_DEPTH * np.ones(4)])
_REFERENCE = contact_reference_point_in_foot().reshape(3, 1)


def feet_state(plant: MultibodyPlant, context) -> FeetState:
    """Evaluates FeetState at `context`'s positions and velocities."""
    sole, ref = _SOLE_CORNERS, _REFERENCE
    polygons, refs, vels, rots = [], [], [], []
    for side in Side:
        frame = plant.GetBodyByName(FOOT_BODIES[side]).body_frame()
        X = plant.CalcRelativeTransform(context, plant.world_frame(), frame)
        corners = X.multiply(sole.T).T
        polygons.append(Polygon(corners[:, :2]))
        refs.append(X.multiply(ref)[:, 0])
        J = plant.CalcJacobianTranslationalVelocity(context, JacobianWrtVariable.kV, frame, ref,
                                                    plant.world_frame(), plant.world_frame())
        vels.append(J @ plant.GetVelocities(context))
        rots.append(X.rotation().matrix())
    return FeetState(polygons, np.array(refs), np.array(vels), np.array(rots))


def support_polygon(feet_polygons: list[Polygon], legs_in_stance) -> Polygon:
    """The support polygon: the one stance foot's sole, or the convex hull of both soles."""
    legs = [i for i in range(2) if legs_in_stance[i]]
    if len(legs) == 1:
        return feet_polygons[legs[0]]
    return feet_polygons[0].union(feet_polygons[1]).convex_hull


class SupportGeometry(LeafSystem):
    """Feet as the controller sees them.

    Input `estimated_state` ([q; v] of the plant layout). Outputs: `feet` (abstract FeetState),
    `foot_reference_points` (6: left xyz, right xyz [m]) and `foot_reference_velocities`
    (6, m/s) for logging and touchdown detection.
    """

    def __init__(self, plant: MultibodyPlant):
        super().__init__()
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        self.DeclareVectorInputPort("estimated_state", plant.num_multibody_states())
        self._cache = self.DeclareCacheEntry(
            "feet", ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._calc),
            {self.all_input_ports_ticket()})
        self.DeclareAbstractOutputPort("feet", lambda: AbstractValue.Make(None),
                                       lambda c, o: o.set_value(self._cache.Eval(c)))
        self.DeclareVectorOutputPort("foot_reference_points", 6, lambda c, o: o.SetFromVector(
            self._cache.Eval(c).reference.reshape(6)))
        self.DeclareVectorOutputPort("foot_reference_velocities", 6, lambda c, o: o.SetFromVector(
            self._cache.Eval(c).reference_velocity.reshape(6)))

    def _calc(self, context, value):
        self._plant.SetPositionsAndVelocities(self._context, self.get_input_port(0).Eval(context))
        value.set_value(feet_state(self._plant, self._context))
