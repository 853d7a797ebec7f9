"""ZmpWalkPlanner: plans the walk once (footsteps, desired ZMP, ZmpPlanner's LQR; numerics in
m2v2.control.zmp.plan) and turns the LQR's optimal CoM acceleration into a desired CoP every
tick.
"""

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from m2v2.capturability.capture_region import omega0_of
from m2v2.control.walking.commands import WalkSchedule
from m2v2.control.walking.footstep_calculator import WalkingStepParams
from m2v2.control.zmp.plan import ZmpGaitParams, ZmpWalkPlan, make_plan, preview_cop


def feet_yaws(rotation: np.ndarray) -> np.ndarray:
    """The two feet's yaws (2,) [rad] from their world-from-foot rotations (2, 3, 3)."""
    return np.array([math.atan2(R[1, 0], R[0, 0]) for R in rotation])


class ZmpWalkPlanner(LeafSystem):
    """The ZMP-preview plan and its CoM feedback (Kajita et al. 2003, Tedrake et al. 2015).

    At the first tick it plans the whole walk from the feet where they are, the CoM state and
    the command schedule (m2v2.control.zmp.plan.make_plan), and keeps the plan in its abstract
    state; it never replans.
    Inputs: `feet` (abstract FeetState), `com` (3) [m], `com_velocity` (3) [m/s], world.
    Outputs: `plan` (abstract ZmpWalkPlan, None before the first tick);
      `preview_cop` (2) [m]: y = c - (z0 / g) u*(t, [c; c_dot]), the LIPM CoP of the LQR's
      optimal CoM acceleration (the CoM x-y before the plan exists);
      `desired_zmp` (2) [m]: the plan's y_d(t); `nominal_com` (2) [m]: the plan's CoM;
      `desired_icp` (2) [m]: the plan's ICP, nominal CoM + nominal CoM velocity / omega0;
      `icp` (2) [m]: c + c_dot / omega0, for logging beside the capturability controller's.
    """

    def __init__(self, period: float, schedule: WalkSchedule, gait: ZmpGaitParams, footstep: WalkingStepParams,
                 z0: float):
        super().__init__()
        gait.validate()
        footstep.validate()
        schedule.validate()
        self._schedule, self._gait, self._footstep, self._z0 = schedule, gait, footstep, z0
        self._omega0 = omega0_of(z0)
        self._feet = self.DeclareAbstractInputPort("feet", AbstractValue.Make(None))
        self._com = self.DeclareVectorInputPort("com", 3)
        self._com_velocity = self.DeclareVectorInputPort("com_velocity", 3)
        self._plan = self.DeclareAbstractState(AbstractValue.Make(None))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        plan_only = {self.abstract_state_ticket(self._plan)}
        timed = {self.abstract_state_ticket(self._plan), self.time_ticket()}
        with_com = {self.abstract_state_ticket(self._plan), self.time_ticket(), self._com.ticket(),
                    self._com_velocity.ticket()}
        self.DeclareAbstractOutputPort("plan", lambda: AbstractValue.Make(None),
                                       lambda c, o: o.set_value(self.plan(c)), prerequisites_of_calc=plan_only)
        self.DeclareVectorOutputPort("preview_cop", 2, self._calc_cop, prerequisites_of_calc=with_com)
        self.DeclareVectorOutputPort("desired_zmp", 2, lambda c, o: o.SetFromVector(
            self._along(c, lambda p, t: p.zmp.value(t)[:, 0])), prerequisites_of_calc=timed)
        self.DeclareVectorOutputPort("nominal_com", 2, lambda c, o: o.SetFromVector(
            self._along(c, lambda p, t: p.planner.get_nominal_com(t))), prerequisites_of_calc=timed)
        self.DeclareVectorOutputPort("desired_icp", 2, lambda c, o: o.SetFromVector(self._along(
            c, lambda p, t: p.planner.get_nominal_com(t) + p.planner.get_nominal_comd(t) / self._omega0)),
            prerequisites_of_calc=timed)
        self.DeclareVectorOutputPort("icp", 2, lambda c, o: o.SetFromVector(
            self._com.Eval(c)[:2] + self._com_velocity.Eval(c)[:2] / self._omega0),
            prerequisites_of_calc={self._com.ticket(), self._com_velocity.ticket()})

    def plan(self, context) -> ZmpWalkPlan | None:
        """The plan kept in `context` (None before the first tick)."""
        return context.get_abstract_state(self._plan).get_value()

    def _along(self, context, f) -> np.ndarray:
        plan = self.plan(context)
        if plan is None:
            return np.full(2, math.nan)
        return f(plan, min(context.get_time(), plan.end_time))

    def _calc_cop(self, context, output):
        plan = self.plan(context)
        com = self._com.Eval(context)
        if plan is None:
            output.SetFromVector(com[:2])
            return
        output.SetFromVector(preview_cop(plan, context.get_time(), com, self._com_velocity.Eval(context)))

    def _update(self, context, state):
        if self.plan(context) is not None:
            return
        feet = self._feet.Eval(context)
        com, velocity = self._com.Eval(context), self._com_velocity.Eval(context)
        if not (np.all(np.isfinite(feet.reference)) and np.all(np.isfinite(com)) and np.all(np.isfinite(velocity))):
            return   # an estimate not there yet: plan at the next tick
        plan = make_plan(feet.reference[:, :2], feet_yaws(feet.rotation), com, velocity, self._schedule,
                         self._gait, self._footstep, self._z0)
        state.get_mutable_abstract_state(int(self._plan)).set_value(plan)
