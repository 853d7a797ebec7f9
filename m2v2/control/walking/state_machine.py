"""The gait state machine with the walking task's transitions (Sec. 4.1, Fig. 3, Fig. 4).

stop in double support -> transfer to the first stance leg -> the walking cycle, one state
per pair of gait phases:

    X loading / Y pre-swing   double support; the ICP is driven toward the toes of the front
                              foot X. Once it is in X's forward half, Y's pre-swing begins: a
                              constant hip torque only, for a short fixed time (X alone
                              supports, Y's foot still down).
    X mid stance / Y mid swing the swing trajectory tracks the planned step; the desired ICP
                              moves outside X toward the upcoming step.
    X terminal stance / Y terminal swing  the trajectory is done: soft swing ankle, the CoP
                              on X's front edge (the heel may rise), waiting for touchdown.
    -> touchdown of Y (the robot's own sensing: Y's estimated sole height) -> Y loading / X
       pre-swing, and so on.

A commanded stop (speed 0) ends the walk in the next loading phase while the ICP is inside
both feet (stop in double support there); commanded too late for that (in pre-swing), it makes
that step a closing step beside the stance foot, whose touchdown ends in stop in double
support. Numerics first (walking_transition), the LeafSystem
last.
"""

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydrake.common.containers import namedview
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer
from shapely.geometry import Point, Polygon

from m2v2 import params as check
from m2v2.angles import wrap_angle
from m2v2.capturability.geometry import unbounded_ground
from m2v2.control.footsteps import allowable_cop_regions, no_cross_over_region, reference_offset
from m2v2.control.gait import ControllerState, SwingMode, single_support_state, terminal_state, transfer_state
from m2v2.control.stones import StoneRegions, allowable_on_stones, footholds_for_step, support_on_stones
from m2v2.control.support_geometry import FeetState, support_polygon
from m2v2.control.walking.footstep_calculator import landing_time
from m2v2.model import Side


