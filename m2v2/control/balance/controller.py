"""The balance controller as a sub-Diagram (Fig. 2): state machine, capture region
calculator, desired footstep calculator, swing and stance sub-controllers.

Every block is its own LeafSystem; this module only wires them. Swap a block by building
your own Diagram from the same pieces.
"""

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Adder, ConstantVectorSource

from m2v2 import params as check
from m2v2.capturability.capture_region import CaptureRegionCalculator, CaptureRegionParams
from m2v2.control.balance.footstep_calculator import FootstepCalculator, FootstepParams
from m2v2.model import NUM_JOINTS, Posture, nominal_com_height, standing_state
from m2v2.control.stance_controller import StanceController, StanceParams
from m2v2.control.balance.state_machine import BalanceTaskParams, StateMachine
from m2v2.control.support_geometry import SupportGeometry
from m2v2.control.swing_controller import SwingController, SwingParams


@dataclass
class BalanceController:
    """The balancing task's controller type (YAML tag `!BalanceController`, Sec. 5.1): the
    parameters of every block; each defaults to its block's."""

    stance: StanceParams = field(default_factory=StanceParams)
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
    Outputs: `desired_torque` (12) [N m]; `legs_in_stance` (2, the estimator's feet in
    contact); and for logging `controller_state`, `icp`, `desired_icp`, `desired_cop`,
    `capturability_margin`, `capture_region_vertices`, `virtual_toe_points`,
    `leg_support_fractions`, `fz`, `body_torque`, `foot_reference_points`, `step_target`,
    `swing_foot_desired`, `w_comp`, `steps_taken`.
    """
    instance = plant.GetModelInstanceByName("m2v2")
    desired_pelvis_height = standing_state(plant, instance, posture, ground_clearance=0.0)[6]
    if params.capture_region.z0 is None:
        params = dataclasses.replace(params, capture_region=dataclasses.replace(
            params.capture_region, z0=nominal_com_height(plant, instance, posture)))
    b = DiagramBuilder()
    geometry = b.AddNamedSystem("support_geometry", SupportGeometry(plant))
    machine = b.AddNamedSystem("state_machine", StateMachine(period, params.balance))
    capture = b.AddNamedSystem("capture_region_calculator", CaptureRegionCalculator(params.capture_region))
    stance = b.AddNamedSystem("stance_controller", StanceController(plant, params.stance))
    swing = b.AddNamedSystem("swing_controller", SwingController(plant, period, params.swing))
    footstep = b.AddNamedSystem("footstep_calculator", FootstepCalculator(period, params.footstep))
    total = b.AddNamedSystem("torque_sum", Adder(2, NUM_JOINTS))

    b.ExportInput(geometry.GetInputPort("estimated_state"), "estimated_state")
    b.ConnectInput("estimated_state", stance.GetInputPort("estimated_state"))
    b.ConnectInput("estimated_state", swing.GetInputPort("estimated_state"))
    b.ExportInput(capture.GetInputPort("com"), "com")
    b.ExportInput(capture.GetInputPort("com_velocity"), "com_velocity")

    b.Connect(geometry.GetOutputPort("feet"), machine.GetInputPort("feet"))
    b.Connect(geometry.GetOutputPort("feet"), stance.GetInputPort("feet"))
    b.Connect(capture.GetOutputPort("icp"), machine.GetInputPort("icp"))
    b.Connect(capture.GetOutputPort("icp"), stance.GetInputPort("icp"))
    b.Connect(machine.GetOutputPort("support_polygon"), capture.GetInputPort("support_polygon"))
    b.Connect(machine.GetOutputPort("stance_reference_point"), capture.GetInputPort("contact_reference_point"))
    b.Connect(machine.GetOutputPort("time_to_step"), capture.GetInputPort("time_to_step"))
    b.Connect(machine.GetOutputPort("legs_in_stance"), stance.GetInputPort("legs_in_stance"))
    b.Connect(machine.GetOutputPort("legs_in_stance"), swing.GetInputPort("legs_in_stance"))
    b.Connect(machine.GetOutputPort("swing_mode"), swing.GetInputPort("swing_mode"))
    b.Connect(machine.GetOutputPort("allowable_cop_regions"), capture.GetInputPort("allowable_cop_regions"))
    b.Connect(swing.GetOutputPort("trajectory_done"), machine.GetInputPort("trajectory_done"))
    b.Connect(geometry.GetOutputPort("feet"), footstep.GetInputPort("feet"))
    b.Connect(machine.GetOutputPort("support_side"), footstep.GetInputPort("support_side"))
    b.Connect(machine.GetOutputPort("stepping"), footstep.GetInputPort("stepping"))
    b.Connect(capture.GetOutputPort("icp"), footstep.GetInputPort("icp"))
    b.Connect(capture.GetOutputPort("capture_region"), footstep.GetInputPort("capture_region"))
    b.Connect(footstep.GetOutputPort("step_target"), swing.GetInputPort("step_target"))
    b.Connect(footstep.GetOutputPort("guide_point"), stance.GetInputPort("guide_point"))
    b.Connect(machine.GetOutputPort("desired_icp"), stance.GetInputPort("desired_icp"))

    b.Connect(swing.GetOutputPort("w_comp"), stance.GetInputPort("w_comp"))
    constants = {
                 "desired_pelvis_rpy": np.asarray(params.desired_pelvis_rpy, dtype=float),
                 "desired_pelvis_height": np.array([desired_pelvis_height])}
    for name, value in constants.items():
        source = b.AddNamedSystem(name, ConstantVectorSource(value))
        b.Connect(source.get_output_port(), stance.GetInputPort(name))

    b.Connect(stance.GetOutputPort("stance_torque"), total.get_input_port(0))
    b.Connect(swing.GetOutputPort("swing_torque"), total.get_input_port(1))
    b.ExportOutput(total.get_output_port(), "desired_torque")
    b.ExportOutput(machine.GetOutputPort("legs_in_stance"), "legs_in_stance")
    b.ExportOutput(machine.GetOutputPort("controller_state"), "controller_state")
    b.ExportOutput(machine.GetOutputPort("desired_icp"), "desired_icp")
    for name in ("icp", "capturability_margin", "capture_region_vertices", "estimate_valid"):
        b.ExportOutput(capture.GetOutputPort(name), name)
    for name in ("desired_cop", "virtual_toe_points", "leg_support_fractions", "fz", "body_torque"):
        b.ExportOutput(stance.GetOutputPort(name), name)
    b.ExportOutput(geometry.GetOutputPort("foot_reference_points"), "foot_reference_points")
    b.ExportOutput(footstep.GetOutputPort("step_target"), "step_target")
    b.ExportOutput(swing.GetOutputPort("swing_foot_desired"), "swing_foot_desired")
    b.ExportOutput(swing.GetOutputPort("w_comp"), "w_comp")
    b.ExportOutput(machine.GetOutputPort("steps_taken"), "steps_taken")
    diagram = b.Build()
    diagram.set_name("balance_controller")
    return diagram
