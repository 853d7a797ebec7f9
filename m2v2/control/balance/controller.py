"""The balance controller as a sub-Diagram (Fig. 2): state machine, capture region
calculator, desired footstep calculator, swing and stance sub-controllers.

Every block is its own LeafSystem; this module only wires them. Swap a block by building
your own Diagram from the same pieces.
"""

from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from m2v2 import params as check
from m2v2.capturability.capture_region import CaptureRegionParams, omega0_of
from m2v2.control.balance.footstep_calculator import FootstepCalculator, FootstepParams
from m2v2.control.balance.state_machine import BalanceTaskParams, StateMachine
from m2v2.control.balance.step_choice import StepCapturability
from m2v2.control.capture_point_controller import add_capture_point_blocks, finish, with_model_z0
from m2v2.control.stance_controller import SOLE_YAW_FRICTION, StanceParams
from m2v2.control.swing_controller import SwingParams
from m2v2.model import Posture


def _balancing_stance() -> StanceParams:
    # In double support an ICP between the shrunk and the full support polygon keeps the CoP
    # on Eq. 2's line: after a recovery step the ICP stood 1.2 cm inside the front foot's
    # outer edge, the shrunk polygon's point nearest to the tentative CoP was its front outer
    # corner 11 cm ahead of the ICP, and the ICP ran back and out past that edge
    # (BUILD_NOTES.md, "Sweeps and robustness"). Walking keeps it too.
    # On one foot the yaw torque is held to what the sole holds where the CoP is: with a fixed
    # 2.5 cm x f_z (a central CoP's) the swing leg's reaction asked 11 N m with the CoP on the
    # shrunk toe corner (Eq. 4's vertex, after a push) and the stance foot spun 0.16 rad in
    # 0.1 s, taking the estimate with it (20 N s forward in the transfer); a fixed 1.2 cm
    # fixed that but cost the forward envelope (25 N s fell; BUILD_NOTES.md).
    return StanceParams(double_support_edge_exit=True, single_support_yaw_friction=SOLE_YAW_FRICTION)


@dataclass
class BalanceController:
    """The balancing task's controller type (YAML tag `!BalanceController`, Sec. 5.1): the
    parameters of every block; each defaults to its block's, but the stance's
    double_support_edge_exit (on) and single_support_yaw_friction (_balancing_stance)."""

    stance: StanceParams = field(default_factory=_balancing_stance)
    balance: BalanceTaskParams = field(default_factory=BalanceTaskParams)
    swing: SwingParams = field(default_factory=SwingParams)
    footstep: FootstepParams = field(default_factory=FootstepParams)
    capture_region: CaptureRegionParams = field(default_factory=CaptureRegionParams)
    desired_pelvis_rpy: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    def validate(self, where: str = "controller") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        self.stance.validate(f"{where}.stance")
        self.balance.validate(f"{where}.balance")
        self.swing.validate(f"{where}.swing")
        self.footstep.validate(f"{where}.footstep")
        self.capture_region.validate(f"{where}.capture_region")
        check.vector(where, "desired_pelvis_rpy", self.desired_pelvis_rpy, 3)


def build_balance_controller(plant: MultibodyPlant, period: float, posture: Posture = Posture(),
                             params: BalanceController = BalanceController()) -> Diagram:
    """The controller Diagram. `plant`: the controller's own MultibodyPlant of M2V2;
    `posture`: the nominal standing posture, which sets the desired pelvis height and, unless
    params.capture_region.z0 is given, the 3D-LIPM's CoM height z0.

    Inputs: `estimated_state`, `com` (3), `com_velocity` (3).
    Outputs: those of m2v2.control.capture_point_controller.finish: `desired_torque` (12)
    [N m], `legs_in_stance` (2, the estimator's feet in contact), and for logging
    `controller_state`, `icp`, `desired_icp`, `desired_cop`, `capturability_margin`,
    `capture_region_vertices`, `estimate_valid`, `virtual_toe_points`,
    `leg_support_fractions`, `fz`, `body_torque`, `foot_reference_points`, `step_target`,
    `swing_foot_desired`, `w_comp`, `steps_taken`.
    """
    # The step choice (which leg, one step or two) uses the capture region calculator's model.
    region = with_model_z0(params.capture_region, plant, posture)
    capturability = StepCapturability(omega0_of(region.z0), region.r_max, region.l_max, params.balance.min_swing_time)
    blocks = add_capture_point_blocks(
        DiagramBuilder(), plant, period, posture,
        StateMachine(period, params.balance, allowable_margin=params.footstep.region_margin,
                     capturability=capturability),
        FootstepCalculator(period, params.footstep, min_step_width=params.balance.min_step_width,
                           capturability=capturability),
        params.stance, params.swing, params.capture_region)
    b = blocks.builder
    # A short first step (push toward the stance side) tells the state machine a second is owed.
    b.Connect(blocks.footstep.GetOutputPort("short_step"), blocks.machine.GetInputPort("short_step"))
    b.Connect(blocks.machine.GetOutputPort("time_to_step"), blocks.footstep.GetInputPort("time_to_step"))
    b.Connect(blocks.machine.GetOutputPort("short_step_allowed"), blocks.footstep.GetInputPort("short_step_allowed"))
    # Eq. 1 steps toward the ICP; the body's attitude is a constant.
    b.Connect(blocks.capture.GetOutputPort("icp"), blocks.footstep.GetInputPort("icp"))
    rpy = b.AddNamedSystem("desired_pelvis_rpy", ConstantVectorSource(
        np.asarray(params.desired_pelvis_rpy, dtype=float)))
    b.Connect(rpy.get_output_port(), blocks.stance.GetInputPort("desired_pelvis_rpy"))
    return finish(blocks, "balance_controller")