@dataclass
class WalkingTaskParams:
    """The walking task's transitions and control actions (Sec. 4.1, 4.5.2, 4.5.3).

    first_stance: 'left' or 'right', the leg the weight goes to first from a stop;
    start_speed [m/s]: a command above this starts walking (below it, the next step closes);
    min_stop_time [s]: the shortest stop; pre_swing_time [s]: the fixed duration of pre-swing;
    min_swing_time [s]: t_s,min for the capture region (the shortest swing);
    touchdown_height [m], touchdown_min_time [s], touchdown_timeout [s]: touchdown is the swing
    sole's estimated height below touchdown_height, at least touchdown_min_time into the
    swing, and at the latest touchdown_timeout into terminal swing;
    icp_toe_offset [m]: the double-support desired ICP, this far ahead of the front foot's
    contact reference point (near its toes), icp_inside_offset [m] toward the other foot;
    loading_fraction [-]: pre-swing begins once the ICP is this far along the front foot
    (0.5: its forward half, the paper's);
    swing_icp_fraction [-]: in single support the desired ICP is this far from the stance
    foot's reference point toward the planned step's guide point (outside the foot; at 0.5
    the ICP lagged and the front foot landed 10 cm ahead of it, which left the loading phase
    to a stretched rear leg);
    swing_icp_ramp [s]: over the first this long of a swing the desired ICP moves linearly
    from loading's (near the stance toes) to the guide point's, instead of jumping there at
    lift-off (0, the default: the jump, the paper's). The ICP is at the stance foot's middle
    at lift-off; Eq. 2 toward a desired ICP 0.4 m ahead puts the CoP on the heel's corner,
    where the sole holds no yaw, and the stance foot spun about it (stepping_stones.yaml sets
    0.2 s). walk.yaml with the jump falls on noise seeds 101 and 102, with a 0.1 s ramp it
    walks them start to stop, but the pushed walk on the true state then falls after its
    first push: not the default yet (BUILD_NOTES.md, "Walking on flat ground");
    max_loading_time [s]: pre-swing begins at the latest this long into loading, wherever the
    ICP is, and once the ICP has been out of the support polygon on the rear foot's side of
    the front foot for pushed_time [s] without a break (a push in loading took the
    ICP beside the front foot and the robot waited there for it while it ran out;
    undisturbed loading lasts 0.1-0.33 s; at once, the estimate's touchdown transient on the
    continuous plant, the ICP estimate 8 cm behind for 20 ms with the ICP at the hull's edge,
    lifted the rear foot with the ICP at the front foot's heel in undisturbed walking);
    pushed_wait_between [s]: when above 0, that rule waits (up to max_loading_time) while the
    ICP is between the feet along the walking direction, behind the front sole's heel and
    ahead of the rear sole's toes: there the rear foot's toe still drives the ICP toward the
    front foot, whereas lifted at once after a recovery step landed 18 cm ahead of the ICP,
    the front foot alone drove it back and tipped; once it has waited so, the ICP must then be
    out and past that heel line this long without a break (0, the default: the rule as before);
    recovery_lift_fraction [-]: in the loading after a recovery step, pre-swing begins once
    the ICP is over the front foot's sole no more than this fraction of the sole's length
    behind its middle (0.5: anywhere on the sole); recovery_hold: the swing that follows
    then holds the foot up (SwingMode.HOLD) until the ICP is no more than
    recovery_swing_fraction [-] behind the middle, at most max_loading_time (tried with
    lift fraction 0.5 to lift the dragged rear foot at once; not the default: BUILD_NOTES.md,
    "Push recovery while walking"); recovery_lead_distance [m]: in the swing after a
    recovery step the desired ICP leads toward the guide point only as the swing foot comes
    within this of its step (desired_icp_for_walking; 0, the default: from the start);
    toe_off_depth [m]: in terminal stance the CoP is kept within this of the stance foot's
    front edge; min_step_width [m]: the step's reference point stays at least this far to the
    swing side of the stance foot's (no cross-over, no overlap): the allowable CoP region is
    cut there, and the footstep calculator cuts the capture region, which reaches back past
    that line by the sole's reach (CaptureRegionParams.foot_offset), there too
    (footsteps.on_own_side);
    stone_margin [m]: on stepping stones, the allowable regions keep the sole this far inside
    each stone's edges (Sec. 5.2 shrinks the stones by the foot; a step aimed at the edge of
    that region landed 1 cm short, its heel's contact points went off the stone and the foot
    rolled off backward: BUILD_NOTES.md);
    body_yaw_lead [-]: in single support the body's desired yaw is this fraction of the way
    from the stance foot's yaw to the step's; body_roll [rad]: its desired roll toward the
    stance leg in single support (a longer reach for the swing leg, Sec. 4.5.2).
    """

    first_stance: str = "left"
    start_speed: float = 0.02
    min_stop_time: float = 0.5
    pre_swing_time: float = 0.05
    min_swing_time: float = 0.4
    touchdown_height: float = 0.008
    touchdown_min_time: float = 0.2
    touchdown_timeout: float = 0.4
    icp_toe_offset: float = 0.06
    icp_inside_offset: float = 0.02
    loading_fraction: float = 0.5
    swing_icp_fraction: float = 1.0
    swing_icp_ramp: float = 0.0
    toe_off_depth: float = 0.04
    max_loading_time: float = 0.45
    recovery_lift_fraction: float = 0.25
    recovery_hold: bool = False
    recovery_swing_fraction: float = 0.25
    recovery_lead_distance: float = 0.0
    pushed_time: float = 0.03
    pushed_wait_between: float = 0.0
    min_step_width: float = 0.15
    stone_margin: float = 0.02
    body_yaw_lead: float = 0.5
    body_roll: float = 0.0

    def validate(self, where: str = "walking") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        check.choice(where, "first_stance", self.first_stance, ("left", "right"))
        for name in ("start_speed", "min_stop_time", "pre_swing_time", "min_swing_time",
                     "touchdown_height", "touchdown_min_time", "touchdown_timeout", "icp_inside_offset",
                     "toe_off_depth", "min_step_width", "max_loading_time", "pushed_time", "stone_margin",
                     "swing_icp_ramp", "pushed_wait_between"):
            check.nonnegative(where, name, getattr(self, name))
        check.number(where, "icp_toe_offset", self.icp_toe_offset)
        check.number(where, "loading_fraction", self.loading_fraction, lo=0.0, hi=1.0)
        check.number(where, "recovery_lift_fraction", self.recovery_lift_fraction, lo=0.0, hi=0.5)
        check.number(where, "recovery_swing_fraction", self.recovery_swing_fraction, lo=-0.5, hi=0.5)
        check.nonnegative(where, "recovery_lead_distance", self.recovery_lead_distance)
        check.number(where, "swing_icp_fraction", self.swing_icp_fraction, lo=0.0, hi=2.0)
        check.number(where, "body_yaw_lead", self.body_yaw_lead, lo=0.0, hi=1.0)
        check.number(where, "body_roll", self.body_roll, lo=-0.3, hi=0.3)


def _loading_state(side: Side) -> ControllerState:
    return (ControllerState.LEFT_LOADING_RIGHT_PRE_SWING if side == Side.LEFT
            else ControllerState.RIGHT_LOADING_LEFT_PRE_SWING)


def is_loading(state: ControllerState) -> bool:
    """Whether `state` is a loading / pre-swing state."""
    return state in (ControllerState.LEFT_LOADING_RIGHT_PRE_SWING, ControllerState.RIGHT_LOADING_LEFT_PRE_SWING)


def is_terminal(state: ControllerState) -> bool:
    """Whether `state` is a terminal stance / terminal swing state."""
    return state in (ControllerState.LEFT_TERMINAL_STANCE_RIGHT_TERMINAL_SWING,
                     ControllerState.RIGHT_TERMINAL_STANCE_LEFT_TERMINAL_SWING)


def foot_frame_x(feet: FeetState, side: Side, point: np.ndarray) -> float:
    """How far `point` (2,) [m] is ahead of `side`'s contact reference point, along the foot."""
    R = feet.rotation[side]
    return float(np.dot(np.asarray(point) - feet.reference[side, :2], R[:2, 0]))


