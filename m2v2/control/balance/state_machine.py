"""The gait state machine (Sec. 4.1, Fig. 3), with the balancing task's transitions.

One structure for both tasks: the nine states of Fig. 3 (stop in double support, transfer to
either side, and the six walking states that pair one stance phase with one swing phase);
the task decides the actions and transition conditions. The balancing task (Sec. 5.1) uses
stop -> transfer -> mid stance/mid swing (balancing on one leg, the other foot held up; a
recovery step once pushed) -> terminal stance/terminal swing -> stop at touchdown. A push in
double support (standing or in the transfer) starts a step too, on the foot the capture
regions favour (step_choice); a short first step (the footstep calculator's, for a push
toward the stance side) is followed by a second one with the other leg.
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
from m2v2.control import planar
from m2v2.control.balance.step_choice import StepCapturability, stance_for_capture
from m2v2.control.footsteps import allowable_cop_regions
from m2v2.control.gait import ControllerState, SwingMode, single_support_state, terminal_state, transfer_state
from m2v2.control.support_geometry import FeetState, support_polygon
from m2v2.model import Side


@dataclass
class BalanceTaskParams:
    """The balancing task (Sec. 5.1). balance_side: 'left', 'right' or 'none' (stay in double
    support); balance_start [s]: when to start transferring the weight; transfer_tolerance
    [m]: the ICP must stay this close to the support foot's centroid for transfer_settle_time
    [s], and at least transfer_min_time [s] must have passed, before the other foot lifts
    (an ICP just passing through must not lift the foot); min_swing_time [s]: the shortest
    step, t_s,min - t for the capture region; touchdown_height [m]: the swing sole's estimated
    height below which it has landed (the robot's own sensing, never the simulator's
    contacts), touchdown_timeout [s]: terminal swing ends at the latest after this long;
    touchdown_min_time [s]: a step's swing sole below touchdown_height at least this long
    after the step began has landed in mid swing too (inf: only in terminal swing). A
    sideways step that met the ground short of its target in mid swing used to be lifted
    again and swung on while the ICP ran out, and the robot fell (Monte Carlo cases 145 and
    14, BUILD_NOTES.md, "Sweeps and robustness"); at lift-off the sole is below the height,
    hence the time;
    min_step_width [m]: the swing foot's reference point keeps at least this far to its own
    side of the stance foot's (no cross-over steps, room between the feet); the allowable
    CoP region of Sec. 4.2 leaves out the strip up to min_step_width minus the footstep
    calculator's region margin, since a step is always kept that margin inside the capture
    region (StateMachine's allowable_margin);
    transfer_timeout [s]: after this long in the transfer the other foot lifts once the ICP
    is inside the support foot at all (on a robot off its nominal model the biased, noisy
    estimate may never stay within transfer_tolerance for transfer_settle_time unbroken);
    double_support_step_delay [s], double_support_step_margin [m]: in double support (standing
    or transferring, before any step) the robot steps once the ICP is more than the margin
    outside the support polygon, after the delay into the state. Not after a recovery step:
    then the estimated ICP is off by centimetres for a while (the recovery step's foot roll
    and the body's yaw, see "Balancing push recovery"), and stepping again on it fell where
    standing recovered (25 N s forward, 0.05 s). second_step_delay [s]: after the touchdown
    of a short first step the second step starts this long into double support if the ICP
    is then out of the support polygon by the margin (the rule above, for the step owed).
    transfer_lift_height [m]: in the transfer, the unloading foot's contact reference point
    this far above the support foot's (leg kinematics alone) has left the ground or tipped
    onto an edge, and the transfer is over whatever the ICP: with the leg unloaded only the
    leg's gravity compensation acts on it, from the nominal model, so on a robot whose true
    leg is lighter the foot floats up; left a stance foot, it dragged the pelvis estimate
    with it (BUILD_NOTES.md, "Sweeps and robustness")."""

    balance_side: str = "none"
    balance_start: float = 0.5
    transfer_tolerance: float = 0.01
    transfer_min_time: float = 1.0
    transfer_settle_time: float = 0.3
    min_swing_time: float = 0.4
    touchdown_height: float = 0.008
    touchdown_timeout: float = 0.4
    touchdown_min_time: float = 0.2
    min_step_width: float = 0.15
    transfer_timeout: float = 2.5
    double_support_step_delay: float = 0.2
    double_support_step_margin: float = 0.01
    second_step_delay: float = 0.05
    transfer_lift_height: float = 0.01

    def validate(self, where: str = "balance") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        check.choice(where, "balance_side", self.balance_side, ("left", "right", "none"))
        for name in ("balance_start", "transfer_tolerance", "transfer_min_time",
                     "transfer_settle_time", "min_swing_time", "touchdown_height",
                     "touchdown_timeout", "touchdown_min_time", "min_step_width", "transfer_timeout",
                     "double_support_step_delay", "double_support_step_margin", "second_step_delay",
                     "transfer_lift_height"):
            check.nonnegative(where, name, getattr(self, name))


def support_polygon_of(state: ControllerState, feet_polygons: list[Polygon]) -> Polygon:
    """The support polygon in state `state`: the stance foot, or the hull of both feet."""
    return support_polygon(feet_polygons, state.legs_in_stance() > 0.5)


def desired_icp_for_balancing(state: ControllerState, feet_polygons: list[Polygon]) -> np.ndarray:
    """Sec. 4.5.3, balancing: the centroid of the support polygon in double support; the
    centroid of the (upcoming) support foot once transferring or balancing on it."""
    side = state.support_side
    target = support_polygon_of(state, feet_polygons) if side is None else feet_polygons[side]
    return np.array(target.centroid.coords[0])


def _support_of(state: ControllerState, feet: FeetState) -> Polygon:
    """support_polygon_of the feet, with the choice of soles made from the state directly (no
    legs_in_stance array): the stance sole, else support_polygon's hull of both (GEOS's union
    and hull of the two soles, ~5 us: cheaper than the same hull from the corners in Python
    and a Polygon built from its list, ~60 us together)."""
    polygons = feet.polygons
    if state.single_support:
        return polygons[state.support_side]
    return support_polygon(polygons, _BOTH_FEET)


_BOTH_FEET = (True, True)


def _desired_icp_of(state: ControllerState, feet: FeetState, support: Polygon | None = None) -> np.ndarray:
    """desired_icp_for_balancing, the stance foot's centroid from the feet's corners (equal to
    it to the bit); in double support the centroid of `support` (the support polygon
    _support_of gives, when the caller already has it)."""
    side = state.support_side
    if feet.corners is None:
        return desired_icp_for_balancing(state, feet.polygons)
    if side is not None:
        return np.array(feet.centroid(side))
    return np.array((support if support is not None else _support_of(state, feet)).centroid.coords[0])


def _distance_to_convex(V: planar.Vertices, x: float, y: float) -> float:
    """Distance [m] from (x, y) to convex CCW polygon V (0 inside)."""
    if planar.covers(V, x, y):
        return 0.0
    px, py = planar.nearest_boundary_point(V, x, y)
    return math.hypot(px - x, py - y)


@dataclass
class BalanceMemory:
    """What the balancing transitions remember besides the state: since when the ICP has been
    settled (NaN: not), when the step started (NaN: no step), how many steps were taken, and
    the stance foot of the second step owed after a short first one (the foot that short
    step put down; None: no step owed)."""

    settled_since: float = math.nan
    step_start: float = math.nan
    steps_taken: int = 0
    second_step_stance: Side | None = None


def swing_mode_of(state: ControllerState, memory: BalanceMemory) -> SwingMode:
    """What the swing leg does in this state of the balancing task."""
    if not state.single_support:
        return SwingMode.NONE
    if state in (ControllerState.LEFT_TERMINAL_STANCE_RIGHT_TERMINAL_SWING,
                 ControllerState.RIGHT_TERMINAL_STANCE_LEFT_TERMINAL_SWING):
        return SwingMode.TERMINAL
    return SwingMode.HOLD if math.isnan(memory.step_start) else SwingMode.STEP


def stance_for_a_step(feet_polygons: list[Polygon], icp: np.ndarray) -> Side:
    """Which foot to stand on when the ICP has left the double-support polygon: the one
    nearer the ICP among those that leave it on the other (swing) leg's side, so the step
    goes outward and never crosses over (a push to the left is a step with the left leg)."""
    centres = [np.array(f.centroid.coords[0]) for f in feet_polygons]
    left = centres[Side.LEFT] - centres[Side.RIGHT]
    left /= max(float(np.linalg.norm(left)), 1e-9)
    p = Point(icp)
    candidates = [s for s in Side if float((np.asarray(icp) - centres[s]) @ left) * s.other.sign >= 0.0]
    return min(candidates or list(Side), key=lambda s: feet_polygons[s].distance(p))


def balance_transition(state: ControllerState, time_in_state: float, t: float, icp: np.ndarray,
                       feet_polygons: list[Polygon], memory: BalanceMemory, params: BalanceTaskParams,
                       swing_sole_height: float = math.inf, trajectory_done: bool = False,
                       short_step: bool = False, choose_stance: Callable[[], Side | None] | None = None,
                       feet: FeetState | None = None, unloading_lift: float = -math.inf,
                       transfer_target: Callable[[], np.ndarray] | None = None
                       ) -> tuple[ControllerState, BalanceMemory]:
    """The balancing task's next state (Fig. 3 with the balancing transitions, Sec. 5.1):
    stop -> transfer -> one-leg balance (mid stance, swing leg held) -> a step once the ICP
    leaves the stance foot (mid swing) -> terminal swing once the swing trajectory is done ->
    stop in double support at touchdown. A push that takes the ICP out of the double-support
    polygon (standing or transferring) starts a step at once, on the foot `choose_stance()`
    returns (the capture regions' choice) or, if that is None or not given,
    stance_for_a_step's. short_step: the footstep calculator's flag that the step under way is
    the short first of two; at its touchdown the second step is owed, standing on the foot
    just put down, and taken after second_step_delay if the ICP is still out of the support
    polygon. feet: the FeetState the polygons came from, if any: then the geometric tests run
    on its corners (planar.py's closed forms; shapely's answers but for ties within ~1e-12 m).
    unloading_lift [m]: in the transfer, the height of the unloading foot's contact reference
    point above the support foot's; past transfer_lift_height that foot has left the ground
    and the robot stands on the support foot (then steps at once if the ICP is outside it).
    transfer_target: returns desired_icp_for_balancing in the transfer (the caller's, when it
    has it; None: computed here). Returns (next state, updated memory)."""
    fast = feet is not None and feet.corners is not None
    ix, iy = float(icp[0]), float(icp[1])

    def covers(side: Side) -> bool:
        return planar.covers(feet.vertices(side), ix, iy) if fast else feet_polygons[side].covers(Point(icp))

    m = BalanceMemory(memory.settled_since, memory.step_start, memory.steps_taken, memory.second_step_stance)
    if not state.single_support:
        if fast:
            hull = planar.convex_hull(feet.vertices(Side.LEFT) + feet.vertices(Side.RIGHT))
            distance = _distance_to_convex(hull, ix, iy)
        else:
            distance = support_polygon_of(state, feet_polygons).distance(Point(icp))
        outside = distance > params.double_support_step_margin
        if m.second_step_stance is not None:
            if time_in_state >= params.second_step_delay:
                stance, m.second_step_stance = m.second_step_stance, None
                if outside:   # the step that captures, with the leg the short step freed
                    m.settled_since, m.step_start = math.nan, t
                    return single_support_state(stance), m
        elif m.steps_taken == 0 and time_in_state >= params.double_support_step_delay and outside:
            # Pushed out of double support (standing or transferring): step now (Sec. 4.2:
            # the robot is not 0-step capturable).
            m.settled_since, m.step_start = math.nan, t
            stance = choose_stance() if choose_stance is not None else None
            return single_support_state(stance if stance is not None else stance_for_a_step(feet_polygons, icp)), m
    if state == ControllerState.STOP_IN_DOUBLE_SUPPORT:
        if (params.balance_side != "none" and m.steps_taken == 0 and t >= params.balance_start
                and time_in_state > 0):
            return transfer_state(Side.from_name(params.balance_side)), m
        return state, m
    if state in (ControllerState.TRANSFER_TO_LEFT, ControllerState.TRANSFER_TO_RIGHT):
        target = (transfer_target() if transfer_target is not None
                  else _desired_icp_of(state, feet) if fast else desired_icp_for_balancing(state, feet_polygons))
        if unloading_lift > params.transfer_lift_height:
            # The unloaded foot is off the ground: it is a swing foot now, held by the swing
            # controller; kept in stance, nothing holds it and the estimator anchors on it.
            m.settled_since = math.nan
            return single_support_state(state.support_side), m
        if time_in_state >= params.transfer_timeout and covers(state.support_side):
            m.settled_since = math.nan
            return single_support_state(state.support_side), m
        if np.linalg.norm(icp - target) > params.transfer_tolerance:
            m.settled_since = math.nan
            return state, m
        m.settled_since = t if math.isnan(m.settled_since) else m.settled_since
        if time_in_state >= params.transfer_min_time and t - m.settled_since >= params.transfer_settle_time:
            m.settled_since = math.nan
            return single_support_state(state.support_side), m
        return state, m
    side = state.support_side
    if state == single_support_state(side):
        if math.isnan(m.step_start):
            if not covers(side):
                m.step_start = t      # pushed: the ICP left the foot, step now
            return state, m
        if swing_sole_height <= params.touchdown_height and t - m.step_start >= params.touchdown_min_time:
            return _landed(side, m, short_step)    # met the ground early, in mid swing
        if trajectory_done:
            return terminal_state(side), m
        return state, m
    # terminal stance / terminal swing: wait for the foot to land
    if swing_sole_height <= params.touchdown_height or time_in_state >= params.touchdown_timeout:
        return _landed(side, m, short_step)
    return state, m


def _landed(side: Side, m: BalanceMemory, short_step: bool) -> tuple[ControllerState, BalanceMemory]:
    """The step from stance `side` has landed: stop in double support, the step counted."""
    m.step_start = math.nan
    m.steps_taken += 1
    # Only a first step is ever short; the second stands on the foot it put down.
    m.second_step_stance = side.other if short_step and m.steps_taken == 1 else None
    return ControllerState.STOP_IN_DOUBLE_SUPPORT, m


def _derived_outputs(state: ControllerState, memory: BalanceMemory) -> dict[str, np.ndarray]:
    """The state machine's outputs that follow from its state alone (StateMachine's
    state output ports): controller_state, legs_in_stance, support_side, swing_mode, stepping."""
    side = state.support_side
    return {"controller_state": np.array([float(state)]),
            "legs_in_stance": state.legs_in_stance(),
            "support_side": np.array([-1.0 if side is None else float(side)]),
            "swing_mode": np.array([float(swing_mode_of(state, memory))]),
            "stepping": np.array([float(not math.isnan(memory.step_start))])}


#: The state machine's discrete state: the controller state s, when it was entered [s], and
#: the BalanceMemory (settled since, step start [s], steps taken, the owed second step's
#: stance: Side value, -1 none).
MachineState = namedview("MachineState", ["state", "entered", "settled_since", "step_start", "steps_taken",
                                          "second_step_stance"])


class StateMachine(LeafSystem):
    """Controller state s (Sec. 4.1) for the balancing task, kept in discrete state
    (MachineState).

    Inputs: `feet` (abstract FeetState), `icp` (2) [m], `trajectory_done` (1, the swing
      controller's), `short_step` (1, the footstep calculator's; unconnected reads 0).
    capturability: the 3D-LIPM numbers by which a step out of double support picks its
      stance foot (step_choice.stance_for_capture); None: stance_for_a_step's rule.
    Outputs (from the state; no direct feedthrough except where noted):
      `controller_state` (1, ControllerState value); `time_in_state` (1) [s];
      `legs_in_stance` (2: left, right), also the estimator's feet in contact;
      `support_side` (1: Side value, -1 none); `swing_mode` (1, SwingMode);
      `stepping` (1: 1 while a recovery step is under way); `steps_taken` (1);
      `short_step_allowed` (1: 1 before the first recovery step, which alone may be the short
      first of two -- the second must be the step that captures, never another short one);
      `time_to_step` (1) [s]: t_s,min - t for the capture region;
      `desired_icp` (2) [m], `support_polygon` (abstract shapely Polygon),
      `allowable_cop_regions` (abstract list of Polygons: no cross-over steps) and
      `stance_reference_point` (2) [m] -- these read `feet`.
    """

    def __init__(self, period: float, params: BalanceTaskParams = BalanceTaskParams(),
                 allowable_size: float = 1.0, allowable_margin: float = 0.0,
                 capturability: StepCapturability | None = None):
        super().__init__()
        params.validate()
        self._params = params
        self._size = allowable_size
        self._allowable_width = params.min_step_width - allowable_margin
        self._capturability = capturability
        self._feet = self.DeclareAbstractInputPort("feet", AbstractValue.Make(None))
        self._icp = self.DeclareVectorInputPort("icp", 2)
        self._done = self.DeclareVectorInputPort("trajectory_done", 1)
        self._short = self.DeclareVectorInputPort("short_step", 1)
        x0 = MachineState(np.zeros(len(MachineState._fields)))
        x0.state, x0.entered = float(ControllerState.STOP_IN_DOUBLE_SUPPORT), 0.0
        x0.settled_since, x0.step_start, x0.steps_taken, x0.second_step_stance = math.nan, math.nan, 0.0, -1.0
        self._xd = self.DeclareDiscreteState(x0[:])
        # The outputs that are functions of the state alone, kept in discrete state of their
        # own and written by the update when they change: state output ports, so no Python
        # runs when they are read (each is read every tick, and logged).
        derived = _derived_outputs(ControllerState.STOP_IN_DOUBLE_SUPPORT, BalanceMemory())
        self._derived = {name: self.DeclareDiscreteState(value) for name, value in derived.items()}
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        # The state decoded once per change (named view and enum), not in each of the
        # outputs that read it every tick.
        self._decoded = self.DeclareCacheEntry(
            "decoded_state", ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._decode),
            {self.xd_ticket()})
        state_only = {self.xd_ticket()}
        # Scalar outputs set by index (no np.atleast_1d array per read).
        vec = lambda name, n, f, pre=state_only: self.DeclareVectorOutputPort(  # noqa: E731
            name, n, (lambda c, o: o.SetAtIndex(0, f(c))) if n == 1 else (lambda c, o: o.SetFromVector(f(c))),
            prerequisites_of_calc=pre)
        self.DeclareStateOutputPort("controller_state", self._derived["controller_state"])
        vec("time_in_state", 1, lambda c: c.get_time() - self._decoded.Eval(c)[0],
            {self.xd_ticket(), self.time_ticket()})
        for name in ("legs_in_stance", "support_side", "swing_mode", "stepping"):
            self.DeclareStateOutputPort(name, self._derived[name])
        vec("steps_taken", 1, lambda c: self._decoded.Eval(c)[3])
        vec("short_step_allowed", 1, lambda c: float(self._decoded.Eval(c)[3] == 0))
        vec("time_to_step", 1, self._time_to_step, {self.xd_ticket(), self.time_ticket()})
        # These read the feet but never the ICP, which is computed from them downstream.
        feet_and_state = {self.xd_ticket(), self._feet.ticket()}
        # The support polygon once per tick for its port and, in double support, desired_icp
        # (the hull's centroid).
        self._support = self.DeclareCacheEntry(
            "support_polygon_of_state", ValueProducer(
                allocate=lambda: AbstractValue.Make(None),
                calc=lambda c, v: v.set_value(_support_of(self._state(c), self._feet.Eval(c)))),
            feet_and_state)
        # desired_icp once per tick for its port and, in the transfer, the update's target.
        self._desired = self.DeclareCacheEntry(
            "desired_icp", ValueProducer(allocate=lambda: AbstractValue.Make(None),
                                         calc=lambda c, v: v.set_value(self._desired_icp(c))),
            feet_and_state)
        self.DeclareVectorOutputPort("desired_icp", 2, lambda c, o: o.SetFromVector(
            self._desired.Eval(c)), prerequisites_of_calc={self._desired.ticket()})
        self.DeclareAbstractOutputPort("support_polygon", lambda: AbstractValue.Make(Polygon()),
                                       lambda c, o: o.set_value(self._support.Eval(c)),
                                       prerequisites_of_calc={self._support.ticket()})
        self.DeclareAbstractOutputPort("allowable_cop_regions", lambda: AbstractValue.Make([Polygon()]),
                                       lambda c, o: o.set_value(self._allowable(c)),
                                       prerequisites_of_calc=feet_and_state)
        self.DeclareVectorOutputPort("stance_reference_point", 2, self._stance_reference,
                                     prerequisites_of_calc=feet_and_state)

    def _decode(self, context, value):
        # Everything the outputs and the update read of the state, once per update: when it
        # was entered, the enum, the BalanceMemory (read-only: balance_transition copies it)
        # and the steps taken [-] as the state's number, from one tolist() of the state (the
        # named view's numbers, as Python floats).
        s, entered, settled_since, step_start, steps_taken, second = (
            context.get_discrete_state(self._xd).value().tolist())
        memory = BalanceMemory(settled_since, step_start, int(steps_taken),
                               None if second < 0 else Side(int(round(second))))
        value.set_value((entered, ControllerState(int(round(s))), memory, steps_taken))

    def _desired_icp(self, context) -> np.ndarray:
        state, feet = self._decoded.Eval(context)[1], self._feet.Eval(context)
        if feet.corners is None or state.support_side is not None:
            return _desired_icp_of(state, feet)
        return _desired_icp_of(state, feet, self._support.Eval(context))

    def _state(self, context) -> ControllerState:
        return self._decoded.Eval(context)[1]

    def _time_to_step(self, context) -> float:
        step_start = self._decoded.Eval(context)[2].step_start
        if math.isnan(step_start):
            return self._params.min_swing_time
        return max(0.0, step_start + self._params.min_swing_time - context.get_time())

    def _allowable(self, context) -> list[Polygon]:
        state, feet = self._state(context), self._feet.Eval(context)
        return allowable_cop_regions(feet.reference, feet.rotation,
                                     state.support_side if state.single_support else None,
                                     self._allowable_width, self._size)

    def _stance_reference(self, context, output):
        feet = self._feet.Eval(context)
        side = self._state(context).support_side
        if side is None:
            # The mean of the two reference points, (a + b) / 2 on floats: numpy's mean of
            # two (one add, one divide).
            (x0, y0, _), (x1, y1, _) = feet.reference.tolist()
            # (set by index: a tuple costs ~0.6 us more to convert)
            output.SetAtIndex(0, (x0 + x1) / 2.0)
            output.SetAtIndex(1, (y0 + y1) / 2.0)
        else:
            output.SetFromVector(feet.reference[side, :2])

    def _update(self, context, discrete_state):
        entered, state, memory, _ = self._decoded.Eval(context)
        t = context.get_time()
        feet = self._feet.Eval(context)
        swing_height, lift = math.inf, -math.inf
        if state.single_support:
            swing_height = float(feet.reference[state.support_side.other, 2])
        elif state.support_side is not None:   # the transfer: how far the unloading foot rose
            lift = float(feet.reference[state.support_side.other, 2] - feet.reference[state.support_side, 2])
        icp = self._icp.Eval(context)
        short = self._short.HasValue(context) and self._short.Eval(context)[0] > 0.5
        choose = None
        if self._capturability is not None and not state.single_support:  # only double support steps by it
            c, width = self._capturability, self._allowable_width
            choose = lambda: stance_for_capture(feet.polygons, feet.reference, feet.rotation, icp,  # noqa: E731
                                                width, self._params.min_swing_time, c)
        nxt, m = balance_transition(state, t - entered, t, icp, feet.polygons, memory, self._params,
                                    swing_height, self._done.Eval(context)[0] > 0.5, short, choose, feet, lift,
                                    lambda: self._desired.Eval(context))
        # The MachineState's fields in order.
        discrete_state.set_value(self._xd, np.array([
            float(nxt), t if nxt != state else entered, m.settled_since, m.step_start, float(m.steps_taken),
            -1.0 if m.second_step_stance is None else float(m.second_step_stance)]))
        if (nxt != state or math.isnan(m.step_start) != math.isnan(memory.step_start)):
            for name, value in _derived_outputs(nxt, m).items():
                discrete_state.set_value(self._derived[name], value)
