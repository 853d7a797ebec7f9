"""The ZMP-preview walking baseline as a sub-Diagram: what a user would pick instead of
capturability-based control (Kajita et al. 2003; Tedrake et al. 2015). Footsteps are planned
once from the commanded gait, the desired ZMP through them, Drake's ZmpPlanner gives the
LQR's CoM plan and optimal CoM-acceleration feedback, turned into a desired CoP; the same
stance (virtual model control) and swing sub-controllers as the walking controller track it;
no step is ever adjusted.

The stance controller's CoP comes from its ICP-control module (Eq. 2: r_cop = r_ic +
k_ic (r_ic - r_ic,des)); fed r_ic = r_ic,des = the preview CoP, it puts the CoP exactly there
(kept inside its shrunk support polygon as always), so the module is used as it is, unchanged.
"""

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Adder, ConstantVectorSource, TrajectorySource

from m2v2 import params as check
from m2v2.control.stance_controller import StanceController, StanceParams
from m2v2.control.support_geometry import SupportGeometry
from m2v2.control.swing_controller import SwingController, SwingParams
from m2v2.control.walking.commands import WalkSchedule
from m2v2.control.walking.controller import _walking_swing  # the same swing gains as the walker
from m2v2.control.walking.footstep_calculator import WalkingStepParams
from m2v2.control.zmp.plan import ZmpGaitParams
from m2v2.control.zmp.preview import ZmpWalkPlanner
from m2v2.control.zmp.sequencer import ZmpGaitSequencer
from m2v2.model import NUM_JOINTS, Posture, nominal_com_height, standing_pelvis_height


@dataclass
class ZmpPreviewController:
    """The ZMP-preview baseline's controller type (YAML tag `!ZmpPreviewController`): the
    command schedule, the fixed gait and LQR weights, the footstep rule (length, width, turn:
    the walking controller's, never adjusted here), and the stance and swing parameters
    (the walking controller's defaults)."""

    commands: WalkSchedule = field(default_factory=WalkSchedule)
    gait: ZmpGaitParams = field(default_factory=ZmpGaitParams)
    footstep: WalkingStepParams = field(default_factory=WalkingStepParams)
    stance: StanceParams = field(default_factory=StanceParams)
    swing: SwingParams = field(default_factory=_walking_swing)
    body_yaw_lead: float = 0.5

    def validate(self, where: str = "controller") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        self.commands.validate(f"{where}.commands")
        self.gait.validate(f"{where}.gait")
        self.footstep.validate(f"{where}.footstep")
        self.stance.validate(f"{where}.stance")
        if self.stance.single_support_arrival:
            # Its stance controller tracks the preview CoP (Eq. 2 with r_ic = r_ic,des): no ICP to land.
            raise ValueError(f"{where}.stance.single_support_arrival: the ZMP-preview baseline has no use for "
                             "it (its CoP is the preview's); leave it false")
        self.swing.validate(f"{where}.swing")
        check.number(where, "body_yaw_lead", self.body_yaw_lead, lo=0.0, hi=1.0)


