"""A plain joint-space PD to a fixed posture: the test bed for plant, actuators and sensors."""


from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import LeafSystem

from m2v2 import params as check
from m2v2.model import LEG_JOINTS, NUM_JOINTS


@dataclass
class JointPd:
    """The joint-PD test bed as a controller type (YAML tag `!JointPd`): holds the nominal
    posture. Per-leg-joint gains in leg order (hip yaw, hip roll, hip pitch, knee, ankle
    pitch, ankle roll), used for both legs. kp [N m/rad], kd [N m s/rad].

    The ankle gains must exceed half of m g z0 (about 210 N m/rad) or the rigid statue tips
    over its heels; see BUILD_NOTES.md.
    """

    kp: list[float] = field(default_factory=lambda: [200.0, 600.0, 600.0, 600.0, 600.0, 600.0])
    kd: list[float] = field(default_factory=lambda: [5.0, 20.0, 20.0, 20.0, 30.0, 30.0])

    def validate(self, where: str = "controller") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        check.vector(where, "kp", self.kp, len(LEG_JOINTS), lo=0.0)
        check.vector(where, "kd", self.kd, len(LEG_JOINTS), lo=0.0)


def joint_pd(q: np.ndarray, v: np.ndarray, q_desired: np.ndarray, kp: np.ndarray,
             kd: np.ndarray) -> np.ndarray:
    """tau = kp (q_desired - q) - kd v, elementwise [N m]."""
    return kp * (q_desired - q) - kd * v


class JointPdController(LeafSystem):
    """Holds the 12 joints at `q_desired` [rad].

    Input `joint_state` (24: q [rad], v [rad/s]); output `desired_torque` (12) [N m], a
    discrete state refreshed every `period` s (one tick of delay, as on the robot).
    """

    def __init__(self, q_desired: np.ndarray, period: float, params: JointPd = JointPd()):
        super().__init__()
        params.validate()
        self._q_desired = np.asarray(q_desired, dtype=float)
        self._kp = np.tile(params.kp, 2)
        self._kd = np.tile(params.kd, 2)
        self._joint_state = self.DeclareVectorInputPort("joint_state", 2 * NUM_JOINTS)
        self._state = self.DeclareDiscreteState(NUM_JOINTS)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("desired_torque", self._state)

    def _update(self, context, discrete_state):
        x = self._joint_state.Eval(context)
        discrete_state.set_value(self._state, joint_pd(x[:NUM_JOINTS], x[NUM_JOINTS:],
                                                       self._q_desired, self._kp, self._kd))
