"""The walking controller as a sub-Diagram (Fig. 2, the walking task): the walking state
machine and footstep calculator, with the capture region calculator and the swing and stance
sub-controllers the balancing task uses too.

Every block is its own LeafSystem; this module only wires them.
"""

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Adder, ConstantVectorSource, TrajectorySource

from m2v2.capturability.capture_region import CaptureRegionCalculator, CaptureRegionParams
from m2v2.control.stance_controller import StanceController, StanceParams
from m2v2.control.support_geometry import SupportGeometry
from m2v2.control.swing_controller import SwingController, SwingParams
from m2v2.control.walking.commands import WalkSchedule
from m2v2.control.walking.footstep_calculator import WalkingFootstepCalculator, WalkingStepParams
from m2v2.control.walking.state_machine import WalkingStateMachine, WalkingTaskParams
from m2v2.model import NUM_JOINTS, Posture, nominal_com_height, standing_pelvis_height


@dataclass
class WalkingController:
    """The walking task's controller type (YAML tag `!WalkingController`, Sec. 4.1-4.5, 5.2):
    the command schedule and the parameters of every block; each defaults to its block's."""

    commands: WalkSchedule = field(default_factory=WalkSchedule)
    walking: WalkingTaskParams = field(default_factory=WalkingTaskParams)
    footstep: WalkingStepParams = field(default_factory=WalkingStepParams)
    stance: StanceParams = field(default_factory=StanceParams)
    swing: SwingParams = field(default_factory=SwingParams)
    capture_region: CaptureRegionParams = field(default_factory=CaptureRegionParams)

    def validate(self, where: str = "controller") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        self.commands.validate(f"{where}.commands")
        self.walking.validate(f"{where}.walking")
        self.footstep.validate(f"{where}.footstep")
        self.stance.validate(f"{where}.stance")
        self.swing.validate(f"{where}.swing")
        self.capture_region.validate(f"{where}.capture_region")


