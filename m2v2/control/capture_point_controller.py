"""The part of Fig. 2 every task shares: support geometry, capture region calculator, swing
and stance sub-controllers, wired around a task's own state machine and footstep calculator.

A task (m2v2.control.balance, m2v2.control.walking) makes its state machine and footstep
calculator with the port names below, calls `add_capture_point_blocks`, adds the connections
only it has, and calls `finish`. Its builder then reads as what the task adds.

State machine ports used: inputs `feet`, `icp`, `trajectory_done`; outputs `support_polygon`,
`stance_reference_point`, `time_to_step`, `allowable_cop_regions`, `legs_in_stance`,
`swing_mode`, `support_side`, `stepping`, `desired_icp`, `controller_state`, `steps_taken`.
Footstep calculator ports used: inputs `feet`, `support_side`, `stepping`, `capture_region`;
outputs `step_target`, `guide_point`.
"""

import dataclasses
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Adder, ConstantVectorSource

from m2v2.capturability.capture_region import CaptureRegionCalculator, CaptureRegionParams, omega0_of
from m2v2.control.stance_controller import StanceController, StanceParams
from m2v2.control.support_geometry import SupportGeometry
from m2v2.control.swing_controller import SwingController, SwingParams
from m2v2.model import NUM_JOINTS, Posture, nominal_com_height, standing_pelvis_height


def with_model_z0(params: CaptureRegionParams, plant: MultibodyPlant, posture: Posture) -> CaptureRegionParams:
    """`params` with z0 taken from the model's standing CoM height in `posture` unless given."""
    if params.z0 is not None:
        return params
    instance = plant.GetModelInstanceByName("m2v2")
    return dataclasses.replace(params, z0=nominal_com_height(plant, instance, posture))


@dataclass
class CapturePointBlocks:
    """The shared blocks, added to `builder` and wired to the task's `machine` and `footstep`."""

    builder: DiagramBuilder
    machine: LeafSystem
    footstep: LeafSystem
    geometry: SupportGeometry
    capture: CaptureRegionCalculator
    stance: StanceController
    swing: SwingController


