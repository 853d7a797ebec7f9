"""Desired footstep calculator, balancing task (Sec. 4.3, 4.3.1, Fig. 7).

Eq. 1 puts the step a fixed length toward the ICP, recomputed for the first 0.1 s after the
ICP leaves the foot and then fixed; the location is then kept inside the 1-step capture
region by a margin (Sec. 4.3). The foot's orientation is the stance foot's, never adjusted.
"""

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.systems.framework import LeafSystem
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.ops import nearest_points

from m2v2.model import contact_reference_point_in_foot


def balancing_step(stance_ankle: np.ndarray, icp: np.ndarray, step_length: float) -> np.ndarray:
    """Eq. 1: r_step,init = r_ankle + l_step (r_ic - r_ankle) / |r_ic - r_ankle|, in x-y [m]."""
    d = np.asarray(icp, dtype=float) - np.asarray(stance_ankle, dtype=float)
    n = float(np.linalg.norm(d))
    if n < 1e-9:
        raise ValueError("the ICP is at the stance ankle: Eq. 1 has no direction")
    return np.asarray(stance_ankle, dtype=float) + step_length * d / n


def keep_in_region(point: np.ndarray, region: BaseGeometry, margin: float) -> np.ndarray:
    """Sec. 4.3: `point` itself if it lies at least `margin` [m] inside `region`, else the
    nearest point that does (or, if the region is thinner than 2 margins, the nearest point
    of the region). An empty region (nothing capturable) leaves the point as it is."""
    if region.is_empty:
        return np.asarray(point, dtype=float)
    inner = region.buffer(-margin) if margin > 0 else region
    target = inner if not inner.is_empty else region
    p = Point(point)
    if target.covers(p):
        return np.asarray(point, dtype=float)
    return np.array(nearest_points(target, p)[0].coords[0])


def reference_offset(yaw: float) -> np.ndarray:
    """World x-y offset from the ankle to the contact reference point of a level foot at yaw."""
    return (RotationMatrix.MakeZRotation(yaw).matrix() @ contact_reference_point_in_foot())[:2]


def no_cross_over_region(stance_reference: np.ndarray, yaw: float, swing_side: int,
                         min_width: float, size: float) -> Polygon:
    """Allowable CoP region that keeps the swing foot on its own side (Sec. 4.2: A avoids
    cross-over steps): the square of half-size `size` about the stance foot's reference point,
    cut to at least `min_width` [m] to the swing side (-y of the stance foot for a right swing
    leg, swing_side 1; +y for left, 0) in the stance foot's heading `yaw`."""
    R = RotationMatrix.MakeZRotation(yaw).matrix()[:2, :2]
    sign = 1.0 if swing_side == 0 else -1.0
    lo, hi = (min_width, size) if sign > 0 else (-size, -min_width)
    corners = np.array([[-size, lo], [size, lo], [size, hi], [-size, hi]])
    return Polygon(stance_reference + corners @ R.T)


@dataclass
class FootstepParams:
    """step_length [m]: Eq. 1's l_step; adjust_time [s]: how long after the ICP leaves the
    foot Eq. 1 keeps being recomputed (0.1 s in the paper); region_margin [m]: how far inside
    the capture region the step is kept; min_step_width [m]: the step's reference point keeps
    at least this far to the swing leg's side of the stance foot's (no cross-over steps, and
    room between the feet)."""

    step_length: float = 0.30
    adjust_time: float = 0.1
    region_margin: float = 0.03
    min_step_width: float = 0.15


class FootstepCalculator(LeafSystem):
    """Balancing footsteps (Sec. 4.3.1).

    Inputs: `feet` (abstract FeetState), `support_side` (1: 0 left, 1 right, -1 none),
      `icp` (2) [m], `capture_region` (abstract shapely geometry, for the contact reference
      point), `stepping` (1: > 0.5 once the state machine has started the step).
    Outputs: `step_target` (3: swing ankle x, y [m], yaw [rad]) and `guide_point` (2: the
      planned step's contact reference point, for the stance controller's guide line; NaN
      before a step is planned).
    State: the initial step r_step,init, when the ICP left the foot, the stance yaw.
    """

    def __init__(self, period: float, params: FootstepParams = FootstepParams()):
        super().__init__()
        self._params = params
        self.DeclareAbstractInputPort("feet", AbstractValue.Make(None))
        self.DeclareVectorInputPort("support_side", 1)
        self.DeclareVectorInputPort("icp", 2)
        self.DeclareAbstractInputPort("capture_region", AbstractValue.Make(Polygon()))
        self.DeclareVectorInputPort("stepping", 1)
        # [r_init x, y, t the ICP left the foot (NaN: not yet), yaw, step x, step y]
        self._xd = self.DeclareDiscreteState(np.array([math.nan, math.nan, math.nan, 0.0, math.nan, math.nan]))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        state_only = {self.xd_ticket()}
        self.DeclareVectorOutputPort("step_target", 3, lambda c, o: o.SetFromVector(
            self._target(c.get_discrete_state(self._xd).value())), prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("guide_point", 2, lambda c, o: o.SetFromVector(
            self._guide(c.get_discrete_state(self._xd).value())), prerequisites_of_calc=state_only)

    @staticmethod
    def _target(x):
        return np.array([x[4], x[5], x[3]])

    @staticmethod
    def _guide(x):
        return x[4:6] + reference_offset(x[3])

    def _update(self, context, discrete_state):
        p = self._params
        x = context.get_discrete_state(self._xd).value().copy()
        side = int(round(self.GetInputPort("support_side").Eval(context)[0]))
        stepping = self.GetInputPort("stepping").Eval(context)[0] > 0.5
        if side < 0 or not stepping:
            x[:] = [math.nan, math.nan, math.nan, 0.0, math.nan, math.nan]
            discrete_state.set_value(self._xd, x)
            return
        feet = self.GetInputPort("feet").Eval(context)
        t = context.get_time()
        icp = self.GetInputPort("icp").Eval(context)
        if math.isnan(x[2]):
            x[2] = t
            x[3] = RollPitchYaw(RotationMatrix(feet.rotation[side])).yaw_angle()
        ankle = feet.reference[side, :2] - reference_offset(x[3])
        if t - x[2] <= p.adjust_time or math.isnan(x[0]):
            x[0:2] = balancing_step(ankle, icp, p.step_length)
        # Keep the step's reference point inside the capture region (it is computed for it),
        # on the swing leg's own side of the stance foot.
        offset = reference_offset(x[3])
        own_side = no_cross_over_region(feet.reference[side, :2], x[3], 1 - side, p.min_step_width, 2.0)
        region = self.GetInputPort("capture_region").Eval(context).intersection(own_side)
        ref = keep_in_region(x[0:2] + offset, region, p.region_margin)
        x[4:6] = ref - offset
        discrete_state.set_value(self._xd, x)
