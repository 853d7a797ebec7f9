"""ZMP-preview walking, the numerics (Kajita et al. 2003; Tedrake et al. 2015): footsteps
planned once from the commanded gait, the desired ZMP trajectory through them, the LIPM's
optimal CoM plan and CoM-acceleration feedback (Drake's ZmpPlanner), and the timed gait
phases that go with the plan. The LeafSystems are in m2v2.control.zmp.preview and .sequencer.

The timeline of a plan (every time fixed when the plan is made):

    [0, walk_start)                    stand; ZMP at the midpoint of the feet' reference points
    [walk_start, walk_start + transfer) shift the ZMP onto the first stance foot (both feet down)
    per step k, single support [lift_off_k, touchdown_k): pre-swing for pre_swing_time (the
                                       swing foot still down, unloaded), then the swing; the ZMP
                                       stays at the stance foot's contact reference point
                double support [touchdown_k, touchdown_k + double_support_time): the ZMP moves
                                       linearly to the new stance foot's reference point
    after the closing step's touchdown  the ZMP moves to the midpoint of the feet and stays

No step is ever adjusted: that is what makes it the baseline of the paper's controller.
"""

import bisect
import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.planning import ZmpPlanner
from pydrake.trajectories import PiecewisePolynomial

from m2v2 import params as check
from m2v2.control.footsteps import reference_offset
from m2v2.control.gait import ControllerState, SwingMode, single_support_state, terminal_state, transfer_state
from m2v2.control.walking.commands import WalkSchedule
from m2v2.control.walking.footstep_calculator import WalkingStepParams, walking_step
from m2v2.model import GRAVITY, Side


@dataclass
class ZmpGaitParams:
    """The fixed gait schedule and the LQR's weights (ours; the paper has no baseline).

    first_stance: 'left' or 'right', the first stance leg; start_speed [m/s]: a command above
    this walks (at or below it the next step closes beside the stance foot); transfer_time
    [s]: the first shift of the ZMP onto the first stance foot; single_support_time [s]: from
    lift-off to touchdown, pre-swing included; pre_swing_time [s]: its first part, the
    walking controller's constant-hip-torque pre-swing (the foot still down, unloaded);
    double_support_time [s]: the ZMP's shift from one foot to the next; final_hold_time [s]:
    how long the plan holds the last ZMP after the stop (the LQR's horizon beyond the last
    step); max_steps: the longest plan (a schedule that never stops);
    touchdown_height [m], touchdown_min_time [s]: a swing foot whose estimated sole height is
    below touchdown_height at least touchdown_min_time into the swing has landed (the walking
    controller's rule): it is loaded from then on, even before its scheduled touchdown (a
    foot that lands early and is still swung pushes the robot back: measured, BUILD_NOTES.md);
    zmp_forward_shift [m]: in single support the ZMP runs from this far behind to this far
    ahead of the stance foot's contact reference point (0: held at it);
    qy, r: the LQR's weights on the ZMP error and on the CoM acceleration, L = qy |y - y_d|^2
    + r |u|^2 (Drake's defaults are 1 and 0.1; at 0.1 the planned CoP of this gait leaves the
    desired ZMP by up to 16 cm, at 1e-3 by 1.4 cm, in the LIPM alone);
    z0 [m]: the LIPM height (None: the model's standing CoM height).

    Defaults: the walking controller's gait as measured on `walk.yaml` (0.30 m steps, about
    0.9 s a step): its footstep parameters give the length (gain x speed) and width, and
    0.75 s + 0.15 s is its swing (0.05 s pre-swing and the 0.7 s bang-zero-bang swing of
    0.6 m) and loading.
    """

    first_stance: str = "left"
    start_speed: float = 0.02
    transfer_time: float = 0.6
    single_support_time: float = 0.75
    pre_swing_time: float = 0.05
    double_support_time: float = 0.15
    final_hold_time: float = 3.0
    max_steps: int = 200
    zmp_forward_shift: float = 0.0
    touchdown_height: float = 0.008
    touchdown_min_time: float = 0.2
    qy: float = 1.0
    r: float = 1e-3
    z0: float | None = None

    def validate(self, where: str = "gait") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        check.choice(where, "first_stance", self.first_stance, ("left", "right"))
        check.nonnegative(where, "start_speed", self.start_speed)
        for name in ("transfer_time", "single_support_time", "double_support_time", "final_hold_time"):
            check.positive(where, name, getattr(self, name))
        check.number(where, "pre_swing_time", self.pre_swing_time, lo=0.0, hi=self.single_support_time)
        check.integer(where, "max_steps", self.max_steps, lo=0)
        check.number(where, "zmp_forward_shift", self.zmp_forward_shift, lo=0.0, hi=0.1)
        check.nonnegative(where, "touchdown_height", self.touchdown_height)
        check.nonnegative(where, "touchdown_min_time", self.touchdown_min_time)
        check.positive(where, "qy", self.qy)
        check.positive(where, "r", self.r)
        if self.z0 is not None:
            check.positive(where, "z0", self.z0)


