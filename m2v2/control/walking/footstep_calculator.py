"""Desired footstep calculator, walking task (Sec. 4.3, 4.3.2, Fig. 7, Fig. 20).

At the start of each swing the initial step is planned from the command: length = gain x
desired walking speed, a constant width, yaw = the desired walking direction (height, pitch
and roll zero on flat ground). During the swing it is projected into the 1-step capture region
by a margin whenever it leaves the region or comes close to its edge; the orientation is never
adjusted. The guide point of Eq. 3 for the stance controller comes with it.
"""

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.containers import namedview
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from shapely.geometry import Polygon

from m2v2 import params as check
from m2v2.control.footsteps import keep_in_region, reference_offset
from m2v2.control.stones import MAX_SWITCH, keep_on_stones, region_on_stones
from m2v2.model import Side


def wrap_angle(a: float) -> float:
    """`a` wrapped to (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


@dataclass
class WalkingStepParams:
    """Sec. 4.3.2 and Eq. 3. step_time_gain [s]: initial step length = gain x desired speed
    (0.30 m steps at 0.35 m/s with 0.85 s: the step period we measured is about 0.9 s);
    max_step_length [m]; step_width [m]: between the two feet's contact reference points,
    constant; max_turn [rad]: the largest change of
    foot yaw from one step to the next (a turn is spread over several steps); region_margin
    [m]: how far inside the capture region the step is kept once it has to be moved;
    guide_kxx [s], guide_kxy [s]: Eq. 3's gains, the guide point is k_xx v ahead of and
    k_xy |v| inside the planned step's contact reference point."""

    step_time_gain: float = 0.85
    max_step_length: float = 0.40
    step_width: float = 0.20
    max_turn: float = 0.3
    region_margin: float = 0.03
    guide_kxx: float = 0.1
    guide_kxy: float = 0.1

    def validate(self, where: str = "footstep") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        check.nonnegative(where, "step_time_gain", self.step_time_gain)
        check.positive(where, "max_step_length", self.max_step_length)
        check.positive(where, "step_width", self.step_width)
        check.number(where, "max_turn", self.max_turn, lo=0.0, hi=math.pi / 2)
        check.nonnegative(where, "region_margin", self.region_margin)
        check.nonnegative(where, "guide_kxx", self.guide_kxx)
        check.nonnegative(where, "guide_kxy", self.guide_kxy)


def walking_step(stance_reference: np.ndarray, stance_yaw: float, swing_side: Side, speed: float,
                 heading: float, p: WalkingStepParams) -> tuple[np.ndarray, float]:
    """Sec. 4.3.2: the initial step, as (the swing foot's contact reference point (2,) [m],
    its yaw [rad]). The yaw turns toward `heading` by at most max_turn from the stance foot's;
    the step goes gain x speed forward and step_width to the swing side, in the frame halfway
    between the two feet's yaws (so a turn does not make the feet cross)."""
    yaw = stance_yaw + float(np.clip(wrap_angle(heading - stance_yaw), -p.max_turn, p.max_turn))
    mid = stance_yaw + 0.5 * wrap_angle(yaw - stance_yaw)
    length = min(p.step_time_gain * max(speed, 0.0), p.max_step_length)
    c, s = math.cos(mid), math.sin(mid)
    lateral = swing_side.sign * p.step_width
    offset = np.array([c * length - s * lateral, s * length + c * lateral])
    return np.asarray(stance_reference, dtype=float)[:2] + offset, wrap_angle(yaw)


def guide_point(step_reference: np.ndarray, step_yaw: float, swing_side: Side, speed: float,
                kxx: float, kxy: float) -> np.ndarray:
    """Eq. 3: the guide line's second point, dx = k_xx v ahead of and dy = k_xy |v| inside
    (toward the stance foot) the planned step's contact reference point, in its frame."""
    dx, dy = kxx * speed, -swing_side.sign * kxy * abs(speed)
    c, s = math.cos(step_yaw), math.sin(step_yaw)
    return np.asarray(step_reference, dtype=float)[:2] + np.array([c * dx - s * dy, s * dx + c * dy])


#: The walking footstep calculator's discrete state: the initial step's contact reference
#: point (x, y) [m] and yaw [rad] planned at swing start (NaN: none planned), the speed it
#: was planned for [m/s], and the current (adjusted) step's ankle target (x, y) [m].
WalkingStepState = namedview("WalkingStepState", ["init_x", "init_y", "yaw", "speed", "x", "y"])
_NO_STEP = (math.nan, math.nan, 0.0, 0.0, math.nan, math.nan)