def toe_point(feet: FeetState, side: Side, ahead: float, inside: float) -> np.ndarray:
    """The point `ahead` [m] along and `inside` [m] toward the other foot of `side`'s contact
    reference point (2,) [m]."""
    # ref + ahead * R[:2, 0] - side.sign * inside * R[:2, 1], elementwise: the same operations
    # in the same order on floats.
    (c0x, c1x, _), (c0y, c1y, _), _ = feet.rotation[side].tolist()
    rx, ry = feet.reference[side, :2].tolist()
    k = side.sign * inside
    return np.array([rx + ahead * c0x - k * c1x, ry + ahead * c0y - k * c1y])


@dataclass
class WalkingMemory:
    """What the walking transitions remember besides the state: when pre-swing began (NaN:
    still loading), when the swing began, whether the step under way closes (ends in a
    stop), how many steps have been taken, whether the step that began this loading was
    a recovery step (the capture region moved it; kept through the swing that follows, until
    the next touchdown), whether the swing foot is held up (lifted, not yet stepping)
    after a recovery step, and since when the ICP has been out of the support polygon
    toward the rear foot in this loading (NaN: it is not), and whether in this loading it has
    been out there between the feet (pushed_wait_between)."""

    pre_swing_since: float = math.nan
    swing_since: float = math.nan
    closing: bool = False
    steps_taken: int = 0
    recovery: bool = False
    holding: bool = False
    outside_since: float = math.nan
    waited: bool = False


def legs_in_stance(state: ControllerState, memory: WalkingMemory) -> np.ndarray:
    """(2,) 1.0 for each leg that supports: both while loading, the front leg alone once the
    other's pre-swing has begun (its torques are the pre-swing hip torque only)."""
    if is_loading(state) and not math.isnan(memory.pre_swing_since):
        out = np.zeros(2)
        out[state.support_side] = 1.0
        return out
    return state.legs_in_stance()


def swing_mode(state: ControllerState, memory: WalkingMemory) -> SwingMode:
    """What the swing leg does: pre-swing, mid swing (STEP), terminal swing, or nothing."""
    if is_loading(state):
        return SwingMode.NONE if math.isnan(memory.pre_swing_since) else SwingMode.PRE_SWING
    if is_terminal(state):
        return SwingMode.TERMINAL
    if state.single_support and memory.holding:
        return SwingMode.HOLD
    return SwingMode.STEP if state.single_support else SwingMode.NONE


