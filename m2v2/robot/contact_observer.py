"""The experimenter's force plate: the measured CoP from the simulated contact forces.

Reads the plant's ground truth, so it is for logging and evaluation only (Sec. 6.8 compares
desired and measured CoP); the controller never sees it.
"""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults
from pydrake.multibody.tree import world_index
from pydrake.systems.framework import LeafSystem, ValueProducer

_WORLD = world_index()


def ground_point_contacts(infos) -> tuple[list, list]:
    """(points, forces) of the point contacts (PointPairContactInfo) that involve a
    world-fixed body (the ground, terrain); one leg pressing on the other is not support."""
    points, forces = [], []
    for info in infos:
        if info.bodyA_index() == _WORLD or info.bodyB_index() == _WORLD:
            points.append(info.contact_point())
            forces.append(info.contact_force())
    return points, forces


def center_of_pressure(results: ContactResults) -> tuple[np.ndarray, float]:
    """(CoP (2,) [m] in the ground plane, total normal force [N]) of all contact with the
    ground (point contacts with a world-fixed body: the ground or terrain, not one leg on
    the other); CoP is NaN when nothing pushes on the ground."""
    points, forces = ground_point_contacts(
        results.point_pair_contact_info(i) for i in range(results.num_point_pair_contacts()))
    for i in range(results.num_hydroelastic_contacts()):
        info = results.hydroelastic_contact_info(i)
        points.append(info.contact_surface().centroid())
        forces.append(info.F_Ac_W().translational())
    if not points:
        return np.full(2, np.nan), 0.0
    P, F = np.array(points), np.array(forces)
    fz = np.abs(F[:, 2])
    total = float(fz.sum())
    if total <= 1e-9:
        return np.full(2, np.nan), 0.0
    return (fz @ P[:, :2]) / total, total


class CenterOfPressureObserver(LeafSystem):
    """Input `contact_results` (the plant's); outputs `measured_cop` (2) [m] and
    `normal_force` (1) [N]."""

    def __init__(self):
        super().__init__()
        self._results = self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        # Both outputs read one evaluation of the contact forces.
        self._cache = self.DeclareCacheEntry(
            "center_of_pressure",
            ValueProducer(allocate=lambda: AbstractValue.Make((np.full(2, np.nan), 0.0)),
                          calc=lambda c, v: v.set_value(center_of_pressure(self._results.Eval(c)))),
            {self.all_input_ports_ticket()})
        only = {self._cache.ticket()}
        self.DeclareVectorOutputPort("measured_cop", 2, lambda c, o: o.SetFromVector(self._cache.Eval(c)[0]), only)
        # (set by index: a one-element list costs ~0.6 us more to convert)
        self.DeclareVectorOutputPort("normal_force", 1, lambda c, o: o.SetAtIndex(0, self._cache.Eval(c)[1]), only)