def build_walking_controller(plant: MultibodyPlant, period: float, posture: Posture = Posture(),
                             params: WalkingController = WalkingController()) -> Diagram:
    """The walking controller Diagram on the controller's own `plant`; `posture` sets the
    desired pelvis height and (unless given) the 3D-LIPM's z0.

    Inputs: `estimated_state`, `com` (3), `com_velocity` (3).
    Outputs: `desired_torque` (12) [N m]; `legs_in_stance` (2, the estimator's feet in
    contact); and for logging `controller_state`, `walking_command` (2), `icp`, `desired_icp`,
    `desired_cop`, `capturability_margin`, `capture_region_vertices`, `virtual_toe_points`,
    `leg_support_fractions`, `fz`, `body_torque`, `foot_reference_points`, `step_target`,
    `planned_step`, `swing_foot_desired`, `w_comp`, `steps_taken`, `estimate_valid`.
    """
    instance = plant.GetModelInstanceByName("m2v2")
    if params.capture_region.z0 is None:
        params = dataclasses.replace(params, capture_region=dataclasses.replace(
            params.capture_region, z0=nominal_com_height(plant, instance, posture)))
    b = DiagramBuilder()
    command = b.AddNamedSystem("walking_command", TrajectorySource(params.commands.trajectory()))
    geometry = b.AddNamedSystem("support_geometry", SupportGeometry(plant))
    machine = b.AddNamedSystem("state_machine", WalkingStateMachine(period, params.walking))
    capture = b.AddNamedSystem("capture_region_calculator", CaptureRegionCalculator(params.capture_region))
    stance = b.AddNamedSystem("stance_controller", StanceController(plant, params.stance))
    swing = b.AddNamedSystem("swing_controller", SwingController(plant, period, params.swing))
    footstep = b.AddNamedSystem("footstep_calculator", WalkingFootstepCalculator(period, params.footstep))
    total = b.AddNamedSystem("torque_sum", Adder(2, NUM_JOINTS))
    height = b.AddNamedSystem("desired_pelvis_height", ConstantVectorSource(
        np.array([standing_pelvis_height(plant, instance, posture)])))

    b.ExportInput(geometry.GetInputPort("estimated_state"), "estimated_state")
    b.ConnectInput("estimated_state", stance.GetInputPort("estimated_state"))
    b.ConnectInput("estimated_state", swing.GetInputPort("estimated_state"))
    b.ExportInput(capture.GetInputPort("com"), "com")
    b.ExportInput(capture.GetInputPort("com_velocity"), "com_velocity")

    for system in (machine, stance, footstep):
        b.Connect(geometry.GetOutputPort("feet"), system.GetInputPort("feet"))
    for system in (machine, stance):
        b.Connect(capture.GetOutputPort("icp"), system.GetInputPort("icp"))
    for system in (machine, footstep):
        b.Connect(command.get_output_port(), system.GetInputPort("walking_command"))
    b.Connect(machine.GetOutputPort("support_polygon"), capture.GetInputPort("support_polygon"))
    b.Connect(machine.GetOutputPort("stance_reference_point"), capture.GetInputPort("contact_reference_point"))
    b.Connect(machine.GetOutputPort("time_to_step"), capture.GetInputPort("time_to_step"))
    b.Connect(machine.GetOutputPort("allowable_cop_regions"), capture.GetInputPort("allowable_cop_regions"))
    for system in (stance, swing):
        b.Connect(machine.GetOutputPort("legs_in_stance"), system.GetInputPort("legs_in_stance"))
    b.Connect(machine.GetOutputPort("swing_mode"), swing.GetInputPort("swing_mode"))
    b.Connect(swing.GetOutputPort("trajectory_done"), machine.GetInputPort("trajectory_done"))
    b.Connect(machine.GetOutputPort("support_side"), footstep.GetInputPort("support_side"))
    b.Connect(machine.GetOutputPort("stepping"), footstep.GetInputPort("stepping"))
    b.Connect(capture.GetOutputPort("capture_region"), footstep.GetInputPort("capture_region"))
    b.Connect(footstep.GetOutputPort("step_target"), swing.GetInputPort("step_target"))
    b.Connect(footstep.GetOutputPort("step_target"), machine.GetInputPort("step_target"))
    b.Connect(footstep.GetOutputPort("guide_point"), stance.GetInputPort("guide_point"))
    b.Connect(footstep.GetOutputPort("guide_point"), machine.GetInputPort("guide_point"))
    b.Connect(machine.GetOutputPort("desired_icp"), stance.GetInputPort("desired_icp"))
    b.Connect(machine.GetOutputPort("desired_pelvis_rpy"), stance.GetInputPort("desired_pelvis_rpy"))
    b.Connect(height.get_output_port(), stance.GetInputPort("desired_pelvis_height"))
    b.Connect(swing.GetOutputPort("w_comp"), stance.GetInputPort("w_comp"))

    b.Connect(stance.GetOutputPort("stance_torque"), total.get_input_port(0))
    b.Connect(swing.GetOutputPort("swing_torque"), total.get_input_port(1))
    b.ExportOutput(total.get_output_port(), "desired_torque")
    b.ExportOutput(command.get_output_port(), "walking_command")
    for name in ("legs_in_stance", "controller_state", "desired_icp", "steps_taken"):
        b.ExportOutput(machine.GetOutputPort(name), name)
    for name in ("icp", "capturability_margin", "capture_region_vertices", "estimate_valid"):
        b.ExportOutput(capture.GetOutputPort(name), name)
    for name in ("desired_cop", "virtual_toe_points", "leg_support_fractions", "fz", "body_torque"):
        b.ExportOutput(stance.GetOutputPort(name), name)
    b.ExportOutput(geometry.GetOutputPort("foot_reference_points"), "foot_reference_points")
    for name in ("step_target", "planned_step"):
        b.ExportOutput(footstep.GetOutputPort(name), name)
    for name in ("swing_foot_desired", "w_comp"):
        b.ExportOutput(swing.GetOutputPort(name), name)
    diagram = b.Build()
    diagram.set_name("walking_controller")
    return diagram
