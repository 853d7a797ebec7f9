"""Desired footstep calculator, balancing task (Sec. 4.3, 4.3.1, Fig. 7).

Eq. 1 puts the step a fixed length toward the ICP, recomputed for the first 0.1 s after the
ICP leaves the foot and then fixed; the location is then kept inside the 1-step capture
region by a margin (Sec. 4.3). The foot's orientation is the stance foot's, never adjusted.
When the 1-step region on the swing leg's own side is empty (a push toward the stance side),
the step is a short one into the 2-step region instead (step_choice), and flagged so the
state machine has the other leg take the second step.
"""

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.containers import namedview
from pydrake.common.value import AbstractValue
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.systems.framework import LeafSystem
from shapely.geometry import Polygon

from m2v2 import params as check
from m2v2.capturability.capture_region import CaptureRegionParams
from m2v2.capturability.geometry import disk
from m2v2.control.balance.step_choice import StepCapturability, short_step_region
from m2v2.control.footsteps import (
    keep_in_region,
    kept_on_own_side,
    no_cross_over_region,
    on_own_side,
    reference_offset,
)
from m2v2.model import SOLE_HALF_WIDTH, Side


def balancing_step(stance_ankle: np.ndarray, icp: np.ndarray, step_length: float) -> np.ndarray:
    """Eq. 1: r_step,init = r_ankle + l_step (r_ic - r_ankle) / |r_ic - r_ankle|, in x-y [m]."""
    d = np.asarray(icp, dtype=float) - np.asarray(stance_ankle, dtype=float)
    n = float(np.linalg.norm(d))
    if n < 1e-9:
        raise ValueError("the ICP is at the stance ankle: Eq. 1 has no direction")
    return np.asarray(stance_ankle, dtype=float) + step_length * d / n


@dataclass
class FootstepParams:
    """step_length [m]: Eq. 1's l_step; adjust_time [s]: how long after the ICP leaves the
    foot Eq. 1 keeps being recomputed (0.1 s in the paper); region_margin [m]: how far inside
    the capture region the step is kept; short_step_width [m]: how far to its own side of the
    stance foot's reference point a short step's reference point lands at least (the first
    of two steps, step_choice; no region margin): the soles' width (2 x 0.055 m) plus 2 cm,
    so the second step starts as near the ICP as the feet allow."""

    step_length: float = 0.30
    adjust_time: float = 0.1
    region_margin: float = 0.03
    short_step_width: float = 0.13

    def validate(self, where: str = "footstep") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        check.positive(where, "step_length", self.step_length)
        check.nonnegative(where, "adjust_time", self.adjust_time)
        check.nonnegative(where, "region_margin", self.region_margin)
        check.number(where, "short_step_width", self.short_step_width, lo=2.0 * SOLE_HALF_WIDTH)


#: The footstep calculator's discrete state: the initial step r_step,init (x, y) [m], when the
#: ICP left the foot [s] (NaN: not yet), the stance foot's yaw then [rad], the current step
#: (x, y) [m] (the swing ankle's target), and 1.0 if it is the short first of two steps.
StepState = namedview("StepState", ["init_x", "init_y", "since", "yaw", "x", "y", "short"])
_NO_STEP = (math.nan, math.nan, math.nan, 0.0, math.nan, math.nan, 0.0)


