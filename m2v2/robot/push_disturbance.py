"""Pushes (Sec. 5): constant-force pulses at the midpoint between the hip joints."""


from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import LeafSystem

from m2v2 import params as check


@dataclass
class Push:
    """One push: a constant world-frame force for `duration` s from `start` s.

    Give either `force` [N] (3, world frame), or `impulse` [N s] with `direction` (3, world,
    any length): then force = impulse / duration along the unit direction.
    """

    start: float = 1.0
    duration: float = 0.1
    force: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    impulse: float = 0.0
    direction: list[float] = field(default_factory=lambda: [1.0, 0.0, 0.0])

    def validate(self, where: str = "push") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        check.nonnegative(where, "start", self.start)
        check.positive(where, "duration", self.duration)
        check.vector(where, "force", self.force, 3)
        check.nonnegative(where, "impulse", self.impulse)
        check.vector(where, "direction", self.direction, 3)
        if self.impulse > 0:
            if any(self.force):
                raise ValueError(f"{where}: give force or impulse, not both")
            if not np.linalg.norm(self.direction) > 0:
                raise ValueError(f"{where}.direction: expected a nonzero 3-vector, got {self.direction}")

    def force_vector(self) -> np.ndarray:
        """The constant force [N] (3, world) of this push."""
        if self.impulse > 0:
            d = np.asarray(self.direction, dtype=float)
            return self.impulse / self.duration * d / np.linalg.norm(d)
        return np.asarray(self.force, dtype=float)

    def impulse_vector(self) -> np.ndarray:
        """force * duration [N s] (3, world)."""
        return self.force_vector() * self.duration


def push_force_at(pushes: list[Push], t: float) -> np.ndarray:
    """Sum of the forces [N] of the pushes active at time t (start <= t < start + duration)."""
    total = np.zeros(3)
    for p in pushes:
        if p.start <= t < p.start + p.duration:
            total += p.force_vector()
    return total


class PushDisturbance(LeafSystem):
    """Applies a schedule of pushes to one body at a fixed point (Sec. 5).

    Input `commanded_force` (3, N, world; optional): a force added to the schedule's, e.g.
    from `m2v2 interactive`'s push button; unconnected, only the schedule pushes.
    Outputs `spatial_forces` (abstract list of ExternallyAppliedSpatialForce, for the plant's
    applied_spatial_force input) and `push_force` (3, N, world) for logging. The force is a
    discrete state sampled every `period` s, so a pulse whose start and duration are multiples
    of `period` delivers exactly force * duration, in discrete and continuous plants alike.
    """

    def __init__(self, body_index: BodyIndex, point_in_body: np.ndarray, pushes: list[Push],
                 period: float):
        super().__init__()
        for i, p in enumerate(pushes):
            p.validate(f"pushes[{i}]")
        self._pushes = list(pushes)
        # push_force_at's schedule made once: each push's interval [start, start + duration)
        # and force (the same numbers it computes per call), in the same order.
        self._schedule = [(p.start, p.start + p.duration, p.force_vector()) for p in self._pushes]
        self._body_index = body_index
        self._point = np.asarray(point_in_body, dtype=float)
        self._state = self.DeclareDiscreteState(3)
        self._commanded = self.DeclareVectorInputPort("commanded_force", 3)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareAbstractOutputPort(
            "spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._spatial_forces, prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("push_force", 3,
                                     lambda c, o: o.SetFromVector(c.get_discrete_state(self._state).value()),
                                     prerequisites_of_calc={self.xd_ticket()})
        # The last force's output list (a cache of a pure function of the state, not state).
        self._last_key: tuple[float, ...] | None = None
        self._last_forces: list[ExternallyAppliedSpatialForce] = []

    def _update(self, context, discrete_state):
        # Evaluated at event time t: the force that holds over [t, t + period).
        t = context.get_time() + 1e-9
        force = np.zeros(3)   # push_force_at(self._pushes, t), summed in the same order
        for start, end, f in self._schedule:
            if start <= t < end:
                force += f
        if self._commanded.HasValue(context):
            force += self._commanded.Eval(context)
        discrete_state.set_value(self._state, force)

    def _spatial_forces(self, context, output):
        force = context.get_discrete_state(self._state).value()
        key = tuple(force.tolist())
        # The force is piecewise constant (zero outside the pushes): the list is rebuilt only
        # when it changes, not every tick (~20 us of pydrake object construction).
        if key != self._last_key:
            f = ExternallyAppliedSpatialForce()
            f.body_index = self._body_index
            f.p_BoBq_B = self._point
            f.F_Bq_W = SpatialForce(np.zeros(3), force)
            self._last_key, self._last_forces = key, [f]
        output.set_value(self._last_forces)
