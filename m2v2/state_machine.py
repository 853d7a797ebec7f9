"""The gait state machine (Sec. 4.1, Fig. 3), with the balancing task's transitions.

One structure for both tasks: the nine states of Fig. 3 (stop in double support, transfer to
either side, and the six walking states that pair one stance phase with one swing phase);
the task decides the actions and transition conditions. The balancing task (Sec. 5.1) uses
stop -> transfer -> mid stance/mid swing (balancing on one leg, the other foot held up).
"""

import enum
import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from shapely.geometry import Point, Polygon

SIDE_INDEX = {"left": 0, "right": 1}


class ControllerState(enum.IntEnum):
    """Controller state s (Fig. 3). Walking states are named '<stance side> <stance phase>,
    <swing side> <swing phase>'."""

    STOP_IN_DOUBLE_SUPPORT = 0
    TRANSFER_TO_LEFT = 1
    TRANSFER_TO_RIGHT = 2
    LEFT_LOADING_RIGHT_PRE_SWING = 3
    LEFT_MID_STANCE_RIGHT_MID_SWING = 4
    LEFT_TERMINAL_STANCE_RIGHT_TERMINAL_SWING = 5
    RIGHT_LOADING_LEFT_PRE_SWING = 6
    RIGHT_MID_STANCE_LEFT_MID_SWING = 7
    RIGHT_TERMINAL_STANCE_LEFT_TERMINAL_SWING = 8

    @property
    def support_side(self) -> int | None:
        """0 (left) or 1 (right) for the single-support or transfer side; None when stopped."""
        if self in (ControllerState.TRANSFER_TO_LEFT, ControllerState.LEFT_LOADING_RIGHT_PRE_SWING,
                    ControllerState.LEFT_MID_STANCE_RIGHT_MID_SWING,
                    ControllerState.LEFT_TERMINAL_STANCE_RIGHT_TERMINAL_SWING):
            return 0
        if self == ControllerState.STOP_IN_DOUBLE_SUPPORT:
            return None
        return 1

    @property
    def single_support(self) -> bool:
        """Whether only the support side's foot is loaded (mid and terminal stance)."""
        return self in (ControllerState.LEFT_MID_STANCE_RIGHT_MID_SWING,
                        ControllerState.LEFT_TERMINAL_STANCE_RIGHT_TERMINAL_SWING,
                        ControllerState.RIGHT_MID_STANCE_LEFT_MID_SWING,
                        ControllerState.RIGHT_TERMINAL_STANCE_LEFT_TERMINAL_SWING)

    def legs_in_stance(self) -> np.ndarray:
        """(2,) 1.0 for each leg in stance (left, right)."""
        if not self.single_support:
            return np.ones(2)
        out = np.zeros(2)
        out[self.support_side] = 1.0
        return out


def single_support_state(side: int) -> ControllerState:
    """The mid-stance state with `side` (0 left, 1 right) in stance."""
    return (ControllerState.LEFT_MID_STANCE_RIGHT_MID_SWING if side == 0
            else ControllerState.RIGHT_MID_STANCE_LEFT_MID_SWING)


def transfer_state(side: int) -> ControllerState:
    """Transfer-to-`side`."""
    return ControllerState.TRANSFER_TO_LEFT if side == 0 else ControllerState.TRANSFER_TO_RIGHT


@dataclass
class BalanceTaskParams:
    """The balancing task (Sec. 5.1). balance_side: 'left', 'right' or 'none' (stay in double
    support); balance_start [s]: when to start transferring the weight; transfer_tolerance
    [m]: the ICP must stay this close to the support foot's centroid for transfer_settle_time
    [s], and at least transfer_min_time [s] must have passed, before the other foot lifts
    (an ICP just passing through must not lift the foot); min_swing_time [s]:
    the shortest step (t_s,min - t while balancing, for the capture region)."""

    balance_side: str = "none"
    balance_start: float = 0.5
    transfer_tolerance: float = 0.01
    transfer_min_time: float = 1.0
    transfer_settle_time: float = 0.3
    min_swing_time: float = 0.4

    def validate(self) -> None:
        """Raises ValueError naming the bad field."""
        if self.balance_side not in ("left", "right", "none"):
            raise ValueError(f"balance.balance_side must be 'left', 'right' or 'none', got '{self.balance_side}'")
        for name in ("balance_start", "transfer_tolerance", "transfer_min_time",
                     "transfer_settle_time", "min_swing_time"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"balance.{name} must be a finite number >= 0, got {v}")


def support_polygon_of(state: ControllerState, feet_polygons: list[Polygon]) -> Polygon:
    """The support polygon in state `state`: the stance foot, or the hull of both feet."""
    if state.single_support:
        return feet_polygons[state.support_side]
    return feet_polygons[0].union(feet_polygons[1]).convex_hull


def desired_icp_for_balancing(state: ControllerState, feet_polygons: list[Polygon]) -> np.ndarray:
    """Sec. 4.5.3, balancing: the centroid of the support polygon in double support; the
    centroid of the (upcoming) support foot once transferring or balancing on it."""
    side = state.support_side
    target = support_polygon_of(state, feet_polygons) if side is None else feet_polygons[side]
    return np.array(target.centroid.coords[0])


