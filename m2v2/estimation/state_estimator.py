"""Floating-base and CoM state from the IMU estimate and leg kinematics (Sec. 4, Sec. 6.4).

Each foot in contact is assumed not to move: its contact reference point is anchored in the
world when it touches down, and the pelvis position (velocity) is that anchor minus (the
rate of) the pelvis-to-foot vector from the encoders and the estimated orientation. With
both feet down the two answers are averaged. The CoM and its velocity then come from the
controller's own MultibodyPlant at the estimated state.
"""


from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, ModelInstanceIndex
from pydrake.systems.framework import BasicVector, LeafSystem

from m2v2 import params as check
from m2v2.model import (FOOT_BODIES, NUM_JOINTS, PELVIS, Side, contact_reference_point_in_foot,
                        joint_position_indices, joint_velocity_indices)


@dataclass
class StateEstimatorParams:
    """velocity_cutoff [Hz]: first-order low-pass on the pelvis linear velocity (0: off). At
    25 Hz it takes the encoder-velocity noise in the ICP from ~5 to ~1.5 mm for a 6 ms lag,
    small beside the 0.31 s falling time constant.

    touchdown_settle_time [s], touchdown_blend_time [s]: a foot that has just touched down is
    still moving (it lands at a few dm/s and rolls flat): for the settle time it is re-anchored
    to wherever the other stance foot's estimate puts it and counts for nothing, then its
    weight ramps to that of the other feet over the blend time. Averaged in at once, a
    walking robot's landing foot put 0.3 m/s spikes into the CoM velocity and 10 cm into
    the ICP at every touchdown (BUILD_NOTES.md)."""

    velocity_cutoff: float = 25.0
    touchdown_settle_time: float = 0.03
    touchdown_blend_time: float = 0.05

    def validate(self, where: str = "estimator.state") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        check.nonnegative(where, "velocity_cutoff", self.velocity_cutoff)
        check.nonnegative(where, "touchdown_settle_time", self.touchdown_settle_time)
        check.nonnegative(where, "touchdown_blend_time", self.touchdown_blend_time)


def _layout(plant: MultibodyPlant) -> dict[str, slice]:
    """Slices of the estimator's discrete state: [q; v], CoM, CoM velocity, foot anchors,
    contact flags, contact start times [s] (the first three are its outputs)."""
    nq, nv = plant.num_positions(), plant.num_velocities()
    n = nq + nv
    return {"state": slice(0, n), "com": slice(n, n + 3), "com_velocity": slice(n + 3, n + 6),
            "anchors": slice(n + 6, n + 12), "contact": slice(n + 12, n + 14),
            "since": slice(n + 14, n + 16)}