class FootstepCalculator(LeafSystem):
    """Balancing footsteps (Sec. 4.3.1).

    Inputs: `feet` (abstract FeetState), `support_side` (1: Side value, -1 none),
      `icp` (2) [m], `capture_region` (abstract shapely geometry, for the contact reference
      point), `stepping` (1: > 0.5 once the state machine has started the step).
      `time_to_step` (1) [s]: t_s,min - t, read only for a short step (may stay unconnected
      when `capturability` is None); `short_step_allowed` (1: > 0.5 if this step may be the
      short first of two; unconnected: allowed).
    min_step_width [m]: the step's reference point keeps at least this far to the swing
      leg's side of the stance foot's (BalanceTaskParams.min_step_width).
    capturability: the 3D-LIPM numbers for the 2-step region; None: never a short step (the
      1-step rule alone, an empty region leaving Eq. 1's point).
    Outputs: `step_target` (3: swing ankle x, y [m], yaw [rad]) and `guide_point` (2: the
      planned step's contact reference point, for the stance controller's guide line; NaN
      before a step is planned); `short_step` (1: 1.0 while the step is the short first of
      two).
    State: StepState.
    """

    def __init__(self, period: float, params: FootstepParams = FootstepParams(), min_step_width: float = 0.15,
                 capturability: StepCapturability | None = None):
        super().__init__()
        params.validate()
        self._params = params
        self._min_width = min_step_width
        self._capturability = capturability
        # The farthest a step may go: the capture region's l_max.
        self._reach = CaptureRegionParams().l_max if capturability is None else capturability.l_max
        self._feet = self.DeclareAbstractInputPort("feet", AbstractValue.Make(None))
        self._side = self.DeclareVectorInputPort("support_side", 1)
        self._icp = self.DeclareVectorInputPort("icp", 2)
        self._region = self.DeclareAbstractInputPort("capture_region", AbstractValue.Make(Polygon()))
        self._stepping = self.DeclareVectorInputPort("stepping", 1)
        self._time_to_step = self.DeclareVectorInputPort("time_to_step", 1)
        self._allowed = self.DeclareVectorInputPort("short_step_allowed", 1)
        self._xd = self.DeclareDiscreteState(np.array(_NO_STEP))
        # The outputs follow from the state alone: kept as discrete state of their own,
        # written with it by the update, and read through state output ports (no Python
        # runs when the stance controller reads the guide point every tick, or the logger).
        derived = self._derived(StepState(np.array(_NO_STEP)))
        self._outputs = {name: self.DeclareDiscreteState(value) for name, value in derived.items()}
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        for name in derived:
            self.DeclareStateOutputPort(name, self._outputs[name])
        self._target_index, self._guide_index, self._short_index = (
            self._outputs[name] for name in ("step_target", "guide_point", "short_step"))

    def _toward_stance_side(self, feet, side: Side, yaw: float, context) -> bool:
        """Whether the ICP is out past the stance foot's outer edge (away from the swing leg)."""
        outward = side.sign * np.array([-math.sin(yaw), math.cos(yaw)])
        return float((self._icp.Eval(context) - feet.reference[side, :2]) @ outward) > SOLE_HALF_WIDTH

    def _short_allowed(self, context) -> bool:
        return not self._allowed.HasValue(context) or self._allowed.Eval(context)[0] > 0.5

    def _step(self, context) -> StepState:
        return StepState(context.get_discrete_state(self._xd).value())

    @staticmethod
    def _derived(x: StepState) -> dict[str, np.ndarray]:
        """The outputs for state x: step_target, guide_point, short_step."""
        return {"step_target": np.array([x.x, x.y, x.yaw]),
                "guide_point": np.array([x.x, x.y]) + reference_offset(x.yaw),
                "short_step": np.array([x.short])}

    def _set(self, discrete_state, x) -> None:
        """Writes the state x and _derived(x), from one read of x's numbers (the same values
        as through the named view's fields, without their per-field lookups)."""
        v = x[:]
        discrete_state.set_value(self._xd, v)
        xx, xy, yaw = v[4], v[5], v[3]
        discrete_state.set_value(self._target_index, np.array([xx, xy, yaw]))
        discrete_state.set_value(self._guide_index, np.array([xx, xy]) + reference_offset(yaw))
        discrete_state.set_value(self._short_index, np.array([v[6]]))

    def _update(self, context, discrete_state):
        p = self._params
        x = StepState(context.get_discrete_state(self._xd).value().copy())
        side = int(round(self._side.Eval(context)[0]))
        if side < 0 or self._stepping.Eval(context)[0] <= 0.5:
            if not math.isnan(x.since):   # (the outputs of no step are already there)
                self._set(discrete_state, StepState(np.array(_NO_STEP)))
            return
        side = Side(side)
        feet = self._feet.Eval(context)
        t = context.get_time()
        if math.isnan(x.since):
            x.since = t
            x.yaw = RollPitchYaw(RotationMatrix(feet.rotation[side])).yaw_angle()
        # (the fields read once: the same numbers as x.since and x.yaw at each use)
        yaw, adjusting = x.yaw, t - x.since <= p.adjust_time
        stance_ref = feet.reference[side, :2]
        offset = reference_offset(yaw)
        ankle = stance_ref - offset
        if adjusting or math.isnan(x.init_x):
            x.init_x, x.init_y = balancing_step(ankle, self._icp.Eval(context), p.step_length)
        # Keep the step's reference point inside the capture region (it is computed for it),
        # on the swing leg's own side: the region is the allowable CoP region offset by r_max,
        # which reaches back toward the stance foot, so it is cut to the step's own rule.
        aim = np.array([x.init_x, x.init_y]) + offset
        captured = self._region.Eval(context)
        if x.short > 0.5:
            region = None   # (a short step goes into its own region, below: the cut is not needed)
        elif kept_on_own_side(aim, captured, stance_ref, yaw, side.other, self._min_width, p.region_margin):
            # The aim well inside both the region and the swing side: the cut is not empty and
            # keeps it where it is (what the rest of this update then finds), without GEOS's
            # intersection.
            x.x, x.y = aim - offset
            self._set(discrete_state, x)
            return
        else:
            region = on_own_side(captured, stance_ref, yaw, side.other, self._min_width)
        c = self._capturability
        if (c is not None and region is not None and region.is_empty and adjusting
                and self._short_allowed(context) and self._toward_stance_side(feet, side, yaw, context)):
            # Nothing to catch in one step on this side as the step is planned, the ICP out
            # past the stance foot's outer edge (a push toward the stance side): the first of two.
            # Decided only while Eq. 1 is still being recomputed: later in the swing,
            # retargeting a step under way onto a short one pulled a 27 N s forward step in
            # by 14 cm and it fell where Eq. 1's step held. And only toward the stance side:
            # sideways toward the lifted leg the region can be empty for a tick as the step
            # starts, and a short step there (30 N s) fell where the one step recovers.
            x.short = 1.0
        margin = p.region_margin
        if x.short > 0.5:
            # The short step: into the 2-step region, as near the ICP as it reaches (the
            # stance for the second step), as close beside the stance foot as the soles
            # allow; it stays a short step once decided.
            near = no_cross_over_region(feet.reference[side, :2], x.yaw, side.other, p.short_step_width, 2.0)
            region = short_step_region(feet.polygons[side], feet.reference[side, :2], self._icp.Eval(context),
                                       near, float(self._time_to_step.Eval(context)[0]), c)
            aim, margin = np.asarray(self._icp.Eval(context), dtype=float), 0.0
        elif region.is_empty:
            # Nothing capturable in one step: Eq. 1's point as it is (the paper's), except
            # that the swing foot never crosses the stance foot's line -- the soles' width
            # to its own side at least (Eq. 1's point toward an ICP past the stance foot's
            # outer edge lies across it, and the swing leg would pass through the stance leg).
            region = no_cross_over_region(feet.reference[side, :2], x.yaw, side.other, 2.0 * SOLE_HALF_WIDTH,
                                          2.0).intersection(disk(feet.reference[side, :2], self._reach, quad_segs=8))
            margin = 0.0
            if not self._short_allowed(context):
                # The second of two steps: as far toward the ICP as the leg reaches (Eq. 1's
                # 0.3 m fell short of an ICP already 0.2 m out when it began).
                aim = np.asarray(self._icp.Eval(context), dtype=float)
        ref = keep_in_region(aim, region, margin)
        x.x, x.y = ref - offset
        self._set(discrete_state, x)