@dataclass(frozen=True)
class PlannedStep:
    """One step of the plan: the swing leg `side`, its landing contact reference point (2,)
    [m] and yaw [rad], when it lifts off and touches down [s], and whether it closes the walk."""

    side: Side
    reference: np.ndarray
    yaw: float
    lift_off: float
    touchdown: float
    closing: bool

    @property
    def ankle(self) -> np.ndarray:
        """The step target as the swing controller takes it: (ankle x, y [m], yaw [rad])."""
        xy = self.reference - reference_offset(self.yaw)
        return np.array([xy[0], xy[1], self.yaw])


@dataclass
class ZmpWalkPlan:
    """A whole walk, planned once: the initial feet (references (2, 2) [m], yaws (2,) [rad],
    by Side), the first stance leg, the steps, the desired ZMP y_d(t) (2) and the LQR on the
    LIPM that tracks it (ZmpPlanner, already planned), the times that bound the gait, and per
    step its touchdown time and its stance foot's planned yaw."""

    initial_reference: np.ndarray
    initial_yaw: np.ndarray
    first_stance: Side
    walk_start: float
    steps: list[PlannedStep]
    zmp: PiecewisePolynomial
    planner: ZmpPlanner
    pre_swing_time: float
    double_support_time: float
    end_time: float
    touchdowns: list[float] = field(default_factory=list)
    stance_yaws: list[float] = field(default_factory=list)

    def __post_init__(self):
        # Looked up every tick by step index, so made once here.
        self.touchdowns = [s.touchdown for s in self.steps]
        self.stance_yaws = [float(self.feet_at_step(k)[1][s.side.other]) for k, s in enumerate(self.steps)]

    @property
    def walks(self) -> bool:
        """Whether the plan has any step."""
        return bool(self.steps)

    @property
    def stop_time(self) -> float:
        """When the last double support ends (after it: stopped) [s]; inf without steps."""
        return self.steps[-1].touchdown + self.double_support_time if self.steps else math.inf

    def feet_at_step(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The feet's references (2, 2) and yaws (2,) once the first k steps have landed."""
        ref, yaw = self.initial_reference.copy(), self.initial_yaw.copy()
        for s in self.steps[:k]:
            ref[s.side], yaw[s.side] = s.reference, s.yaw
        return ref, yaw


def walk_start_time(schedule: WalkSchedule, start_speed: float) -> float:
    """The first time [s] the schedule's speed (linear between keyframes) exceeds
    `start_speed`, inf if never."""
    frames = schedule.keyframes
    for k, f in enumerate(frames):
        if f.speed > start_speed:
            if k == 0:
                return f.time
            a = frames[k - 1]
            # where the ramp from a to f crosses start_speed (a.speed <= start_speed < f.speed)
            return a.time + (start_speed - a.speed) / (f.speed - a.speed) * (f.time - a.time)
    return math.inf


def schedule_at(traj: PiecewisePolynomial, t: float) -> tuple[float, float]:
    """(speed, heading) of a WalkSchedule's trajectory at t, held outside its keyframes."""
    t = min(max(t, traj.start_time()), traj.end_time())
    speed, heading = traj.value(t)[:, 0]
    return float(speed), float(heading)


def plan_footsteps(reference: np.ndarray, yaw: np.ndarray, schedule: WalkSchedule, gait: ZmpGaitParams,
                   footstep: WalkingStepParams) -> tuple[float, list[PlannedStep]]:
    """Footsteps from the commanded gait, once (Sec. 4.3.2's initial step, never adjusted):
    each step is planned at its lift-off from the stance foot's planned place and the
    schedule's speed and heading then (length = footstep.step_time_gain x speed, constant
    width, yaw toward the heading by at most max_turn); a speed at or below start_speed makes
    the step a closing one, beside the stance foot, and ends the walk.

    reference (2, 2) [m], yaw (2,) [rad]: the feet's contact reference points and yaws now,
    by Side. Returns (walk start time [s], steps)."""
    g = gait
    start = walk_start_time(schedule, g.start_speed)
    if not math.isfinite(start) or g.max_steps == 0:
        return start, []
    traj = schedule.trajectory()
    ref, yaws = np.array(reference, dtype=float)[:, :2].copy(), np.array(yaw, dtype=float).copy()
    stance = Side.from_name(g.first_stance)
    lift_off = start + g.transfer_time
    steps = []
    for k in range(g.max_steps):
        speed, heading = schedule_at(traj, lift_off)
        closing = speed <= g.start_speed or k == g.max_steps - 1
        swing = stance.other
        target, target_yaw = walking_step(ref[stance], yaws[stance], swing, 0.0 if closing else speed,
                                          heading, footstep)
        touchdown = lift_off + g.single_support_time
        steps.append(PlannedStep(swing, target, target_yaw, lift_off, touchdown, closing))
        ref[swing], yaws[swing] = target, target_yaw
        if closing:
            break
        stance, lift_off = swing, touchdown + g.double_support_time
    return start, steps


def foot_axis(yaw: float) -> np.ndarray:
    """The unit forward axis (2,) of a level foot at `yaw`."""
    return np.array([math.cos(yaw), math.sin(yaw)])


def zmp_knots(reference: np.ndarray, yaw: np.ndarray, first_stance: Side, walk_start: float,
              steps: list[PlannedStep], gait: ZmpGaitParams) -> tuple[np.ndarray, np.ndarray]:
    """The desired ZMP's knots (times (n,) [s], points (2, n) [m]), joined by straight lines:
    the feet's midpoint while standing, the stance foot's reference point in single support
    (moved from zmp_forward_shift behind it to as far ahead), linear shifts in double support,
    the midpoint of the final feet after the closing step, held final_hold_time."""
    ref = np.array(reference, dtype=float)[:, :2].copy()
    yaws = np.array(yaw, dtype=float).copy()
    mid = ref.mean(axis=0)
    times, points = [0.0], [mid]
    if not steps:
        return np.array([0.0, gait.final_hold_time]), np.column_stack([mid, mid])
    shift = gait.zmp_forward_shift
    times.append(walk_start)
    points.append(mid)
    stance = first_stance
    for s in steps:
        # The ZMP is on the stance foot by lift-off, and leaves it at touchdown.
        axis = foot_axis(yaws[stance])
        times += [s.lift_off, s.touchdown]
        points += [ref[stance] - shift * axis, ref[stance] + shift * axis]
        ref[s.side], yaws[s.side] = s.reference, s.yaw
        stance = s.side
    # After the closing step: into the middle of the feet, and held there.
    end = steps[-1].touchdown + gait.double_support_time
    times += [end, end + gait.final_hold_time]
    points += [ref.mean(axis=0)] * 2
    return np.array(times), np.column_stack(points)


def make_plan(reference: np.ndarray, yaw: np.ndarray, com: np.ndarray, com_velocity: np.ndarray,
              schedule: WalkSchedule, gait: ZmpGaitParams, footstep: WalkingStepParams, z0: float) -> ZmpWalkPlan:
    """The whole walk (module docstring): footsteps, desired ZMP, and ZmpPlanner's LQR on the
    LIPM of height z0 [m] from the CoM's x-y position (com, 2 or 3) [m] and velocity [m/s] now
    (Tedrake et al. 2015: the time-varying cost-to-go, so the policy holds for any state)."""
    first = Side.from_name(gait.first_stance)
    reference = np.array(reference, dtype=float)[:, :2]
    yaw = np.array(yaw, dtype=float)
    start, steps = plan_footsteps(reference, yaw, schedule, gait, footstep)
    times, points = zmp_knots(reference, yaw, first, start, steps, gait)
    zmp = PiecewisePolynomial.FirstOrderHold(times, points)
    planner = ZmpPlanner()
    x0 = np.r_[np.asarray(com, dtype=float)[:2], np.asarray(com_velocity, dtype=float)[:2]]
    planner.Plan(zmp, x0, z0, GRAVITY, gait.qy * np.eye(2), gait.r * np.eye(2))
    return ZmpWalkPlan(reference.copy(), yaw.copy(), first, start, steps, zmp, planner, gait.pre_swing_time,
                       gait.double_support_time, float(times[-1]))


def preview_cop(plan: ZmpWalkPlan, t: float, com: np.ndarray, com_velocity: np.ndarray) -> np.ndarray:
    """The desired CoP (2,) [m]: the LQR's optimal CoM acceleration u* = K x_bar + u_0(t) for
    the CoM state x = [c; c_dot] now, turned into the CoP that produces it on the LIPM,
    y = c - (z0 / g) u* (Kajita's cart-table; Drake's comdd_to_cop). Held at the plan's end."""
    t = min(t, plan.end_time)
    x = np.array([com[0], com[1], com_velocity[0], com_velocity[1]], dtype=float)
    return plan.planner.comdd_to_cop(x, plan.planner.ComputeOptimalCoMdd(t, x))


@dataclass(frozen=True)
class GaitPhase:
    """The timed gait's phase at one time: the controller state (Fig. 3's names), the legs in
    stance (2,), the swing mode, the stance side (None: both feet, standing), the step under
    way (its index, -1 none), the steps landed so far."""

    state: ControllerState
    legs_in_stance: np.ndarray
    swing_mode: SwingMode
    support_side: Side | None
    step: int
    steps_taken: int


_BOTH = np.ones(2)


def _stance_only(side: Side) -> np.ndarray:
    out = np.zeros(2)
    out[side] = 1.0
    return out


def _loading(side: Side) -> ControllerState:
    return (ControllerState.LEFT_LOADING_RIGHT_PRE_SWING if side == Side.LEFT
            else ControllerState.RIGHT_LOADING_LEFT_PRE_SWING)


def gait_phase(plan: ZmpWalkPlan | None, t: float, trajectory_done: bool, sensed_landings: int = 0) -> GaitPhase:
    """The gait phase at t [s] of the fixed schedule (module docstring). `trajectory_done`
    (the swing controller's) turns mid swing into terminal swing (soft ankles for the impact).
    A step has landed at its scheduled touchdown or, if earlier, when its landing was sensed
    (`sensed_landings`: how many steps have been seen to land): the foot is then in stance
    (loading) at once, but the plan's times, and so the desired ZMP, do not move."""
    stop = GaitPhase(ControllerState.STOP_IN_DOUBLE_SUPPORT, _BOTH, SwingMode.NONE, None, -1, 0)
    if plan is None or not plan.walks or t < plan.walk_start:
        return stop
    landed = max(bisect.bisect_right(plan.touchdowns, t), min(sensed_landings, len(plan.steps)))
    if landed == len(plan.steps):
        last = plan.steps[-1]
        if t >= last.touchdown + plan.double_support_time:
            return GaitPhase(ControllerState.STOP_IN_DOUBLE_SUPPORT, _BOTH, SwingMode.NONE, None, -1, landed)
        return GaitPhase(_loading(last.side), _BOTH, SwingMode.NONE, last.side, -1, landed)
    step = plan.steps[landed]
    stance = step.side.other
    if t < step.lift_off:
        if landed == 0:   # the first shift onto the first stance foot
            return GaitPhase(transfer_state(stance), _BOTH, SwingMode.NONE, stance, -1, 0)
        return GaitPhase(_loading(stance), _BOTH, SwingMode.NONE, stance, -1, landed)
    if t < step.lift_off + plan.pre_swing_time:
        return GaitPhase(_loading(stance), _stance_only(stance), SwingMode.PRE_SWING, stance, landed, landed)
    if trajectory_done:
        return GaitPhase(terminal_state(stance), _stance_only(stance), SwingMode.TERMINAL, stance, landed, landed)
    return GaitPhase(single_support_state(stance), _stance_only(stance), SwingMode.STEP, stance, landed, landed)


def landed_now(plan: ZmpWalkPlan | None, phase: GaitPhase, t: float, swing_sole_height: float,
               gait: ZmpGaitParams) -> bool:
    """Whether the step under way (phase.step) has just been sensed to land: its swing has run
    touchdown_min_time and the swing sole's estimated height [m] is below touchdown_height."""
    if plan is None or phase.swing_mode not in (SwingMode.STEP, SwingMode.TERMINAL):
        return False
    swing_start = plan.steps[phase.step].lift_off + plan.pre_swing_time
    return t - swing_start >= gait.touchdown_min_time and swing_sole_height <= gait.touchdown_height
