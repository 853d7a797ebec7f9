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
from shapely.geometry import Point, Polygon
from shapely.ops import nearest_points

from m2v2 import params as check
from m2v2.angles import wrap_angle, yaw_of
from m2v2.control.footsteps import keep_in_region, kept_on_own_side, on_own_side, reference_offset
from m2v2.control.stones import (
    MAX_SWITCH,
    MIN_AREA,
    StoneRegions,
    footholds_for_step,
    keep_on_stones,
    region_on_stones,
)
from m2v2.model import Side


@dataclass
class WalkingStepParams:
    """Sec. 4.3.2 and Eq. 3. step_time_gain [s]: initial step length = gain x desired speed
    (0.30 m steps at 0.35 m/s with 0.85 s: the step period we measured is about 0.9 s);
    max_step_length [m]; step_width [m]: between the two feet's contact reference points,
    constant; max_turn [rad]: the largest change of
    foot yaw from one step to the next (a turn is spread over several steps); region_margin
    [m]: how far inside the capture region the step is kept once it has to be moved;
    guide_kxx [s], guide_kxy [s]: Eq. 3's gains, the guide point is k_xx v ahead of and
    k_xy |v| inside the planned step's contact reference point;
    recovery_speed_scale [-]: once the capture region has moved the step by more than
    moved_threshold [m] in a swing, the rest of that swing runs this many times faster (the
    swing controller's `speed_scale`): the region is computed for a step that lands as soon as
    it can (WalkingStateMachine's time_to_step), the undisturbed swing takes 0.7 s;
    commit_distance [m]: a step is no longer moved once the swing foot is this close to it
    (the swing cannot follow a late change: a moved step's fast swing hovered over a target
    that wandered, and a late 2 cm change at the end of an undisturbed swing made it a
    recovery step);
    recovery_overshoot [m]: a moved step aims this far beyond the ICP predicted for its
    landing, away from the stance foot (the landing comes later than the soonest, and an ICP
    at the new foot's centre was already past its shrunk edge once the CoP was there);
    max_recovery_step [m]: while nothing is capturable in one step, the step goes toward the
    ICP, at most this far from the stance foot's reference point;
    recovery_intercept: a recovery step's ICP prediction is for the soonest landing on the
    step it aims at (intercept_time: where the swing foot, at the recovery acceleration, meets
    the ICP's prediction), not for the capture region's time to step, which is the soonest
    landing on the step as it was: moving the step forward lengthened that time, which moved
    the prediction and the step further forward, and a step moved 20 cm landed 18 cm ahead of
    the ICP (False, the default: the region's time);
    max_travel_after_recovery [m]: the step after a recovery step (the `after_recovery`
    input) is planned from where the swing foot is: shortened so that the swing foot travels
    no more than this along the walking direction (an undisturbed swing travels two step
    lengths, 0.7 m; 0, the default: not limited, the paper's). Planned from the stance foot
    alone it began 0.85 m behind its target, and the desired ICP ran 0.35 m ahead of the
    stance foot while the swing foot was still behind it (BUILD_NOTES.md, "Push recovery
    while walking");
    disturbance_time [s]: the two recovery triggers (the step moved by more than
    moved_threshold, the region empty) must hold this long without a break before the step
    becomes a recovery step or goes toward the ICP: on the continuous plant the estimate's
    touchdown transient (the ICP estimate 8 cm off for 20 ms) and its noise emptied the
    nearly empty end-of-swing region for 1-15 ms at a time in undisturbed walking, and
    answering those as pushes felled the walk; after a push the region stays empty or the
    step moved for 100-300 ms (BUILD_NOTES.md, "Walking on flat ground");
    stone_step_width [m]: on stepping stones, when the no-cross-over cut (min_step_width)
    leaves nothing of the next stone's foothold, the step may come this close to the stance
    foot (reference point to reference point, across the walking direction) on that stone
    instead: the sole is 0.11 m wide, so 0.12 m leaves 1 cm between the soles. Without it the
    step went to the nearest foothold left, the stone the swing foot had come from, behind
    the stance foot (course 103: a fall, BUILD_NOTES.md "Stepping stones"). At or above
    min_step_width: off.
    max_landing_lead [m]: an unmoved step's contact reference point is kept no more than this
    ahead, along the stance foot's heading, of the farthest the ICP can get by the landing
    (landing_lead_limit: the CoP on the stance sole's heel line, cop_inset inside it, for the
    capture region's time to step); a longer step is shortened to it, never to behind the
    stance foot. The capture region holds every ICP from the soonest landing on, so after a
    backward push it kept the undisturbed step, which landed on its own time 0.35 m ahead of
    the ICP, and the loading lifted the rear foot with the ICP behind the new heel
    (BUILD_NOTES.md, "A step the landing can reach"). Undisturbed and in the paper's pushed
    run the lead is at most +0.02 m, so 0.05 leaves those steps alone; 0: off (the paper's)."""

    step_time_gain: float = 0.85
    max_step_length: float = 0.40
    step_width: float = 0.20
    max_turn: float = 0.3
    region_margin: float = 0.03
    guide_kxx: float = 0.1
    guide_kxy: float = 0.1
    recovery_speed_scale: float = 2.0
    moved_threshold: float = 0.05
    commit_distance: float = 0.10
    recovery_overshoot: float = 0.04
    max_recovery_step: float = 0.55
    recovery_intercept: bool = False
    max_travel_after_recovery: float = 0.0
    disturbance_time: float = 0.03
    stone_step_width: float = 0.12
    max_landing_lead: float = 0.05

    def validate(self, where: str = "footstep") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        check.nonnegative(where, "step_time_gain", self.step_time_gain)
        check.positive(where, "max_step_length", self.max_step_length)
        check.positive(where, "step_width", self.step_width)
        check.number(where, "max_turn", self.max_turn, lo=0.0, hi=math.pi / 2)
        check.nonnegative(where, "region_margin", self.region_margin)
        check.nonnegative(where, "guide_kxx", self.guide_kxx)
        check.nonnegative(where, "guide_kxy", self.guide_kxy)
        check.number(where, "recovery_speed_scale", self.recovery_speed_scale, lo=1.0)
        check.nonnegative(where, "moved_threshold", self.moved_threshold)
        check.nonnegative(where, "commit_distance", self.commit_distance)
        check.nonnegative(where, "recovery_overshoot", self.recovery_overshoot)
        check.positive(where, "max_recovery_step", self.max_recovery_step)
        if not isinstance(self.recovery_intercept, bool):
            raise ValueError(f"{where}.recovery_intercept: expected true or false, got {self.recovery_intercept!r}")
        check.nonnegative(where, "max_travel_after_recovery", self.max_travel_after_recovery)
        check.nonnegative(where, "disturbance_time", self.disturbance_time)
        check.nonnegative(where, "stone_step_width", self.stone_step_width)
        check.nonnegative(where, "max_landing_lead", self.max_landing_lead)