def balance_transition(state: ControllerState, time_in_state: float, t: float, icp: np.ndarray,
                       feet_polygons: list[Polygon], settled_since: float,
                       params: BalanceTaskParams) -> tuple[ControllerState, float]:
    """The balancing task's next state (Fig. 3 with the balancing transitions).

    settled_since [s]: since when the ICP has been within tolerance of its target (NaN: it is
    not). Returns (next state, updated settled_since).
    """
    if state == ControllerState.STOP_IN_DOUBLE_SUPPORT:
        if params.balance_side != "none" and t >= params.balance_start and time_in_state > 0:
            return transfer_state(SIDE_INDEX[params.balance_side]), math.nan
        return state, math.nan
    if state in (ControllerState.TRANSFER_TO_LEFT, ControllerState.TRANSFER_TO_RIGHT):
        target = desired_icp_for_balancing(state, feet_polygons)
        if np.linalg.norm(icp - target) > params.transfer_tolerance:
            return state, math.nan
        settled_since = t if math.isnan(settled_since) else settled_since
        if (time_in_state >= params.transfer_min_time
                and t - settled_since >= params.transfer_settle_time):
            return single_support_state(state.support_side), math.nan
        return state, settled_since
    return state, math.nan


class StateMachine(LeafSystem):
    """Controller state s (Sec. 4.1) for the balancing task, kept in discrete state.

    Inputs: `feet` (abstract FeetState), `icp` (2) [m].
    Outputs (from the state; no direct feedthrough except where noted):
      `controller_state` (1, ControllerState value); `time_in_state` (1) [s];
      `legs_in_stance` (2: left, right), also the estimator's feet in contact;
      `support_side` (1: 0 left, 1 right, -1 none);
      `time_to_step` (1) [s]: t_s,min - t for the capture region;
      `desired_icp` (2) [m], `support_polygon` (abstract shapely Polygon) and
      `stance_reference_point` (2) [m] -- these three read `feet`.
    """

    def __init__(self, period: float, params: BalanceTaskParams = BalanceTaskParams()):
        super().__init__()
        params.validate()
        self._params = params
        self._feet = self.DeclareAbstractInputPort("feet", AbstractValue.Make(None))
        self._icp = self.DeclareVectorInputPort("icp", 2)
        # [state, time the state was entered, time the ICP settled (NaN: not settled)]
        self._xd = self.DeclareDiscreteState(
            np.array([float(ControllerState.STOP_IN_DOUBLE_SUPPORT), 0.0, math.nan]))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        state_only = {self.xd_ticket()}
        self.DeclareVectorOutputPort("controller_state", 1, lambda c, o: o.SetFromVector([self._x(c)[0]]),
                                     prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("time_in_state", 1, lambda c, o: o.SetFromVector(
            [c.get_time() - self._x(c)[1]]), prerequisites_of_calc={self.xd_ticket(), self.time_ticket()})
        self.DeclareVectorOutputPort("legs_in_stance", 2, lambda c, o: o.SetFromVector(
            self._state(c).legs_in_stance()), prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("support_side", 1, lambda c, o: o.SetFromVector(
            [-1.0 if self._state(c).support_side is None else float(self._state(c).support_side)]),
            prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("time_to_step", 1, lambda c, o: o.SetFromVector(
            [params.min_swing_time]), prerequisites_of_calc=state_only)
        # These read the feet but never the ICP, which is computed from them downstream.
        feet_and_state = {self.xd_ticket(), self._feet.ticket()}
        self.DeclareVectorOutputPort("desired_icp", 2, lambda c, o: o.SetFromVector(
            desired_icp_for_balancing(self._state(c), self._feet.Eval(c).polygons)),
            prerequisites_of_calc=feet_and_state)
        self.DeclareAbstractOutputPort("support_polygon", lambda: AbstractValue.Make(Polygon()),
                                       lambda c, o: o.set_value(support_polygon_of(
                                           self._state(c), self._feet.Eval(c).polygons)),
                                       prerequisites_of_calc=feet_and_state)
        self.DeclareVectorOutputPort("stance_reference_point", 2, self._stance_reference,
                                     prerequisites_of_calc=feet_and_state)

    def _x(self, context) -> np.ndarray:
        return context.get_discrete_state(self._xd).value()

    def _state(self, context) -> ControllerState:
        return ControllerState(int(round(self._x(context)[0])))

    def _stance_reference(self, context, output):
        feet = self._feet.Eval(context)
        side = self._state(context).support_side
        ref = feet.reference[:, :2].mean(axis=0) if side is None else feet.reference[side, :2]
        output.SetFromVector(ref)

    def _update(self, context, discrete_state):
        x = self._x(context)
        state, t = self._state(context), context.get_time()
        nxt, settled = balance_transition(state, t - x[1], t, self._icp.Eval(context),
                                          self._feet.Eval(context).polygons, x[2], self._params)
        entered = t if nxt != state else x[1]
        discrete_state.set_value(self._xd, np.array([float(nxt), entered, settled]))