def add_capture_point_blocks(builder: DiagramBuilder, plant: MultibodyPlant, period: float, posture: Posture,
                             machine: LeafSystem, footstep: LeafSystem, stance: StanceParams,
                             swing: SwingParams, capture_region: CaptureRegionParams) -> CapturePointBlocks:
    """Adds the shared blocks and the task's `machine` and `footstep` to `builder`, wires what
    every task wires (module docstring), exports the inputs `estimated_state`, `com`,
    `com_velocity` and the desired pelvis height from `posture`. The stance controller's
    `desired_pelvis_rpy` is the task's to connect."""
    b = builder
    geometry = b.AddNamedSystem("support_geometry", SupportGeometry(plant))
    b.AddNamedSystem("state_machine", machine)
    region = with_model_z0(capture_region, plant, posture)
    capture = b.AddNamedSystem("capture_region_calculator",
                               CaptureRegionCalculator(region, cop_inset=stance.polygon_shrink))
    stance_block = b.AddNamedSystem("stance_controller", StanceController(plant, stance, omega0_of(region.z0)))
    swing_block = b.AddNamedSystem("swing_controller", SwingController(plant, period, swing))
    b.AddNamedSystem("footstep_calculator", footstep)
    height = b.AddNamedSystem("desired_pelvis_height", ConstantVectorSource(
        np.array([standing_pelvis_height(plant, plant.GetModelInstanceByName("m2v2"), posture)])))

    b.ExportInput(geometry.GetInputPort("estimated_state"), "estimated_state")
    b.ConnectInput("estimated_state", stance_block.GetInputPort("estimated_state"))
    b.ConnectInput("estimated_state", swing_block.GetInputPort("estimated_state"))
    b.ExportInput(capture.GetInputPort("com"), "com")
    b.ExportInput(capture.GetInputPort("com_velocity"), "com_velocity")

    for system in (machine, stance_block, footstep):
        b.Connect(geometry.GetOutputPort("feet"), system.GetInputPort("feet"))
    for system in (machine, stance_block):
        b.Connect(capture.GetOutputPort("icp"), system.GetInputPort("icp"))
    for name, port in (("support_polygon", "support_polygon"), ("stance_reference_point", "contact_reference_point"),
                       ("time_to_step", "time_to_step"), ("allowable_cop_regions", "allowable_cop_regions")):
        b.Connect(machine.GetOutputPort(name), capture.GetInputPort(port))
    for system in (stance_block, swing_block):
        b.Connect(machine.GetOutputPort("legs_in_stance"), system.GetInputPort("legs_in_stance"))
    b.Connect(machine.GetOutputPort("swing_mode"), swing_block.GetInputPort("swing_mode"))
    b.Connect(swing_block.GetOutputPort("trajectory_done"), machine.GetInputPort("trajectory_done"))
    b.Connect(machine.GetOutputPort("support_side"), footstep.GetInputPort("support_side"))
    b.Connect(machine.GetOutputPort("stepping"), footstep.GetInputPort("stepping"))
    b.Connect(capture.GetOutputPort("capture_region"), footstep.GetInputPort("capture_region"))
    if capture.HasInputPort("step_target"):   # foot_offset "sole": the region is for the step's yaw
        b.Connect(footstep.GetOutputPort("step_target"), capture.GetInputPort("step_target"))
    b.Connect(footstep.GetOutputPort("step_target"), swing_block.GetInputPort("step_target"))
    b.Connect(footstep.GetOutputPort("guide_point"), stance_block.GetInputPort("guide_point"))
    b.Connect(machine.GetOutputPort("desired_icp"), stance_block.GetInputPort("desired_icp"))
    b.Connect(swing_block.GetOutputPort("w_comp"), stance_block.GetInputPort("w_comp"))
    b.Connect(swing_block.GetOutputPort("time_to_touchdown"), stance_block.GetInputPort("time_to_touchdown"))
    b.Connect(height.get_output_port(), stance_block.GetInputPort("desired_pelvis_height"))
    return CapturePointBlocks(b, machine, footstep, geometry, capture, stance_block, swing_block)


def finish(blocks: CapturePointBlocks, name: str) -> Diagram:
    """Sums the stance and swing torques into `desired_torque`, exports what every task logs,
    and builds the Diagram. Outputs: `desired_torque` (12) [N m], `legs_in_stance` (2),
    `controller_state`, `desired_icp`, `steps_taken` (machine); `icp`, `capturability_margin`,
    `capture_region_vertices`, `estimate_valid` (capture region); `desired_cop`,
    `virtual_toe_points`, `leg_support_fractions`, `fz`, `body_torque` (stance);
    `foot_reference_points`; `step_target`; `swing_foot_desired`, `w_comp`, `time_to_touchdown`
    (swing: when the timed single-support CoP expects the landing, logged so it can be read
    against the landing that came)."""
    b = blocks.builder
    total = b.AddNamedSystem("torque_sum", Adder(2, NUM_JOINTS))
    b.Connect(blocks.stance.GetOutputPort("stance_torque"), total.get_input_port(0))
    b.Connect(blocks.swing.GetOutputPort("swing_torque"), total.get_input_port(1))
    b.ExportOutput(total.get_output_port(), "desired_torque")
    exports = {blocks.machine: ("legs_in_stance", "controller_state", "desired_icp", "steps_taken"),
               blocks.capture: ("icp", "capturability_margin", "capture_region_vertices", "estimate_valid"),
               blocks.stance: ("desired_cop", "virtual_toe_points", "leg_support_fractions", "fz", "body_torque"),
               blocks.geometry: ("foot_reference_points",),
               blocks.footstep: ("step_target",),
               blocks.swing: ("swing_foot_desired", "w_comp", "time_to_touchdown")}
    for system, names in exports.items():
        for port in names:
            b.ExportOutput(system.GetOutputPort(port), port)
    diagram = b.Build()
    diagram.set_name(name)
    return diagram