def walking_transition(state: ControllerState, time_in_state: float, t: float, icp: np.ndarray,
                       feet: FeetState, memory: WalkingMemory, params: WalkingTaskParams,
                       speed: float, swing_sole_height: float, trajectory_done: bool,
                       step_moved: bool = False, both_feet: Callable[[], Polygon] | None = None
                       ) -> tuple[ControllerState, WalkingMemory]:
    """The walking task's next state (Fig. 3 with the walking transitions). `step_moved`:
    the capture region has moved the step under way (the footstep calculator's). both_feet:
    returns support_polygon of both feet (the caller's, when it has it; None: built here).
    Returns (next state, updated memory)."""
    p = params
    hull = both_feet if both_feet is not None else (
        lambda: support_polygon(feet.polygons, np.ones(2, dtype=bool)))
    m = WalkingMemory(memory.pre_swing_since, memory.swing_since, memory.closing, memory.steps_taken,
                      memory.recovery, memory.holding, memory.outside_since, memory.waited)
    if state == ControllerState.STOP_IN_DOUBLE_SUPPORT:
        if speed > p.start_speed and time_in_state >= p.min_stop_time:
            return transfer_state(Side.from_name(p.first_stance)), m
        return state, m
    side = state.support_side
    if state in (ControllerState.TRANSFER_TO_LEFT, ControllerState.TRANSFER_TO_RIGHT):
        # From a stop the transfer is the first loading phase.
        if speed <= p.start_speed:
            return ControllerState.STOP_IN_DOUBLE_SUPPORT, m
        return _loading_state(side), m
    if is_loading(state):
        if math.isnan(m.pre_swing_since):
            if m.closing:
                m.closing = False
                return ControllerState.STOP_IN_DOUBLE_SUPPORT, m
            if speed <= p.start_speed and hull().covers(Point(float(icp[0]), float(icp[1]))):
                # A stop commanded before this loading lifts the rear foot: stop here, on both
                # feet, while the ICP is inside them. A closing step from here (the ICP
                # already driven to the front foot's toes) decelerated the body over that
                # foot's toe edge, and the foot spun about it (BUILD_NOTES.md).
                return ControllerState.STOP_IN_DOUBLE_SUPPORT, m
            ahead = foot_frame_x(feet, side, icp)
            length = _foot_length_ahead(feet, side)
            # The ICP past the forward half line lifts the other foot, inside the front foot or
            # already beyond its toes (then the step is all the more urgent).
            if ahead >= (p.loading_fraction - 0.5) * length and _within_width(feet, side, icp):
                m.pre_swing_since = t
            elif m.recovery and ahead >= -p.recovery_lift_fraction * length and feet.polygons[side].covers(
                    Point(float(icp[0]), float(icp[1]))):
                # After a recovery step the ICP over the front foot's sole, past its rear
                # quarter (recovery_lift_fraction), is enough: it may stay behind the foot's
                # middle, and the rear leg, all its load gone, rose and rolled 0.7 rad while
                # loading waited; lifted with the ICP at the heel, the swing's push tipped the
                # stance foot over its heel (BUILD_NOTES.md).
                m.pre_swing_since = t
            else:
                # Pushed in loading toward the rear foot's side: the ICP beside the front foot
                # and then out of both feet. Waiting for it to come over the front foot, the
                # robot watched it run out; the rear leg, on the ICP's side, steps once it has
                # been out for pushed_time (not on the estimate's touchdown transient) and the
                # capture region places it. (Out on the front foot's own side, lifting the rear
                # foot does not help: it was put down beside the front one, 7 cm away.)
                out = _toward_rear_side(feet, side, icp) and not hull().covers(Point(float(icp[0]), float(icp[1])))
                if out and p.pushed_wait_between > 0.0 and _between_feet(feet, side, icp):
                    # Between the rear foot's toe and the front foot's heel the rear foot's toe
                    # still carries the ICP toward the front foot; lifted, the CoP would be on
                    # the front sole, ahead of the ICP, and drive it back, away from the only
                    # foot left (BUILD_NOTES.md, "Push recovery while walking", second pass).
                    out, m.waited = False, True
                if not out:
                    m.outside_since = math.nan
                elif math.isnan(m.outside_since):
                    m.outside_since = t
                # Once it has waited between the feet, out past the heel must last
                # pushed_wait_between: the estimate's touchdown transient threw the ICP 9 cm
                # forward for 5 ms, past the heel line.
                wait = p.pushed_wait_between if m.waited else p.pushed_time
                if time_in_state >= p.max_loading_time or (out and t - m.outside_since >= wait - 1e-9):
                    m.pre_swing_since = t
            if not math.isnan(m.pre_swing_since):
                m.outside_since, m.waited = math.nan, False
            return state, m
        if t - m.pre_swing_since >= p.pre_swing_time:
            m.pre_swing_since, m.swing_since = math.nan, t
            m.closing = speed <= p.start_speed
            # After a recovery step the foot lifts with the ICP anywhere over the front sole
            # and is held up until the ICP is far enough along it for the swing to start: a
            # swing begun with the ICP at the heel tipped the stance foot over it.
            m.holding = p.recovery_hold and m.recovery and not _far_enough(feet, side, icp,
                                                                           p.recovery_swing_fraction)
            return single_support_state(side), m
        return state, m
    swing_time = t - m.swing_since
    if m.holding:
        if _far_enough(feet, side, icp, p.recovery_swing_fraction) or swing_time >= p.max_loading_time:
            m.holding = False
        return state, m
    landed = swing_sole_height <= p.touchdown_height and swing_time >= p.touchdown_min_time
    if state == single_support_state(side):
        if landed:
            return _touchdown(side, m, step_moved)
        if trajectory_done:
            return terminal_state(side), m
        return state, m
    # terminal stance / terminal swing
    if landed or time_in_state >= p.touchdown_timeout:
        return _touchdown(side, m, step_moved)
    return state, m


def _far_enough(feet: FeetState, side: Side, icp: np.ndarray, fraction: float) -> bool:
    # The ICP no more than `fraction` of the sole's length behind `side`'s middle.
    return foot_frame_x(feet, side, icp) >= -fraction * _foot_length_ahead(feet, side)


def _foot_length_ahead(feet: FeetState, side: Side) -> float:
    # The sole's length along the foot: the forward half begins at its middle, i.e. at the
    # contact reference point (the sole centroid).
    xs = [foot_frame_x(feet, side, c) for c in _sole_corners(feet, side)]
    return max(xs) - min(xs)


def _sole_corners(feet: FeetState, side: Side):
    # The sole's corners as (2,) arrays: from feet.corners when there (the polygon's own
    # vertices, maybe reversed: the same set, without building the shapely polygon or
    # reading its ring), else from the polygon.
    if feet.corners is not None:
        return feet.corners[side]
    return [np.array(c) for c in feet.polygons[side].exterior.coords[:-1]]


def _toward_rear_side(feet: FeetState, front: Side, point: np.ndarray) -> bool:
    # Whether `point` is to the rear (other) foot's side of the front foot's centre line.
    R = feet.rotation[front]
    lateral = float(np.dot(np.asarray(point) - feet.reference[front, :2], R[:2, 1]))
    return lateral * front.other.sign > 0


def _between_feet(feet: FeetState, front: Side, point: np.ndarray) -> bool:
    # Whether `point` is behind the front sole's heel and ahead of the rear sole's toes, each
    # along its own foot.
    rear = front.other
    return (foot_frame_x(feet, front, point) < -0.5 * _foot_length_ahead(feet, front)
            and foot_frame_x(feet, rear, point) > 0.5 * _foot_length_ahead(feet, rear))


def _within_width(feet: FeetState, side: Side, point: np.ndarray) -> bool:
    # Laterally inside the front foot's sole (its half width about the reference point).
    R = feet.rotation[side]
    lateral = float(np.dot(np.asarray(point) - feet.reference[side, :2], R[:2, 1]))
    ys = [float(np.dot(c - feet.reference[side, :2], R[:2, 1])) for c in _sole_corners(feet, side)]
    return min(ys) <= lateral <= max(ys)