class WalkingFootstepCalculator(LeafSystem):
    """Walking footsteps (Sec. 4.3.2).

    Inputs: `feet` (abstract FeetState), `support_side` (1: Side value of the stance leg, -1
      none), `stepping` (1: > 0.5 while a swing is under way: mid or terminal swing),
      `walking_command` (2: speed [m/s], heading [rad]), `capture_region` (abstract shapely
      geometry, already cut to the allowable CoP regions); optional `foothold_regions`
      (abstract list of shapely Polygons, the state machine's on stepping stones: where the
      step's contact reference point may go, the stones shrunk by the foot; unconnected on
      flat ground). With it, the initial step is moved onto the nearest foothold, and the
      step is kept in the capture region cut to the footholds (m2v2.control.stones).
    Outputs: `step_target` (3: swing ankle x, y [m], yaw [rad]; NaN when no step is planned),
      `guide_point` (2, Eq. 3 [m]; NaN when none), `planned_step` (3: the initial step's
      contact reference point x, y [m] and yaw [rad], before any adjustment).
    State: WalkingStepState.
    """

    def __init__(self, period: float, params: WalkingStepParams = WalkingStepParams()):
        super().__init__()
        params.validate()
        self._params = params
        self._feet = self.DeclareAbstractInputPort("feet", AbstractValue.Make(None))
        self._side = self.DeclareVectorInputPort("support_side", 1)
        self._stepping = self.DeclareVectorInputPort("stepping", 1)
        self._command = self.DeclareVectorInputPort("walking_command", 2)
        self._region = self.DeclareAbstractInputPort("capture_region", AbstractValue.Make(Polygon()))
        self._allowable = self.DeclareAbstractInputPort("foothold_regions", AbstractValue.Make([Polygon()]))
        self._xd = self.DeclareDiscreteState(np.array(_NO_STEP))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        state_only = {self.xd_ticket()}
        self.DeclareVectorOutputPort("step_target", 3, lambda c, o: o.SetFromVector(
            self._target(self._step(c))), prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("guide_point", 2, lambda c, o: o.SetFromVector(
            self._guide(c)), prerequisites_of_calc={self.xd_ticket(), self._side.ticket()})
        self.DeclareVectorOutputPort("planned_step", 3, lambda c, o: o.SetFromVector(
            np.array([self._step(c).init_x, self._step(c).init_y, self._step(c).yaw])),
            prerequisites_of_calc=state_only)

    def _step(self, context) -> WalkingStepState:
        return WalkingStepState(context.get_discrete_state(self._xd).value())

    @staticmethod
    def _target(x: WalkingStepState) -> np.ndarray:
        return np.array([x.x, x.y, x.yaw])

    def _guide(self, context) -> np.ndarray:
        x = self._step(context)
        side = int(round(self._side.Eval(context)[0]))
        if math.isnan(x.x) or side < 0:
            return np.full(2, math.nan)
        reference = np.array([x.x, x.y]) + reference_offset(x.yaw)
        return guide_point(reference, x.yaw, Side(side).other, x.speed, self._params.guide_kxx,
                           self._params.guide_kxy)

    def _update(self, context, discrete_state):
        p = self._params
        side = int(round(self._side.Eval(context)[0]))
        if side < 0 or self._stepping.Eval(context)[0] <= 0.5:
            discrete_state.set_value(self._xd, np.array(_NO_STEP))
            return
        stance = Side(side)
        x = WalkingStepState(context.get_discrete_state(self._xd).value().copy())
        if math.isnan(x.init_x):
            feet = self._feet.Eval(context)
            speed, heading = self._command.Eval(context)
            R = feet.rotation[stance]
            stance_yaw = math.atan2(R[1, 0], R[0, 0])
            ref, x.yaw = walking_step(feet.reference[stance, :2], stance_yaw, stance.other, speed,
                                      heading, p)
            if self._allowable.HasValue(context):
                ref = keep_on_stones(ref, self._allowable.Eval(context), p.region_margin)
            x.init_x, x.init_y, x.speed = ref[0], ref[1], max(speed, 0.0)
        if self._allowable.HasValue(context):
            self._update_on_stones(context, x, discrete_state)
            return
        # Fig. 20: moved only when the initial step leaves the capture region or nears its edge.
        region = self._region.Eval(context)
        if region.is_empty and not math.isnan(x.x):
            # Nothing is capturable in one step just now (after a push the region can vanish
            # for a few ticks while the stance foot rolls): hold the step where the region last
            # put it. Falling back to the initial step instead threw a pushed step back to
            # the undisturbed plan, 15 cm from where it was going (walk_push.yaml).
            discrete_state.set_value(self._xd, x[:])
            return
        ref = keep_in_region(np.array([x.init_x, x.init_y]), region, p.region_margin)
        x.x, x.y = ref - reference_offset(x.yaw)
        discrete_state.set_value(self._xd, x[:])

    def _update_on_stones(self, context, x: WalkingStepState, discrete_state):
        # Fig. 20 on stepping stones: the step is kept in the capture region cut to the
        # footholds, on the
        # piece nearest the initial step (which is already on a foothold). Nothing both
        # capturable and on a stone near it: hold the step where it was (as on flat ground).
        pieces = region_on_stones(self._region.Eval(context), self._allowable.Eval(context))
        init = np.array([x.init_x, x.init_y])
        ref = keep_on_stones(init, pieces, self._params.region_margin, MAX_SWITCH) if pieces else None
        if ref is None and math.isnan(x.x):
            ref = init
        if ref is not None:
            x.x, x.y = ref - reference_offset(x.yaw)
        discrete_state.set_value(self._xd, x[:])
