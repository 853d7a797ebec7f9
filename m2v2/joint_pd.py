"""A plain joint-space PD to a fixed posture: the test bed for plant, actuators and sensors."""


from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import LeafSystem

from m2v2.model import LEG_JOINTS, NUM_JOINTS, PELVIS, SIDES, joint_velocity_indices

GRAVITY = 9.81


@dataclass
class JointPdParams:
    """Per-leg-joint gains in leg order (hip yaw, hip roll, hip pitch, knee, ankle pitch,
    ankle roll), used for both legs. kp [N m/rad], kd [N m s/rad].

    The ankle gains must exceed half of m g z0 (about 210 N m/rad) or the rigid statue tips
    over its heels; see BUILD_NOTES.md.
    """

    kp: list[float] = field(default_factory=lambda: [200.0, 600.0, 600.0, 600.0, 600.0, 600.0])
    kd: list[float] = field(default_factory=lambda: [5.0, 20.0, 20.0, 20.0, 30.0, 30.0])

    def validate(self) -> None:
        """Raises ValueError naming the bad field."""
        for name in ("kp", "kd"):
            gains = getattr(self, name)
            if len(gains) != 6 or not all(np.isfinite(gains)) or min(gains) < 0:
                raise ValueError(f"joint_pd.{name} must be 6 finite gains >= 0, got {gains}")


def joint_pd(q: np.ndarray, v: np.ndarray, q_desired: np.ndarray, kp: np.ndarray,
             kd: np.ndarray) -> np.ndarray:
    """tau = kp (q_desired - q) - kd v, elementwise [N m]."""
    return kp * (q_desired - q) - kd * v


class JointPdController(LeafSystem):
    """Holds the 12 joints at `q_desired` [rad].

    Input `joint_state` (24: q [rad], v [rad/s]); output `desired_torque` (12) [N m], a
    discrete state refreshed every `period` s (one tick of delay, as on the robot).
    """

    def __init__(self, q_desired: np.ndarray, period: float, params: JointPdParams = JointPdParams()):
        super().__init__()
        params.validate()
        self._q_desired = np.asarray(q_desired, dtype=float)
        self._kp = np.tile(params.kp, 2)
        self._kd = np.tile(params.kd, 2)
        self.DeclareVectorInputPort("joint_state", 2 * NUM_JOINTS)
        self._state = self.DeclareDiscreteState(NUM_JOINTS)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("desired_torque", self._state)

    def _update(self, context, discrete_state):
        x = self.get_input_port(0).Eval(context)
        discrete_state.set_value(self._state, joint_pd(x[:NUM_JOINTS], x[NUM_JOINTS:],
                                                       self._q_desired, self._kp, self._kd))


@dataclass
class SwingHoldParams:
    """Holds a lifted (swing) leg with a joint PD until a swing controller exists (issue 4).

    lift_knee [rad]: knee angle of the held leg (hip and ankle pitch take half each, keeping
    the sole level); lift_time [s]: the target moves there smoothly from the lift-off posture;
    kp, kd: per leg-joint gains as in JointPdParams."""

    lift_knee: float = 1.1
    lift_time: float = 0.4
    kp: list[float] = field(default_factory=lambda: [100.0, 150.0, 150.0, 150.0, 40.0, 40.0])
    kd: list[float] = field(default_factory=lambda: [2.0, 3.0, 3.0, 3.0, 0.6, 0.6])


def lifted_leg_posture(knee: float) -> np.ndarray:
    """The 6 joint angles [rad] of a leg lifted by bending the knee, sole level."""
    return np.array([0.0, 0.0, -0.5 * knee, knee, -0.5 * knee, 0.0])