def _touchdown(stance: Side, m: WalkingMemory, step_moved: bool = False) -> tuple[ControllerState, WalkingMemory]:
    m.steps_taken += 1
    m.swing_since = math.nan
    m.recovery = step_moved
    m.outside_since, m.waited = math.nan, False
    return _loading_state(stance.other), m


def soonest_landing(swing_reference: np.ndarray, swing_velocity: np.ndarray, step_target: np.ndarray,
                    acceleration: float, touchdown_distance: float = 0.0) -> float:
    """The soonest [s] the swing foot (contact reference point (2,) [m], its velocity (2,)
    [m/s]) can land on the step (`step_target`: ankle x, y [m], yaw [rad]) at
    `acceleration` [m/s^2]: the bang-bang time to rest on it along the line to it from the
    velocity along it, (-v + 2 sqrt(v^2 / 2 + a d)) / a, plus |v across| / a to take out the
    velocity across, less sqrt(2 touchdown_distance / a) (at least 0): the swing's sole meets
    the ground `touchdown_distance` [m] short of its target, in the profile's braking
    (m2v2.control.swing_controller.touchdown_distance). Walking's capture region is
    computed for this time rather than for t_s,min from the swing's start alone: a step of
    0.7 m takes 0.7 s at the swing's own limits, and a region computed for 0.4 s held a
    pushed step where it was until the ICP had run past it (BUILD_NOTES.md, "Push recovery
    while walking"). Timed to the end of the profile instead, the recovery step's aim
    predicted the ICP for 50-80 ms after the foot had landed, and the step came down 15 cm
    outward of the ICP (BUILD_NOTES.md, "The touchdown before the profile's end")."""
    ref = np.asarray(step_target[:2], dtype=float) + reference_offset(float(step_target[2]))
    rest = landing_time(swing_reference, swing_velocity, ref, acceleration)
    if touchdown_distance <= 0.0:
        return rest
    return max(rest - math.sqrt(2.0 * touchdown_distance / acceleration), 0.0)


def desired_icp_for_walking(state: ControllerState, feet: FeetState, memory: WalkingMemory,
                            guide: np.ndarray, params: WalkingTaskParams,
                            step_target: np.ndarray | None = None, t: float = math.inf) -> np.ndarray:
    """Sec. 4.5.3, walking: in double support near the toes of the leading foot (the centroid
    of the support polygon when stopped); in single support outside the stance foot toward
    the upcoming step (the guide point), reached `params.swing_icp_ramp` [s] after the swing
    began (`t` [s]: now; memory.swing_since: the swing's start). In the swing after a
    recovery step, with recovery_lead_distance set and `step_target` (ankle x, y [m], yaw
    [rad]) given, only the fraction 1 - (the swing foot's distance to the step) /
    recovery_lead_distance of the way toward it (none while the swing foot is farther than
    that)."""
    side = state.support_side
    if side is None:
        return np.array(support_polygon(feet.polygons, np.ones(2, dtype=bool)).centroid.coords[0])
    if state.single_support or (is_loading(state) and not math.isnan(memory.pre_swing_since)):
        gx, gy = float(guide[0]), float(guide[1])
        if math.isfinite(gx) and math.isfinite(gy):
            ref = feet.reference[side, :2]
            lead = params.swing_icp_fraction
            if (memory.recovery and state.single_support and params.recovery_lead_distance > 0.0
                    and step_target is not None and math.isfinite(float(step_target[0]))):
                step = np.asarray(step_target[:2], dtype=float) + reference_offset(float(step_target[2]))
                left = math.hypot(*(step - feet.reference[side.other, :2]))
                lead *= min(1.0, max(0.0, 1.0 - left / params.recovery_lead_distance))
            # ref + lead * (guide - ref), elementwise: the same operations on floats.
            rx, ry = ref.tolist()
            goal = np.array([rx + lead * (gx - rx), ry + lead * (gy - ry)])
            if params.swing_icp_ramp > 0 and state.single_support and math.isfinite(memory.swing_since):
                a = min(1.0, max(0.0, (t - memory.swing_since) / params.swing_icp_ramp))
                if a < 1.0:
                    toe = toe_point(feet, side, params.icp_toe_offset, params.icp_inside_offset)
                    return toe + a * (goal - toe)
            return goal
    return toe_point(feet, side, params.icp_toe_offset, params.icp_inside_offset)


def walking_derived_outputs(state: ControllerState, memory: WalkingMemory) -> dict[str, np.ndarray]:
    """The walking state machine's outputs that follow from its state and memory alone
    (WalkingStateMachine's state output ports), each as the port's vector: controller_state,
    legs_in_stance, support_side, swing_mode, stepping, steps_taken, toe_off, after_recovery."""
    side = state.support_side
    return {"controller_state": np.array([float(state)]),
            "legs_in_stance": np.asarray(legs_in_stance(state, memory), dtype=float),
            "support_side": np.array([-1.0 if side is None else float(side)]),
            "swing_mode": np.array([float(swing_mode(state, memory))]),
            "stepping": np.array([float(state.single_support)]),
            "steps_taken": np.array([float(memory.steps_taken)]),
            "toe_off": np.array([float(is_terminal(state))]),
            "after_recovery": np.array([float(memory.recovery)])}


