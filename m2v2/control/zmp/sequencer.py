"""ZmpGaitSequencer: the timed gait of a ZMP-preview plan as the walking controller's signals
(controller state, legs in stance, swing mode, step target), for the shared stance and swing
sub-controllers. Numerics in m2v2.control.zmp.plan.gait_phase.
"""

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from m2v2.angles import wrap_angle
from m2v2.control.gait import SwingMode
from m2v2.control.zmp.plan import GaitPhase, ZmpGaitParams, ZmpWalkPlan, gait_phase, landed_now

_NO_TARGET = np.full(3, math.nan)


def step_target(plan: ZmpWalkPlan | None, phase: GaitPhase) -> np.ndarray:
    """The swing controller's target (3: ankle x, y [m], yaw [rad]) of the step under way
    (NaN when none)."""
    if plan is None or phase.step < 0:
        return _NO_TARGET
    return plan.steps[phase.step].ankle


def desired_pelvis_rpy(plan: ZmpWalkPlan | None, phase: GaitPhase, body_yaw_lead: float) -> np.ndarray:
    """(3) [rad], as the stance controller takes it: zero in double support (relative to the
    feet's mean heading); in single support the world yaw body_yaw_lead of the way from the
    stance foot's planned yaw to the step's (the walking state machine's rule)."""
    if plan is None or phase.step < 0 or phase.legs_in_stance.sum() != 1:
        return np.zeros(3)
    step = plan.steps[phase.step]
    stance_yaw = plan.stance_yaws[phase.step]
    return np.array([0.0, 0.0, stance_yaw + body_yaw_lead * wrap_angle(step.yaw - stance_yaw)])


class ZmpGaitSequencer(LeafSystem):
    """The fixed schedule's gait phases: a function of the plan, the time and the one thing
    it keeps in discrete state, how many steps have been sensed to land (a landing before its
    scheduled time loads the foot at once; the plan's times never move).

    Inputs: `plan` (abstract ZmpWalkPlan or None, ZmpWalkPlanner's); `trajectory_done` (1,
      the swing controller's: mid swing becomes terminal swing); `feet` (abstract FeetState:
      the swing sole's height senses the landing).
    Outputs: `controller_state` (1, ControllerState value: Fig. 3's names), `legs_in_stance`
      (2), `swing_mode` (1, SwingMode), `support_side` (1: Side value, -1 none), `stepping`
      (1: 1 while a swing is under way), `steps_taken` (1: scheduled touchdowns so far),
      `step_target` (3: ankle x, y [m], yaw [rad]; NaN when no step), `desired_pelvis_rpy` (3).
    """

    def __init__(self, period: float, gait: ZmpGaitParams, body_yaw_lead: float = 0.5):
        super().__init__()
        gait.validate()
        self._gait = gait
        self._lead = body_yaw_lead
        self._plan = self.DeclareAbstractInputPort("plan", AbstractValue.Make(None))
        self._done = self.DeclareVectorInputPort("trajectory_done", 1)
        self._feet = self.DeclareAbstractInputPort("feet", AbstractValue.Make(None))
        self._landed = self.DeclareDiscreteState(1)   # steps sensed to have landed
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self._phase = self.DeclareCacheEntry(
            "phase", ValueProducer(allocate=lambda: AbstractValue.Make(
                gait_phase(None, 0.0, False)), calc=self._calc),
            {self.time_ticket(), self._plan.ticket(), self._done.ticket(), self.xd_ticket()})
        only = {self._phase.ticket()}

        def vec(name, n, f):
            self.DeclareVectorOutputPort(name, n, lambda c, o: o.SetFromVector(np.atleast_1d(f(c))), only)

        phase = self._phase.Eval
        vec("controller_state", 1, lambda c: float(phase(c).state))
        vec("legs_in_stance", 2, lambda c: phase(c).legs_in_stance)
        vec("swing_mode", 1, lambda c: float(phase(c).swing_mode))
        vec("support_side", 1, lambda c: -1.0 if phase(c).support_side is None else float(phase(c).support_side))
        vec("stepping", 1, lambda c: float(phase(c).swing_mode in (SwingMode.STEP, SwingMode.TERMINAL)))
        vec("steps_taken", 1, lambda c: float(phase(c).steps_taken))
        vec("step_target", 3, lambda c: step_target(self._plan.Eval(c), phase(c)))
        vec("desired_pelvis_rpy", 3, lambda c: desired_pelvis_rpy(self._plan.Eval(c), phase(c), self._lead))

    def _sensed(self, context) -> int:
        return int(context.get_discrete_state(self._landed).GetAtIndex(0))

    def _calc(self, context, value):
        value.set_value(gait_phase(self._plan.Eval(context), context.get_time(),
                                   self._done.Eval(context)[0] > 0.5, self._sensed(context)))

    def _update(self, context, discrete_state):
        phase = self._phase.Eval(context)
        if phase.step < 0:
            return
        plan = self._plan.Eval(context)
        height = float(self._feet.Eval(context).reference[plan.steps[phase.step].side, 2])
        if landed_now(plan, phase, context.get_time(), height, self._gait):
            discrete_state.get_mutable_vector(self._landed).SetAtIndex(0, phase.step + 1)