class SwingLegHold(LeafSystem):
    """Joint PD plus gravity compensation that lifts and holds whichever leg is not in stance.

    Inputs `joint_state` (24), `legs_in_stance` (2) and `estimated_state` ([q; v]).
    Outputs `swing_torque` (12) [N m], zero on stance legs, and `w_comp` (6, [tau; f] world
    about the pelvis origin): the wrench the stance leg must add to carry the held leg's weight
    (Sec. 4.4's W_comp for a leg at rest). Both are discrete state refreshed every `period` s.
    When a leg leaves stance its target blends from its posture at that moment to the lifted
    posture over lift_time (a smoothstep), so lift-off does not jerk the body.
    `plant`: the controller's own MultibodyPlant.
    """

    def __init__(self, plant, period: float, params: SwingHoldParams = SwingHoldParams()):
        super().__init__()
        self._params = params
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        self._pelvis = plant.GetBodyByName(PELVIS)
        iv = joint_velocity_indices(plant, self._pelvis.model_instance())
        self._leg_v = [iv[:6], iv[6:]]
        self._links = [[plant.GetJointByName(f"{side}_{j}").child_body() for j in LEG_JOINTS
                        if plant.GetJointByName(f"{side}_{j}").child_body().default_mass() > 0]
                       for side in SIDES]
        self._kp, self._kd = np.asarray(params.kp, dtype=float), np.asarray(params.kd, dtype=float)
        self._lifted = lifted_leg_posture(params.lift_knee)
        self.DeclareVectorInputPort("joint_state", 2 * NUM_JOINTS)
        self.DeclareVectorInputPort("legs_in_stance", 2)
        self.DeclareVectorInputPort("estimated_state", plant.num_multibody_states())
        # [torque (12), lift-off posture (12), lift-off time (2), swinging flag (2), w_comp (6)]
        self._xd = self.DeclareDiscreteState(np.zeros(34))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareVectorOutputPort("swing_torque", NUM_JOINTS,
                                     lambda c, o: o.SetFromVector(c.get_discrete_state(self._xd).value()[:12]),
                                     prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("w_comp", 6,
                                     lambda c, o: o.SetFromVector(c.get_discrete_state(self._xd).value()[28:34]),
                                     prerequisites_of_calc={self.xd_ticket()})

    def _update(self, context, discrete_state):
        x = context.get_discrete_state(self._xd).value().copy()
        joints = self.get_input_port(0).Eval(context)
        q, v = joints[:NUM_JOINTS], joints[NUM_JOINTS:]
        stance = self.get_input_port(1).Eval(context) > 0.5
        t = context.get_time()
        torque = np.zeros(NUM_JOINTS)
        w_comp = np.zeros(6)
        plant, ctx = self._plant, self._context
        if not stance.all():
            plant.SetPositionsAndVelocities(ctx, self.get_input_port(2).Eval(context))
            hold = -plant.CalcGravityGeneralizedForces(ctx)
            p_B = plant.EvalBodyPoseInWorld(ctx, self._pelvis).translation()
        for leg in range(2):
            sl = slice(6 * leg, 6 * leg + 6)
            if stance[leg]:
                x[26 + leg] = 0.0
                continue
            for body in self._links[leg]:
                f = np.array([0.0, 0.0, body.default_mass() * GRAVITY])
                p_com = plant.EvalBodyPoseInWorld(ctx, body).multiply(body.default_com())
                w_comp += np.concatenate([np.cross(p_com - p_B, f), f])
            if x[26 + leg] < 0.5:  # just lifted off
                x[26 + leg], x[24 + leg] = 1.0, t
                x[12 + 6 * leg:18 + 6 * leg] = q[sl]
            s = min(1.0, (t - x[24 + leg]) / max(self._params.lift_time, 1e-9))
            blend = s * s * (3 - 2 * s)
            target = (1 - blend) * x[12 + 6 * leg:18 + 6 * leg] + blend * self._lifted
            torque[sl] = self._kp * (target - q[sl]) - self._kd * v[sl] + hold[self._leg_v[leg]]
        x[:12] = torque
        x[28:34] = w_comp
        discrete_state.set_value(self._xd, x)