_BOTH = np.ones(2, dtype=bool)


def _derived_key(state: ControllerState, memory: WalkingMemory) -> tuple:
    # Everything walking_derived_outputs reads: the update rewrites those outputs only when
    # this changes (a handful of times a step, not every tick).
    return state, math.isnan(memory.pre_swing_since), memory.holding, memory.steps_taken, memory.recovery


#: The walking state machine's discrete state: the controller state, when it was entered
#: [s], and the WalkingMemory.
WalkingMachineState = namedview("WalkingMachineState",
                                ["state", "entered", "pre_swing_since", "swing_since", "closing", "steps_taken",
                                 "recovery", "holding", "outside_since", "waited"])


class WalkingStateMachine(LeafSystem):
    """Controller state s (Sec. 4.1) for the walking task, kept in discrete state
    (WalkingMachineState, group 0; then one group per state-only output, walking_derived_outputs,
    written by the update: those outputs are state output ports).

    Inputs: `feet` (abstract FeetState), `icp` (2) [m], `trajectory_done` (1, the swing
      controller's), `walking_command` (2: speed [m/s], heading [rad]), `guide_point` (2) and
      `step_target` (3: ankle x, y [m], yaw [rad]) of the footstep calculator (NaN when none).
    Outputs, from the state: `controller_state` (1, ControllerState value), `time_in_state`
      (1) [s], `legs_in_stance` (2), `support_side` (1: Side value, -1 none), `swing_mode`
      (1, SwingMode), `stepping` (1: 1 in mid and terminal swing), `steps_taken` (1),
      `time_to_step` (1) [s]: t_s,min - t for the capture region, `toe_off` (1: 1 in terminal
      stance: the CoP on the stance foot's front edge), `after_recovery` (1: 1 from the
      touchdown of a step the capture region moved until the next touchdown: the loading
      after a recovery step and the swing that follows it);
    and reading `feet`: `desired_icp` (2) [m], `support_polygon` (abstract Polygon),
      `allowable_cop_regions` (abstract list of Polygons: A of Algorithm 1, where the CoP may
      be), `foothold_regions` (abstract list of Polygons: where the step's contact reference
      point may be; the same as A on flat ground), `stance_reference_point` (2) [m],
      `desired_pelvis_rpy` (3) [rad] (world yaw in single support; relative to the feet's mean
      heading in double support, as the stance controller takes it).

    stones: the stepping stones (m2v2.control.stones), or None for flat ground. With stones,
    A is the stone tops within `allowable_size` [m] of the stance foot, cut to the
    no-cross-over region; the foothold regions are the stones shrunk by a sole at the
    commanded heading (and stone_margin), cut the same way; and each stance sole of the
    support polygon is cut to the stone tops under it (Sec. 4.2, 5.2).
    swing_acceleration [m/s^2] (inf: off) and touchdown_distance [m]: time_to_step in single
    support is at least the soonest the swing foot can land on the step (soonest_landing).
    """

    def __init__(self, period: float, params: WalkingTaskParams = WalkingTaskParams(),
                 allowable_size: float = 1.0, swing_acceleration: float = math.inf,
                 stones: StoneRegions | None = None, touchdown_distance: float = 0.0):
        super().__init__()
        params.validate()
        self._params = params
        self._swing_acceleration = swing_acceleration
        if not touchdown_distance >= 0.0:
            raise ValueError(f"touchdown_distance: expected a length >= 0 m, got {touchdown_distance!r}")
        self._touchdown_distance = float(touchdown_distance)
        self._size = allowable_size
        self._stones = stones
        self._feet = self.DeclareAbstractInputPort("feet", AbstractValue.Make(None))
        self._icp = self.DeclareVectorInputPort("icp", 2)
        self._done = self.DeclareVectorInputPort("trajectory_done", 1)
        self._command = self.DeclareVectorInputPort("walking_command", 2)
        self._guide = self.DeclareVectorInputPort("guide_point", 2)
        self._target = self.DeclareVectorInputPort("step_target", 3)
        # Optional: the footstep calculator's `step_moved` (unconnected: never moved).
        self._moved = self.DeclareVectorInputPort("step_moved", 1)
        x0 = WalkingMachineState(np.zeros(len(WalkingMachineState._fields)))
        x0.state = float(ControllerState.STOP_IN_DOUBLE_SUPPORT)
        x0.pre_swing_since = x0.swing_since = x0.outside_since = math.nan
        self._xd = self.DeclareDiscreteState(x0[:])
        # The outputs that are functions of the state alone, kept in discrete state of their
        # own and written by the update when they change: state output ports, so no Python
        # runs when they are read (each is read every tick by several blocks, and logged).
        # Declared after the WalkingMachineState, which stays group 0.
        derived = walking_derived_outputs(ControllerState.STOP_IN_DOUBLE_SUPPORT, WalkingMemory())
        self._derived = {name: self.DeclareDiscreteState(value) for name, value in derived.items()}
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        # The state decoded once per change (named view and enum), not in each of the
        # outputs that read it every tick.
        self._legs: dict[tuple[ControllerState, bool], tuple[np.ndarray, bool]] = {}
        self._decoded = self.DeclareCacheEntry(
            "decoded_state", ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._decode),
            {self.xd_ticket()})
        # The hull of both soles (support_polygon of both feet), once per tick for the support
        # polygon port in double support, desired_icp when stopped and the loading transitions.
        self._hull = self.DeclareCacheEntry(
            "double_support_polygon", ValueProducer(
                allocate=lambda: AbstractValue.Make(None),
                calc=lambda c, v: v.set_value(support_polygon(self._feet.Eval(c).polygons, _BOTH))),
            {self._feet.ticket()})
        state_only = {self.xd_ticket()}
        timed = {self.xd_ticket(), self.time_ticket()}
        feet_and_state = {self.xd_ticket(), self._feet.ticket()}
        # A scalar output is set by index (no np.atleast_1d array per read); the others are
        # arrays already.
        vec = lambda name, n, f, pre=state_only: self.DeclareVectorOutputPort(  # noqa: E731
            name, n, (lambda c, o: o.SetAtIndex(0, f(c))) if n == 1 else (lambda c, o: o.SetFromVector(f(c))),
            prerequisites_of_calc=pre)
        # Port order as before: controller_state, time_in_state, legs_in_stance, ...
        self.DeclareStateOutputPort("controller_state", self._derived["controller_state"])
        vec("time_in_state", 1, lambda c: c.get_time() - self._entered(c), timed)
        for name in ("legs_in_stance", "support_side", "swing_mode", "stepping", "steps_taken"):
            self.DeclareStateOutputPort(name, self._derived[name])
        vec("time_to_step", 1, self._time_to_step,
            {self.xd_ticket(), self.time_ticket(), self._feet.ticket(), self._target.ticket()})
        for name in ("toe_off", "after_recovery"):
            self.DeclareStateOutputPort(name, self._derived[name])
        vec("desired_icp", 2, self._desired_icp,
            {self.xd_ticket(), self._feet.ticket(), self._guide.ticket(), self._target.ticket(),
             self.time_ticket()})
        vec("stance_reference_point", 2, self._stance_reference, feet_and_state)
        vec("desired_pelvis_rpy", 3, self._pelvis_rpy,
            {self.xd_ticket(), self._feet.ticket(), self._target.ticket()})
        self.DeclareAbstractOutputPort("support_polygon", lambda: AbstractValue.Make(Polygon()),
                                       lambda c, o: o.set_value(self._support_polygon(c)),
                                       prerequisites_of_calc=feet_and_state)
        self.DeclareAbstractOutputPort("allowable_cop_regions", lambda: AbstractValue.Make([Polygon()]),
                                       lambda c, o: o.set_value(self._allowable(c)),
                                       prerequisites_of_calc=feet_and_state)
        self.DeclareAbstractOutputPort("foothold_regions", lambda: AbstractValue.Make([Polygon()]),
                                       lambda c, o: o.set_value(self._allowable(c, footholds=True)),
                                       prerequisites_of_calc={*feet_and_state, self._command.ticket()})

    def _decode(self, context, value):
        # Everything the outputs read of the state, once per update: when the state was
        # entered, the enum, the WalkingMemory (read-only: walking_transition copies it), the
        # legs in stance (as the support polygon's mask), whether one leg alone supports and
        # the support side.
        # The fields from one tolist() of the state (the same numbers as the named view's, as
        # Python floats).
        (s, entered, pre_swing_since, swing_since, closing, steps_taken, recovery, holding, outside_since,
         waited) = context.get_discrete_state(self._xd).value().tolist()
        state = ControllerState(int(round(s)))
        memory = WalkingMemory(pre_swing_since, swing_since, bool(closing), int(steps_taken),
                               bool(recovery), bool(holding), outside_since, bool(waited))
        # The legs follow from the state and whether pre-swing has begun: looked up, not
        # rebuilt and summed each update.
        key = (state, math.isnan(pre_swing_since))
        legs = self._legs.get(key)
        if legs is None:
            stance = legs_in_stance(state, memory)
            legs = self._legs[key] = (stance > 0.5, bool(stance.sum() == 1))
        value.set_value((entered, state, memory, legs[0], legs[1], state.support_side))

    def _entered(self, context) -> float:
        return self._decoded.Eval(context)[0]

    def _state(self, context) -> ControllerState:
        return self._decoded.Eval(context)[1]

    def _memory(self, context) -> WalkingMemory:
        return self._decoded.Eval(context)[2]

    def _desired_icp(self, context) -> np.ndarray:
        _, state, memory, _, _, side = self._decoded.Eval(context)
        if side is None:
            # Stopped: the centroid of the feet's hull, the one the support polygon port gives.
            return np.array(self._hull.Eval(context).centroid.coords[0])
        return desired_icp_for_walking(state, self._feet.Eval(context), memory, self._guide.Eval(context),
                                       self._params, self._target.Eval(context), context.get_time())

    def _time_to_step(self, context) -> float:
        _, state, memory, _, _, _ = self._decoded.Eval(context)
        if math.isnan(memory.swing_since):
            return self._params.min_swing_time
        left = max(0.0, memory.swing_since + self._params.min_swing_time - context.get_time())
        if not math.isfinite(self._swing_acceleration):
            return left
        if not state.single_support:
            return left
        target = self._target.Eval(context)
        if not math.isfinite(target[0]):
            return left
        feet = self._feet.Eval(context)
        swing = state.support_side.other
        return max(left, soonest_landing(feet.reference[swing, :2], feet.reference_velocity[swing, :2],
                                         target, self._swing_acceleration, self._touchdown_distance))

    def _support(self, context) -> tuple[ControllerState, Side | None, bool]:
        _, state, _, _, single, side = self._decoded.Eval(context)
        return state, side, single

    def _support_polygon(self, context) -> Polygon:
        legs = self._decoded.Eval(context)[3]
        polygons = self._feet.Eval(context).polygons
        if self._stones is None:
            return self._hull.Eval(context) if legs[0] and legs[1] else support_polygon(polygons, legs)
        return support_on_stones(polygons, legs, self._stones)

    def _allowable(self, context, footholds: bool = False) -> list[Polygon]:
        _, side, single = self._support(context)
        feet = self._feet.Eval(context)
        stance = side if single else None
        if self._stones is None:
            return allowable_cop_regions(feet.reference, feet.rotation, stance, self._params.min_step_width,
                                         self._size)
        return self._allowable_on_stones(context, feet, stance, footholds)

    def _allowable_on_stones(self, context, feet: FeetState, stance: Side | None, footholds: bool) -> list[Polygon]:
        # Near the stance foot (or the feet's middle in double support): the stone tops, where
        # the next CoP may be (Algorithm 1's A), or the footholds for a sole at the commanded
        # heading (the step's yaw on a straight course), where its reference point may be;
        # each cut to the no-cross-over region. That region is laid out along the commanded
        # heading, not the stance foot's yaw as on flat ground: the stance foot spins by up to
        # 0.2 rad as the swing starts, and its own yaw tilted the region's edge by 5 cm across
        # the next stone, cutting its foothold to a 2 cm strip on the outer side (the step
        # was moved 5 cm outward, and the wide stance fell a step later, seed 103).
        heading = float(self._command.Eval(context)[1])
        if stance is None:
            x, y = feet.reference[:, :2].mean(axis=0)
            A = unbounded_ground((float(x), float(y)), self._size)
        else:
            if footholds:
                return footholds_for_step(self._stones, feet.reference[stance, :2], heading, stance.other,
                                          self._params.min_step_width, self._size)
            x, y = feet.reference[stance, :2]
            A = [no_cross_over_region(feet.reference[stance, :2], heading, stance.other,
                                      self._params.min_step_width, self._size)]
        x, y = float(x), float(y)
        if footholds:
            return allowable_on_stones(A, self._stones.footholds_near(x, y, self._size, heading))
        return allowable_on_stones(A, self._stones.tops_near(x, y, self._size))

    def _stance_reference(self, context) -> np.ndarray:
        feet = self._feet.Eval(context)
        state, side, single = self._support(context)
        if single:
            return feet.reference[side, :2]
        # The mean of the two reference points, (a + b) / 2 on floats: numpy's mean of two
        # (one add, one divide).
        (x0, y0, _), (x1, y1, _) = feet.reference.tolist()
        return np.array([(x0 + x1) / 2.0, (y0 + y1) / 2.0])

    def _pelvis_rpy(self, context) -> np.ndarray:
        state, side, single = self._support(context)
        if not single:
            return np.zeros(3)      # relative to the feet's mean heading
        R = self._feet.Eval(context).rotation[side]
        stance_yaw = math.atan2(R[1, 0], R[0, 0])
        step_yaw = self._target.Eval(context)[2]
        turn = wrap_angle(step_yaw - stance_yaw) if math.isfinite(step_yaw) else 0.0
        yaw = stance_yaw + self._params.body_yaw_lead * turn
        # Roll toward the stance leg: positive roll lowers the left side.
        roll = -side.sign * self._params.body_roll
        return np.array([roll, 0.0, yaw])

    def _update(self, context, discrete_state):
        entered, state, memory, _, _, _ = self._decoded.Eval(context)
        t = context.get_time()
        feet = self._feet.Eval(context)
        swing_height = math.inf
        if state.single_support:
            swing_height = float(feet.reference[state.support_side.other, 2])
        speed, _ = self._command.Eval(context)
        moved = self._moved.HasValue(context) and self._moved.Eval(context)[0] > 0.5
        nxt, m = walking_transition(state, t - entered, t, self._icp.Eval(context), feet,
                                    memory, self._params, float(speed), swing_height,
                                    self._done.Eval(context)[0] > 0.5, moved, lambda: self._hull.Eval(context))
        # The WalkingMachineState, field by field in its order.
        discrete_state.set_value(self._xd, np.array([
            float(nxt), t if nxt != state else entered, m.pre_swing_since, m.swing_since, float(m.closing),
            float(m.steps_taken), float(m.recovery), float(m.holding), m.outside_since, float(m.waited)]))
        if _derived_key(nxt, m) != _derived_key(state, memory):
            for name, value in walking_derived_outputs(nxt, m).items():
                discrete_state.set_value(self._derived[name], value)