def build_zmp_preview_controller(plant: MultibodyPlant, period: float, posture: Posture = Posture(),
                                 params: ZmpPreviewController = ZmpPreviewController()) -> Diagram:
    """The ZMP-preview controller Diagram on the controller's own `plant`; `posture` sets the
    desired pelvis height and (unless gait.z0 is given) the LIPM's height.

    Inputs: `estimated_state`, `com` (3), `com_velocity` (3).
    Outputs: `desired_torque` (12) [N m]; `legs_in_stance` (2), `controller_state`,
      `steps_taken`, `step_target` (3) (sequencer, as the walking controller names them);
      `preview_cop`, `desired_zmp`, `nominal_com`, `desired_icp`, `icp` (2 each,
      planner); `desired_cop`,
      `virtual_toe_points`, `leg_support_fractions`, `fz`, `body_torque` (stance);
      `foot_reference_points`; `swing_foot_desired`, `w_comp` (swing); `walking_command` (2).
    """
    params.validate()
    instance = plant.GetModelInstanceByName("m2v2")
    z0 = params.gait.z0 if params.gait.z0 is not None else nominal_com_height(plant, instance, posture)
    b = DiagramBuilder()
    geometry = b.AddNamedSystem("support_geometry", SupportGeometry(plant))
    planner = b.AddNamedSystem("zmp_planner", ZmpWalkPlanner(period, params.commands, params.gait,
                                                             params.footstep, z0))
    sequencer = b.AddNamedSystem("gait_sequencer", ZmpGaitSequencer(period, params.gait, params.body_yaw_lead))
    stance = b.AddNamedSystem("stance_controller", StanceController(plant, params.stance))
    swing = b.AddNamedSystem("swing_controller", SwingController(plant, period, params.swing))
    height = b.AddNamedSystem("desired_pelvis_height", ConstantVectorSource(
        np.array([standing_pelvis_height(plant, instance, posture)])))
    # No guide line: the preview CoP is always put inside the support polygon.
    no_guide = b.AddNamedSystem("no_guide_point", ConstantVectorSource(np.full(2, math.nan)))
    command = b.AddNamedSystem("walking_command", TrajectorySource(params.commands.trajectory()))

    b.ExportInput(geometry.GetInputPort("estimated_state"), "estimated_state")
    b.ConnectInput("estimated_state", stance.GetInputPort("estimated_state"))
    b.ConnectInput("estimated_state", swing.GetInputPort("estimated_state"))
    b.ExportInput(planner.GetInputPort("com"), "com")
    b.ExportInput(planner.GetInputPort("com_velocity"), "com_velocity")
    for system in (planner, sequencer, stance):
        b.Connect(geometry.GetOutputPort("feet"), system.GetInputPort("feet"))
    b.Connect(planner.GetOutputPort("plan"), sequencer.GetInputPort("plan"))
    b.Connect(swing.GetOutputPort("trajectory_done"), sequencer.GetInputPort("trajectory_done"))
    for system in (stance, swing):
        b.Connect(sequencer.GetOutputPort("legs_in_stance"), system.GetInputPort("legs_in_stance"))
    b.Connect(sequencer.GetOutputPort("swing_mode"), swing.GetInputPort("swing_mode"))
    b.Connect(sequencer.GetOutputPort("step_target"), swing.GetInputPort("step_target"))
    # Eq. 2 with r_ic = r_ic,des: the stance controller's CoP is the preview CoP (module docstring).
    b.Connect(planner.GetOutputPort("preview_cop"), stance.GetInputPort("icp"))
    b.Connect(planner.GetOutputPort("preview_cop"), stance.GetInputPort("desired_icp"))
    b.Connect(no_guide.get_output_port(), stance.GetInputPort("guide_point"))
    b.Connect(swing.GetOutputPort("w_comp"), stance.GetInputPort("w_comp"))
    b.Connect(sequencer.GetOutputPort("desired_pelvis_rpy"), stance.GetInputPort("desired_pelvis_rpy"))
    b.Connect(height.get_output_port(), stance.GetInputPort("desired_pelvis_height"))

    total = b.AddNamedSystem("torque_sum", Adder(2, NUM_JOINTS))
    b.Connect(stance.GetOutputPort("stance_torque"), total.get_input_port(0))
    b.Connect(swing.GetOutputPort("swing_torque"), total.get_input_port(1))
    b.ExportOutput(total.get_output_port(), "desired_torque")
    exports = {sequencer: ("legs_in_stance", "controller_state", "steps_taken", "step_target"),
               planner: ("preview_cop", "desired_zmp", "nominal_com", "desired_icp", "icp"),
               stance: ("desired_cop", "virtual_toe_points", "leg_support_fractions", "fz", "body_torque"),
               geometry: ("foot_reference_points",),
               swing: ("swing_foot_desired", "w_comp")}
    for system, names in exports.items():
        for port in names:
            b.ExportOutput(system.GetOutputPort(port), port)
    b.ExportOutput(command.get_output_port(), "walking_command")
    diagram = b.Build()
    diagram.set_name("zmp_preview_controller")
    return diagram