class StateEstimator(LeafSystem):
    """Estimated plant state and CoM of M2V2, from what the real robot senses.

    Inputs:  `pelvis_orientation` (4, quaternion [w, x, y, z], world from pelvis),
             `pelvis_angular_velocity` (3, rad/s, world), `joint_state` (24: q rad, v rad/s,
             joint order m2v2.model.JOINT_NAMES), `feet_in_contact` (2: left, right; > 0.5 means
             in contact, e.g. from the state machine).
    Outputs: `estimated_state` (nq + nv, the plant's [q; v] layout), `com` (3, m, world),
             `com_velocity` (3, m/s, world). All are discrete state updated every `period` s.
    `initial_state` ([q; v]): the known starting configuration, which defines the world frame
    (where the feet are anchored) and is the output until the first update.
    """

    def __init__(self, plant: MultibodyPlant, instance: ModelInstanceIndex, period: float,
                 initial_state: np.ndarray,
                 params: StateEstimatorParams = StateEstimatorParams()):
        super().__init__()
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        self._dt = period
        self._alpha = (1.0 - np.exp(-2 * np.pi * params.velocity_cutoff * period)
                       if params.velocity_cutoff > 0 else 1.0)
        self._iq = joint_position_indices(plant, instance)
        self._iv = joint_velocity_indices(plant, instance)
        self._pelvis = plant.GetBodyByName(PELVIS, instance)
        self._feet = [plant.GetBodyByName(FOOT_BODIES[s], instance).body_frame() for s in Side]
        self._point = contact_reference_point_in_foot().reshape(3, 1)
        self._nq, self._nv = plant.num_positions(), plant.num_velocities()
        self._slices = _layout(plant)

        self.DeclareVectorInputPort("pelvis_orientation", 4)
        self.DeclareVectorInputPort("pelvis_angular_velocity", 3)
        self.DeclareVectorInputPort("joint_state", 2 * NUM_JOINTS)
        self.DeclareVectorInputPort("feet_in_contact", 2)
        x0 = np.zeros(self._slices["since"].stop)
        initial_state = np.asarray(initial_state, dtype=float)
        plant.SetPositionsAndVelocities(self._context, initial_state)
        x0[self._slices["state"]] = initial_state
        x0[self._slices["com"]] = plant.CalcCenterOfMassPositionInWorld(self._context)
        x0[self._slices["com_velocity"]] = plant.CalcCenterOfMassTranslationalVelocityInWorld(self._context)
        x0[self._slices["anchors"]] = np.array([
            plant.CalcPointsPositions(self._context, f, self._point, plant.world_frame())[:, 0]
            for f in self._feet]).reshape(6)
        x0[self._slices["contact"]] = 1.0
        x0[self._slices["since"]] = -np.inf       # standing since forever: both feet settled
        self._settle, self._blend = params.touchdown_settle_time, params.touchdown_blend_time
        self._state = self.DeclareDiscreteState(x0)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        for name, key in (("estimated_state", "state"), ("com", "com"),
                          ("com_velocity", "com_velocity")):
            sl = self._slices[key]
            self.DeclareVectorOutputPort(name, sl.stop - sl.start,
                                         lambda c, o, sl=sl: o.SetFromVector(
                                             c.get_discrete_state(self._state).value()[sl]),
                                         prerequisites_of_calc={self.xd_ticket()})

    def _update(self, context, discrete_state):
        s = self._slices
        x = context.get_discrete_state(self._state).value()
        quat = self.get_input_port(0).Eval(context)
        w_world = self.get_input_port(1).Eval(context)
        joints = self.get_input_port(2).Eval(context)
        contact = self.get_input_port(3).Eval(context) > 0.5
        anchors = x[s["anchors"]].reshape(2, 3).copy()
        previous_contact = x[s["contact"]] > 0.5
        previous_q = x[:self._nq]
        previous_v = x[self._nq:self._nq + self._nv]

        # Kinematics with the pelvis at the origin and not translating.
        q = np.zeros(self._nq)
        q[:4] = quat
        q[self._iq] = joints[:NUM_JOINTS]
        v = np.zeros(self._nv)
        v[:3] = w_world
        v[self._iv] = joints[NUM_JOINTS:]
        plant, ctx = self._plant, self._context
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        rel_p, rel_v = [], []
        for frame in self._feet:
            rel_p.append(plant.CalcPointsPositions(ctx, frame, self._point, plant.world_frame())[:, 0])
            J = plant.CalcJacobianTranslationalVelocity(ctx, JacobianWrtVariable.kV, frame, self._point,
                                                        plant.world_frame(), plant.world_frame())
            rel_v.append(J @ v)
        previous_pelvis = previous_q[4:7]
        t = context.get_time()
        since = x[s["since"]].copy()
        for i in range(2):
            if contact[i] and not previous_contact[i]:
                anchors[i] = previous_pelvis + rel_p[i]   # touchdown: the foot is here now
                since[i] = t
        # Each contact foot's weight: 0 while it settles, then ramping to 1.
        age = t - since - self._settle
        weight = np.where(contact, np.clip(age / max(self._blend, 1e-9), 0.0, 1.0), 0.0)
        if contact.any() and weight.sum() == 0:
            weight = contact.astype(float)                # every foot is new (after a flight)
        if contact.any():
            weight = weight / weight.sum()
            pelvis_p = sum(weight[i] * (anchors[i] - rel_p[i]) for i in range(2) if contact[i])
            pelvis_v_raw = sum(weight[i] * -rel_v[i] for i in range(2) if contact[i])
            for i in range(2):
                if contact[i] and age[i] < 0 and weight[i] == 0:
                    anchors[i] = pelvis_p + rel_p[i]      # settling: it goes where the pelvis says
        else:  # flight: coast on the last velocity
            pelvis_v_raw = previous_v[3:6]
            pelvis_p = previous_pelvis + pelvis_v_raw * self._dt
        pelvis_v = previous_v[3:6] + self._alpha * (pelvis_v_raw - previous_v[3:6])
        q[4:7] = pelvis_p
        v[3:6] = pelvis_v
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        out = np.empty_like(x)
        out[s["state"]] = np.concatenate([q, v])
        out[s["com"]] = plant.CalcCenterOfMassPositionInWorld(ctx)
        out[s["com_velocity"]] = plant.CalcCenterOfMassTranslationalVelocityInWorld(ctx)
        out[s["anchors"]] = anchors.reshape(6)
        out[s["contact"]] = contact
        out[s["since"]] = since
        discrete_state.set_value(self._state, out)