def walking_step(stance_reference: np.ndarray, stance_yaw: float, swing_side: Side, speed: float,
                 heading: float, p: WalkingStepParams,
                 swing_reference: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """Sec. 4.3.2: the initial step, as (the swing foot's contact reference point (2,) [m],
    its yaw [rad]). The yaw turns toward `heading` by at most max_turn from the stance foot's;
    the step goes gain x speed forward and step_width to the swing side, in the frame halfway
    between the two feet's yaws (so a turn does not make the feet cross). With
    `swing_reference` (the swing foot's contact reference point (2,) [m]; the step after a
    recovery step), the step is shortened so that the swing foot travels at most
    max_travel_after_recovery forward, and no shorter than beside the stance foot."""
    yaw = stance_yaw + float(np.clip(wrap_angle(heading - stance_yaw), -p.max_turn, p.max_turn))
    mid = stance_yaw + 0.5 * wrap_angle(yaw - stance_yaw)
    length = min(p.step_time_gain * max(speed, 0.0), p.max_step_length)
    c, s = math.cos(mid), math.sin(mid)
    if swing_reference is not None and p.max_travel_after_recovery > 0.0:
        behind = float(c * (stance_reference[0] - swing_reference[0]) + s * (stance_reference[1] - swing_reference[1]))
        length = min(length, max(p.max_travel_after_recovery - behind, 0.0))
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
#: was planned for [m/s], the current (adjusted) step's ankle target (x, y) [m], and whether
#: the capture region has moved it in this swing (1: the recovery swing's speed), and since
#: when [s] the region has been empty and the step moved beyond moved_threshold without a
#: break (NaN: not now), and on stepping stones whether the step is placed on the footholds
#: cut at stone_step_width instead of min_step_width (1: the next stone had nothing left).
WalkingStepState = namedview("WalkingStepState", ["init_x", "init_y", "yaw", "speed", "x", "y", "moved",
                                                  "empty_since", "moved_since", "narrow"])
_NO_STEP = (math.nan, math.nan, 0.0, 0.0, math.nan, math.nan, 0.0, math.nan, math.nan, 0.0)


def ahead_of_stance(pieces: list[Polygon], stance_reference: np.ndarray, heading: float) -> list[Polygon]:
    """The foothold pieces not wholly behind the stance foot's reference point (2,) [m] along
    the walking direction `heading` [rad]: a step never goes back past the stance foot (the
    stone the swing foot has just left is such a piece)."""
    c, s = math.cos(heading), math.sin(heading)
    here = c * float(stance_reference[0]) + s * float(stance_reference[1])
    return [q for q in pieces if max(c * x + s * y for x, y in q.exterior.coords) >= here]


def step_pieces(nominal: np.ndarray, wide: list[Polygon], narrow: list[Polygon]) -> tuple[list[Polygon], bool]:
    """The foothold pieces a step on the stones is placed on, and whether they are the narrow
    ones: `wide` (the footholds cut at min_step_width), unless the piece of `narrow` (the
    same footholds cut at the smaller stone_step_width, a superset) nearest the `nominal`
    step (2,) [m] -- the next stone -- keeps nothing of `wide`: the min_step_width cut
    emptied that stone, and the step goes to its narrow piece rather than to another stone."""
    if not narrow:
        return wide, False
    p = Point(float(nominal[0]), float(nominal[1]))
    nearest = min(narrow, key=p.distance)
    if any(w.intersection(nearest).area > MIN_AREA for w in wide):
        return wide, False
    return narrow, True


def held_for(since: float, condition: bool, t: float, duration: float) -> tuple[float, bool]:
    """A condition that must hold `duration` [s] without a break: returns (when it began
    holding [s], NaN once it does not hold; whether it has held `duration` by time `t` [s])."""
    if not condition:
        return math.nan, False
    since = t if math.isnan(since) else since
    return since, t - since >= duration - 1e-9


def toward_icp(icp: np.ndarray, stance_reference: np.ndarray, stance_yaw: float, swing_side: Side,
               min_width: float, max_length: float) -> np.ndarray:
    """A step's contact reference point (2,) [m] when no step is capturable: the ICP (2,),
    kept at least `min_width` [m] to the swing side of the stance foot's reference point (in
    its heading `stance_yaw`, no cross-over) and at most `max_length` [m] from it. The foot
    then lands as near as it can to where the ICP is going; holding the last capturable
    target instead left the foot 0.3 m short of the ICP after a sideways push."""
    c, s = math.cos(stance_yaw), math.sin(stance_yaw)
    d = np.asarray(icp, dtype=float)[:2] - np.asarray(stance_reference, dtype=float)[:2]
    ahead, left = c * d[0] + s * d[1], -s * d[0] + c * d[1]
    lateral = swing_side.sign * max(swing_side.sign * left, min_width)
    n = math.hypot(ahead, lateral)
    if n > max_length:
        ahead, lateral = ahead * max_length / n, lateral * max_length / n
        if swing_side.sign * lateral < min_width:   # keep the width, shorten the reach ahead
            lateral = swing_side.sign * min_width
            ahead = math.copysign(math.sqrt(max(max_length ** 2 - min_width ** 2, 0.0)), ahead)
    return np.asarray(stance_reference, dtype=float)[:2] + np.array([c * ahead - s * lateral, s * ahead + c * lateral])


def predicted_icp(icp: np.ndarray, stance_sole: Polygon, omega0: float, time_to_step: float,
                  overshoot: float = 0.0) -> np.ndarray:
    """The ICP (2,) [m] `time_to_step` [s] from now, with the CoP at the point of the stance
    sole (Polygon) nearest to it (the stance controller's CoP for an ICP outside the foot):
    r_cop + (icp - r_cop) exp(omega0 t) (3D-LIPM), moved `overshoot` [m] further along
    icp - r_cop."""
    cop, d, ahead = icp_prediction_terms(icp, stance_sole, overshoot)
    return cop + d * math.exp(omega0 * max(time_to_step, 0.0)) + ahead


def icp_prediction_terms(icp: np.ndarray, stance_sole: Polygon, overshoot: float = 0.0
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """predicted_icp's terms, which do not depend on the time: (r_cop, icp - r_cop, the
    overshoot along it), each (2,) [m]; the ICP t from now is r_cop + d exp(omega0 t) + ahead."""
    p = np.asarray(icp, dtype=float)[:2]
    cop = np.array(nearest_points(stance_sole, Point(p))[0].coords[0])
    d = p - cop
    n = math.hypot(float(d[0]), float(d[1]))
    ahead = d * (overshoot / n) if n > 1e-9 else np.zeros(2)
    return cop, d, ahead


def landing_time(swing_reference: np.ndarray, swing_velocity: np.ndarray, step_reference: np.ndarray,
                 acceleration: float) -> float:
    """The soonest [s] the swing foot (contact reference point (2,) [m], its velocity (2,)
    [m/s]) can come to rest on `step_reference` (2,) [m] at `acceleration` [m/s^2]: the
    bang-bang time along the line to it from the velocity along it, (-v + 2 sqrt(v^2 / 2 +
    a d)) / a, plus |v across| / a to take out the velocity across."""
    gx, gy = float(step_reference[0] - swing_reference[0]), float(step_reference[1] - swing_reference[1])
    d = math.hypot(gx, gy)
    vx, vy = float(swing_velocity[0]), float(swing_velocity[1])
    if d < 1e-9:
        return math.hypot(vx, vy) / acceleration
    along = (vx * gx + vy * gy) / d
    across = abs(vx * gy - vy * gx) / d
    return (-along + 2.0 * math.sqrt(0.5 * along * along + acceleration * d)) / acceleration + across / acceleration


#: intercept_time's search: its step [s] and the latest landing it considers [s].
INTERCEPT_STEP = 0.01
INTERCEPT_HORIZON = 1.0


def intercept_time(place, swing_reference: np.ndarray, swing_velocity: np.ndarray, acceleration: float,
                   horizon: float = INTERCEPT_HORIZON, step: float = INTERCEPT_STEP) -> float | None:
    """The soonest landing time T [s] at which the swing foot (contact reference point (2,)
    [m], velocity (2,) [m/s]) at `acceleration` [m/s^2] can come to rest on `place(T)` (the
    step's contact reference point (2,) [m] aimed at the ICP predicted for a landing T from
    now): the first T on a `step` grid up to `horizon` with landing_time(...) <= T, or None
    if there is none (the ICP runs away faster than the foot can follow)."""
    n = int(round(horizon / step))
    for i in range(n + 1):
        T = i * step
        if landing_time(swing_reference, swing_velocity, place(T), acceleration) <= T:
            return T
    return None


def step_was_moved(initial_reference: np.ndarray, adjusted_reference: np.ndarray, threshold: float) -> bool:
    """Whether the capture region moved the step (contact reference points (2,) [m]) by more
    than `threshold` [m] from the one planned at swing start."""
    d = np.asarray(adjusted_reference, dtype=float) - np.asarray(initial_reference, dtype=float)
    return math.hypot(float(d[0]), float(d[1])) > threshold


def landing_lead(step_reference: np.ndarray, icp: np.ndarray, sole_corners, stance_yaw: float, omega0: float,
                 time_to_step: float, cop_inset: float) -> float:
    """How far [m] the step's contact reference point (2,) [m] lies ahead, along the stance
    foot's heading `stance_yaw` [rad], of the farthest the ICP (2,) [m] can get along it by
    the landing, `time_to_step` [s] from now: with the CoP held on the stance sole's heel line
    (`sole_corners`: the sole's corners, (x, y) [m] each), `cop_inset` [m] inside it,
    s = s_cop + (s_icp - s_cop) exp(omega0 T) (3D-LIPM). Negative: the ICP can get past it."""
    along, reach = _along_and_reach(step_reference, icp, sole_corners, stance_yaw, omega0, time_to_step, cop_inset)
    return along - reach


def _along_and_reach(step_reference, icp, sole_corners, stance_yaw: float, omega0: float, time_to_step: float,
                     cop_inset: float) -> tuple[float, float]:
    # landing_lead's two terms along the heading: the step's, and the farthest the ICP gets.
    c, s = math.cos(stance_yaw), math.sin(stance_yaw)
    heel = min(c * float(x) + s * float(y) for x, y in sole_corners) + cop_inset
    here = c * float(icp[0]) + s * float(icp[1])
    reach = heel + (here - heel) * math.exp(min(50.0, omega0 * max(time_to_step, 0.0)))
    return c * float(step_reference[0]) + s * float(step_reference[1]), reach


def landing_lead_limit(step_reference: np.ndarray, icp: np.ndarray, sole_corners, stance_reference: np.ndarray,
                       stance_yaw: float, omega0: float, time_to_step: float, cop_inset: float,
                       max_lead: float) -> np.ndarray:
    """The step's contact reference point (2,) [m], moved back along the stance foot's
    heading `stance_yaw` [rad] until its landing_lead is at most `max_lead` [m]. Never moved
    to behind `stance_reference` (the stance foot's contact reference point (2,) [m]) along
    the heading, and never forward: a step already within the lead is returned as it is."""
    sx, sy = float(step_reference[0]), float(step_reference[1])
    along, reach = _along_and_reach(step_reference, icp, sole_corners, stance_yaw, omega0, time_to_step, cop_inset)
    excess = along - (reach + max_lead)
    if not excess > 0.0:
        return np.array((sx, sy))
    c, s = math.cos(stance_yaw), math.sin(stance_yaw)
    stance_along = c * float(stance_reference[0]) + s * float(stance_reference[1])
    back = min(excess, max(along - stance_along, 0.0))
    return np.array((sx - back * c, sy - back * s))


class WalkingFootstepCalculator(LeafSystem):
    """Walking footsteps (Sec. 4.3.2).

    Inputs: `feet` (abstract FeetState), `support_side` (1: Side value of the stance leg, -1
      none), `stepping` (1: > 0.5 while a swing is under way: mid or terminal swing),
      `walking_command` (2: speed [m/s], heading [rad]), `capture_region` (abstract shapely
      geometry, already cut to the allowable CoP regions; on flat ground cut here to the swing
      leg's own side at `min_step_width`, footsteps.on_own_side); optional `icp` (2) [m]: while the
      region is empty, the step goes toward it (toward_icp; unconnected: the step is held);
      optional `time_to_step` (1) [s] (the capture region's): with `icp` and omega0 given, a
      moved step is the region's point nearest to the ICP predicted for its landing; optional `foothold_regions`
      (abstract list of shapely Polygons, the state machine's on stepping stones: where the
      step's contact reference point may go, the stones shrunk by the foot; unconnected on
      flat ground). With it, the initial step is moved onto the nearest foothold, and the
      step is kept in the capture region cut to the footholds (m2v2.control.stones);
      optional `after_recovery` (1, the state machine's: > 0.5 when the step about to be
      planned follows a recovery step; then walking_step plans it from the swing foot too).
    `stones` (m2v2.control.stones.StoneRegions, with `foothold_regions`; None on flat ground):
      on stones no step goes to a foothold wholly behind the stance foot (ahead_of_stance),
      and a next stone emptied by the no-cross-over cut is stepped on at stone_step_width
      (step_pieces), from the stones' footholds at the commanded heading within
      `allowable_size` [m] of the stance foot (the state machine's).
    `swing_acceleration` [m/s^2]: the recovery swing's acceleration limit (the walking
      controller's recovery_acceleration), for recovery_intercept; inf: not known (off).
    `cop_inset` [m]: how far inside the stance sole the stance controller keeps the CoP (its
      polygon_shrink), for max_landing_lead.
    Outputs: `step_target` (3: swing ankle x, y [m], yaw [rad]; NaN when no step is planned),
      `guide_point` (2, Eq. 3 [m]; NaN when none), `planned_step` (3: the initial step's
      contact reference point x, y [m] and yaw [rad], before any adjustment),
      `step_moved` (1: 1 once the capture region has moved the step in this swing),
      `swing_speed_scale` (1: recovery_speed_scale once the step has been moved in this
      swing, else 1; for the swing controller's `speed_scale`).
    State: WalkingStepState (group 0), and one group for each of step_target, planned_step,
    step_moved and swing_speed_scale (state output ports, written by the update).
    """

    def __init__(self, period: float, params: WalkingStepParams = WalkingStepParams(),
                 min_step_width: float = 0.15, omega0: float | None = None,
                 stones: StoneRegions | None = None, allowable_size: float = 1.0,
                 swing_acceleration: float = math.inf, cop_inset: float = 0.0):
        super().__init__()
        params.validate()
        self._params = params
        self._cop_inset = cop_inset
        self._swing_acceleration = swing_acceleration
        self._stones = stones
        self._size = allowable_size
        self._min_width = min_step_width
        self._omega0 = omega0
        self._feet = self.DeclareAbstractInputPort("feet", AbstractValue.Make(None))
        self._side = self.DeclareVectorInputPort("support_side", 1)
        self._stepping = self.DeclareVectorInputPort("stepping", 1)
        self._command = self.DeclareVectorInputPort("walking_command", 2)
        self._region = self.DeclareAbstractInputPort("capture_region", AbstractValue.Make(Polygon()))
        # Optional (the walking controller connects them): the ICP and the capture region's time
        # to step, for a step that has been moved or when nothing is capturable in one step.
        self._icp = self.DeclareVectorInputPort("icp", 2)
        self._time_to_step = self.DeclareVectorInputPort("time_to_step", 1)
        self._allowable = self.DeclareAbstractInputPort("foothold_regions", AbstractValue.Make([Polygon()]))
        self._after_recovery = self.DeclareVectorInputPort("after_recovery", 1)
        self._xd = self.DeclareDiscreteState(np.array(_NO_STEP))
        # The outputs that follow from WalkingStepState alone, in discrete state groups of
        # their own written by the update: state output ports, no Python when read (the swing
        # controller, the state machine and the logger read them every tick).
        derived = self._derived_outputs(WalkingStepState(np.array(_NO_STEP)))
        self._derived = {name: self.DeclareDiscreteState(value) for name, value in derived.items()}
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("step_target", self._derived["step_target"])
        # The guide point also reads the support side, which the state machine's update
        # changes in the same tick: computed when read.
        self.DeclareVectorOutputPort("guide_point", 2, lambda c, o: o.SetFromVector(
            self._guide(c)), prerequisites_of_calc={self.xd_ticket(), self._side.ticket()})
        for name in ("planned_step", "step_moved", "swing_speed_scale"):
            self.DeclareStateOutputPort(name, self._derived[name])

    def _derived_outputs(self, x: WalkingStepState) -> dict[str, np.ndarray]:
        """step_target, planned_step, step_moved and swing_speed_scale of the step state `x`."""
        moved = x.moved > 0.5
        return {"step_target": self._target(x),
                "planned_step": np.array([x.init_x, x.init_y, x.yaw]),
                "step_moved": np.array([float(moved)]),
                "swing_speed_scale": np.array([self._params.recovery_speed_scale if moved else 1.0])}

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

    def _recovery_goal(self, context, feet, stance: Side, place=None) -> np.ndarray:
        """Where a recovery step aims (2,) [m]: the ICP predicted for its landing (and the
        overshoot) when the time to step and omega0 are known, else the ICP itself. The same
        goal with and without a capture region: aiming at the present ICP while the region was
        empty and at the predicted one while it was not threw the target between them. With
        recovery_intercept, the landing is the soonest at which the swing foot can be on
        `place(goal)` (where the step is put for a goal: kept in the region or toward_icp's
        reach), when there is one; else the capture region's time to step."""
        icp = self._icp.Eval(context)
        if self._omega0 is None or not self._time_to_step.HasValue(context):
            return np.asarray(icp, dtype=float)
        T = float(self._time_to_step.Eval(context)[0])
        sole, w, overshoot = feet.polygons[stance], self._omega0, self._params.recovery_overshoot
        if self._params.recovery_intercept and math.isfinite(self._swing_acceleration):
            # predicted_icp at landing time T; its CoP does not depend on T, so it is found once.
            cop, d, beyond = icp_prediction_terms(icp, sole, overshoot)
            goal = lambda T: cop + d * math.exp(w * T) + beyond   # noqa: E731
            swing = stance.other
            found = intercept_time(lambda T: (place or (lambda g: g))(goal(T)), feet.reference[swing, :2],
                                   feet.reference_velocity[swing, :2], self._swing_acceleration)
            if found is not None:
                return goal(found)
        return predicted_icp(icp, sole, w, T, overshoot)

    def _update(self, context, discrete_state):
        self._update_step(context, discrete_state)
        # The update starts from the present state, and the four outputs follow from the step
        # state alone: they are rewritten only when that changed, bit for bit (not in double
        # support, nor once the step is committed).
        x = discrete_state.value(self._xd)
        if x.tobytes() == context.get_discrete_state(self._xd).value().tobytes():
            return
        for name, value in self._derived_outputs(WalkingStepState(x)).items():
            discrete_state.set_value(self._derived[name], value)

    def _update_step(self, context, discrete_state):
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
            stance_yaw = yaw_of(feet.rotation[stance])
            after = self._after_recovery.HasValue(context) and self._after_recovery.Eval(context)[0] > 0.5
            ref, x.yaw = walking_step(feet.reference[stance, :2], stance_yaw, stance.other, speed,
                                      heading, p, feet.reference[stance.other, :2] if after else None)
            if self._allowable.HasValue(context):
                holds, narrow = step_pieces(ref, self._holds_ahead(context, feet, stance),
                                            self._narrow_holds(context, feet, stance))
                x.narrow = float(narrow)
                ref = keep_on_stones(ref, holds, p.region_margin)
            x.init_x, x.init_y, x.speed = ref[0], ref[1], max(speed, 0.0)
        if self._allowable.HasValue(context):
            self._update_on_stones(context, x, discrete_state)
            return
        # Fig. 20: moved only when the initial step leaves the capture region or nears its edge.
        if not math.isnan(x.x):
            feet = self._feet.Eval(context)
            foot = feet.reference[stance.other, :2]
            here = np.array([x.x, x.y]) + reference_offset(x.yaw)
            if math.hypot(*(here - foot)) < p.commit_distance:
                discrete_state.set_value(self._xd, x[:])   # committed: the swing lands there
                return
        # The region cut to the swing leg's own side, as the balance task's (on_own_side: the
        # region reaches the sole's reach, or r_max, back toward the stance foot, past A's
        # min_step_width). On stones the footholds are already cut so.
        feet = self._feet.Eval(context)
        yaw = yaw_of(feet.rotation[stance])
        captured = self._region.Eval(context)
        if x.moved <= 0.5 and kept_on_own_side((x.init_x, x.init_y), captured, feet.reference[stance, :2], yaw,
                                               stance.other, self._min_width, p.region_margin):
            # Most ticks of a swing: the initial step well inside both the region and the swing
            # side, so the cut is not empty and keeps the step where it is. What the rest of
            # this update does then, without GEOS's intersection (25-70 us): neither trigger
            # holds, and the step is the initial one.
            x.empty_since, x.moved_since = math.nan, math.nan
            x.x, x.y = self._within_landing_lead(context, feet, stance, yaw, np.array([x.init_x, x.init_y])
                                                 ) - reference_offset(x.yaw)
            discrete_state.set_value(self._xd, x[:])
            return
        region = on_own_side(captured, feet.reference[stance, :2], yaw, stance.other, self._min_width)
        t = context.get_time()
        empty = region.is_empty and not math.isnan(x.x)
        x.empty_since, empty_held = held_for(x.empty_since, empty, t, p.disturbance_time)
        if empty_held and self._icp.HasValue(context):
            reach = lambda g: toward_icp(g, feet.reference[stance, :2], yaw, stance.other,  # noqa: E731
                                         self._min_width, p.max_recovery_step)
            ref = reach(self._recovery_goal(context, feet, stance, reach))
            x.moved = 1.0
            x.x, x.y = ref - reference_offset(x.yaw)
            discrete_state.set_value(self._xd, x[:])
            return
        if empty:
            # Nothing is capturable in one step just now (after a push the region can vanish
            # for a few ticks while the stance foot rolls, and the estimate's noise empties a
            # nearly empty region for a few ticks): hold the step where the region last put
            # it. Falling back to the initial step instead threw a pushed step back to the
            # undisturbed plan, 15 cm from where it was going (walk_push.yaml).
            discrete_state.set_value(self._xd, x[:])
            return
        initial = np.array([x.init_x, x.init_y])
        ref = keep_in_region(initial, region, p.region_margin)
        x.moved_since, moved_held = held_for(x.moved_since, step_was_moved(initial, ref, p.moved_threshold), t,
                                             p.disturbance_time)
        if moved_held:
            x.moved = 1.0     # latched for the rest of this swing
        if x.moved > 0.5 and self._icp.HasValue(context):
            # A recovery step goes where the ICP will be when it lands, kept in the region:
            # the region's point nearest to the undisturbed step (the paper's) is its far
            # front, and the pushed step landed 16 cm ahead of the ICP, which was then
            # behind the new foot's heel, outside the support polygon (BUILD_NOTES.md).
            kept = lambda g: keep_in_region(g, region, p.region_margin)   # noqa: E731
            ref = kept(self._recovery_goal(context, feet, stance, kept))
        else:
            ref = self._within_landing_lead(context, feet, stance, yaw, ref)
        x.x, x.y = ref - reference_offset(x.yaw)
        discrete_state.set_value(self._xd, x[:])

    def _within_landing_lead(self, context, feet, stance: Side, yaw: float, ref: np.ndarray) -> np.ndarray:
        """An unmoved step's contact reference point `ref` (2,) [m] after max_landing_lead
        (landing_lead_limit; as it is when that is off or the ICP or time to step is not
        connected)."""
        lead = self._params.max_landing_lead
        if not lead > 0.0 or self._omega0 is None or not (self._icp.HasValue(context)
                                                          and self._time_to_step.HasValue(context)):
            return ref
        return landing_lead_limit(ref, self._icp.Eval(context), feet.vertices(stance), feet.reference[stance, :2], yaw,
                                  self._omega0, float(self._time_to_step.Eval(context)[0]), self._cop_inset, lead)

    def _holds_ahead(self, context, feet, stance: Side) -> list[Polygon]:
        """The state machine's foothold regions (cut at min_step_width) not behind the stance foot."""
        return ahead_of_stance(self._allowable.Eval(context), feet.reference[stance, :2],
                               float(self._command.Eval(context)[1]))

    def _narrow_holds(self, context, feet, stance: Side) -> list[Polygon]:
        """The footholds cut at stone_step_width, not behind the stance foot ([] without stones
        or when that is no narrower than min_step_width)."""
        w = self._params.stone_step_width
        if self._stones is None or w >= self._min_width:
            return []
        heading = float(self._command.Eval(context)[1])
        ref = feet.reference[stance, :2]
        return ahead_of_stance(footholds_for_step(self._stones, ref, heading, stance.other, w, self._size),
                               ref, heading)

    def _update_on_stones(self, context, x: WalkingStepState, discrete_state):
        # Fig. 20 on stepping stones: the step is kept in the capture region cut to the
        # footholds, on the piece nearest the initial step (which is already on a foothold).
        # Moved there by more than moved_threshold (a push: undisturbed steps on the stones
        # move by < 2 cm), it is a recovery step as on flat ground: swung faster (`moved`),
        # aimed at the ICP predicted for its landing, on the piece nearest that point, and
        # committed commit_distance before it lands. Nothing both capturable and on a stone
        # near it: the foothold nearest to where the ICP is going, if within MAX_SWITCH of
        # the step (on flat ground the step goes toward the ICP; here that is the pit), else
        # the step is held where it was.
        p = self._params
        stance = Side(int(round(self._side.Eval(context)[0])))
        feet = self._feet.Eval(context)
        if not math.isnan(x.x):
            here = np.array([x.x, x.y]) + reference_offset(x.yaw)
            if math.hypot(*(here - feet.reference[stance.other, :2])) < p.commit_distance:
                discrete_state.set_value(self._xd, x[:])   # committed: the swing lands there
                return
        # The pieces chosen at swing start: never behind the stance foot; the narrow ones if
        # the next stone had nothing left at min_step_width.
        holds = (self._narrow_holds(context, feet, stance) if x.narrow > 0.5
                 else self._holds_ahead(context, feet, stance))
        pieces = region_on_stones(self._region.Eval(context), holds)
        init = np.array([x.init_x, x.init_y])
        ref = keep_on_stones(init, pieces, p.region_margin, MAX_SWITCH) if pieces else None
        if ref is not None and step_was_moved(init, ref, p.moved_threshold):
            x.moved = 1.0     # latched for the rest of this swing
        recovering = x.moved > 0.5 or (ref is None and not math.isnan(x.x))
        if recovering and (pieces or holds) and self._icp.HasValue(context):
            goal = self._recovery_goal(context, feet, stance)
            current = ref if ref is not None else np.array([x.x, x.y]) + reference_offset(x.yaw)
            aimed = keep_on_stones(goal, pieces if pieces else holds, p.region_margin)
            if math.hypot(*(aimed - current)) <= MAX_SWITCH:
                ref = aimed
                if step_was_moved(init, ref, p.moved_threshold):
                    x.moved = 1.0
        if ref is None and math.isnan(x.x):
            ref = init
        if ref is not None:
            x.x, x.y = ref - reference_offset(x.yaw)
        discrete_state.set_value(self._xd, x[:])
