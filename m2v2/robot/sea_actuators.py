"""Series-elastic-actuator model (Sec. 3, Sec. 5): force-control bandwidth, limit, resolution."""


import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import LeafSystem

from m2v2 import params as check
from m2v2.model import MOMENT_ARMS, NUM_JOINTS, SEA_MAX_FORCE


@dataclass
class SeaParams:
    """SEA parameters; defaults from Sec. 3 of the paper.

    bandwidth [Hz]: first-order force-control bandwidth (-3 dB point), 40 Hz in the paper.
    force_max [N], force_resolution [N]: 1.3 kN and 4.4 N; a joint's torque limit and torque
    step are these times its moment arm (m2v2.model.MOMENT_ARMS).
    quantize: apply the force resolution to the output. period [s]: update period.
    """

    bandwidth: float = 40.0
    force_max: float = SEA_MAX_FORCE
    force_resolution: float = 4.4
    quantize: bool = True
    period: float = 0.001
    moment_arms: list[float] = field(default_factory=lambda: list(MOMENT_ARMS) * 2)

    def torque_limits(self) -> np.ndarray:
        """Per-joint torque limit [N m] (12,)."""
        return self.force_max * np.asarray(self.moment_arms, dtype=float)

    def torque_steps(self) -> np.ndarray:
        """Per-joint torque resolution [N m] (12,)."""
        return self.force_resolution * np.asarray(self.moment_arms, dtype=float)

    def validate(self, where: str = "robot.actuators") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        for name in ("bandwidth", "force_max", "period"):
            check.positive(where, name, getattr(self, name))
        check.nonnegative(where, "force_resolution", self.force_resolution)
        # Every arm > 0: a joint's torque limit is force_max times its arm.
        check.vector(where, "moment_arms", self.moment_arms, NUM_JOINTS, lo=0.0, lo_open=True)


def sea_filter_coefficient(bandwidth_hz: float, period: float) -> float:
    """Exact zero-order-hold discretisation of tau' = 2 pi f (u - tau): returns a in
    tau[k+1] = a tau[k] + (1 - a) u[k]."""
    return math.exp(-2.0 * math.pi * bandwidth_hz * period)


def sea_step(tau: np.ndarray, tau_desired: np.ndarray, a: float, limits: np.ndarray) -> np.ndarray:
    """One SEA update: saturate the command at +-limits [N m], then low-pass it."""
    return a * tau + (1.0 - a) * np.clip(tau_desired, -limits, limits)


def quantize(tau: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Rounds each torque to its joint's resolution (steps [N m]; 0 leaves it exact)."""
    safe = np.where(steps > 0, steps, 1.0)
    return np.where(steps > 0, np.round(tau / safe) * safe, tau)


class SeaActuators(LeafSystem):
    """Twelve SEAs between the controller and the plant (Sec. 3, Sec. 5).

    Input  `desired_torque` (12) [N m], joint order m2v2.model.JOINT_NAMES.
    Output `applied_torque` (12) [N m] -> plant actuation: the saturated command through a
    first-order lag at `bandwidth`, quantized to the force resolution. The lag is a discrete
    state updated every `period` s, so the output has no direct feedthrough.
    """

    def __init__(self, params: SeaParams = SeaParams()):
        super().__init__()
        params.validate()
        self._a = sea_filter_coefficient(params.bandwidth, params.period)
        self._limits = params.torque_limits()
        self._steps = params.torque_steps() if params.quantize else np.zeros(NUM_JOINTS)
        # Quantization precomputed: every joint quantized (arms > 0) or none.
        self._quantized = bool(np.all(self._steps > 0))
        # sea_step's constants, made once.
        self._lower, self._b = -self._limits, 1.0 - self._a
        self._desired = self.DeclareVectorInputPort("desired_torque", NUM_JOINTS)
        # The lag's state and its quantized value: the update writes both, so the output is a
        # state output port (one Python call per tick, not two).
        self._state = self.DeclareDiscreteState(NUM_JOINTS)
        self._applied = self.DeclareDiscreteState(NUM_JOINTS)
        self.DeclarePeriodicDiscreteUpdateEvent(params.period, 0.0, self._update)
        self.DeclareStateOutputPort("applied_torque", self._applied)

    def _update(self, context, discrete_state):
        # sea_step's arithmetic with its constants made once, and np.clip as the maximum and
        # minimum it is (each picks one of its operands: the same bits, without np.clip's
        # Python layers; the limits are never 0, so no signed-zero tie).
        command = np.minimum(np.maximum(self._desired.Eval(context), self._lower), self._limits)
        tau = self._a * context.get_discrete_state(self._state).value() + self._b * command
        discrete_state.set_value(self._state, tau)
        # The same arithmetic as quantize() without its two np.where per call (np.round to
        # 0 decimals is np.rint).
        discrete_state.set_value(self._applied, np.rint(tau / self._steps) * self._steps
                                 if self._quantized else quantize(tau, self._steps))
