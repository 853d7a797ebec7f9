"""The walking controller as a sub-Diagram (Fig. 2, the walking task): the walking state
machine and footstep calculator, with the capture region calculator and the swing and stance
sub-controllers the balancing task uses too (m2v2.control.capture_point_controller).

Every block is its own LeafSystem; this module only wires what walking adds.
"""

from dataclasses import dataclass, field

from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import PassThrough, TrajectorySource

from m2v2.capturability.capture_region import CaptureRegionParams, omega0_of
from m2v2.control.capture_point_controller import add_capture_point_blocks, finish, with_model_z0
from m2v2.control.stance_controller import SOLE_COP_ERROR, SOLE_YAW_FRICTION, StanceParams
from m2v2.control.stones import StoneRegions, StoneSupport
from m2v2.control.swing_controller import SwingParams, touchdown_distance
from m2v2.control.walking.commands import WalkSchedule
from m2v2.control.walking.footstep_calculator import WalkingFootstepCalculator, WalkingStepParams
from m2v2.control.walking.state_machine import WalkingStateMachine, WalkingTaskParams
from m2v2.control.walking.toe_off import ToeOffSupport
from m2v2.model import Posture
from m2v2.terrain import FlatGround


def _walking_swing() -> SwingParams:
    # Stiffer hip and knee than the balancing step's: with kp 300 N m/rad the leg's
    # closed-loop period (2 pi sqrt(I / kp), I ~ 2.5 kg m^2 about the hip) is 0.57 s, longer
    # than a walking swing; at 1000-1500 it is 0.25-0.3 s, and the swing foot lands within
    # 1.5 cm of its target (BUILD_NOTES.md). The ankles keep the balancing gains (their kd
    # is bounded by the loop delay). The IK starts each tick from a knee bent at least 0.1 rad:
    # the rear leg is straight at lift-off, and started there the swing of a robot off its
    # model dragged its foot and the walk fell, in 4 of the Monte Carlo's 49 cases and on a
    # wider stone course (BUILD_NOTES.md, "The swing's knee floor"). The reference runs one
    # profile per axis: a recovery step re-aimed late circled its target on the single
    # acceleration vector and landed 0.1 s late (BUILD_NOTES.md, "The recovery swing that
    # circles its target").
    return SwingParams(kp=[100.0, 1000.0, 1500.0, 1500.0, 15.0, 15.0],
                       kd=[1.0, 20.0, 40.0, 20.0, 0.15, 0.15], ik_knee_floor=0.1,
                       synchronized_axes=True)


def recovery_acceleration(params: "WalkingController") -> float:
    """The swing's acceleration limit [m/s^2] in a recovery step (SwingParams' times the
    footstep calculator's recovery_speed_scale): what walking's capture region assumes."""
    return params.swing.max_acceleration * params.footstep.recovery_speed_scale


def _walking_stance() -> StanceParams:
    # When Eq. 4's control line misses the stance foot (after a sideways push) the CoP goes to
    # the foot point nearest to the ICP, not the vertex nearest to the line: that vertex was
    # the heel's inner corner, the CoP jumped 20 cm back, the stance knee saturated and the
    # foot tipped (BUILD_NOTES.md, "Push recovery while walking"). Undisturbed walking never
    # reaches the fallback.
    # In double support an ICP near the hull's edge keeps the CoP on Eq. 2's line (loading
    # after a sideways recovery step: the ICP behind the front foot's heel).
    # On one foot the yaw torque is held to what the sole can hold at the CoP (it spun about
    # the heel corner at swing start on two noise seeds of walk.yaml with the fixed arm alone).
    # On one foot the CoP brings the ICP to the guide point when the swing lands, continuous
    # inside the foot and out (StanceParams.single_support_arrival; BUILD_NOTES.md, "A
    # single-support CoP timed to the landing").
    # That limit is a rigid sole's on its corner contacts and holds the whole moment about the
    # CoP, the leg force's with tau_z: after a push the roll and pitch torques' force at a toe
    # CoP spun the stance foot about its corner under a limit on tau_z alone. The fixed arm is
    # off (1 m never binds): inside the sole it held the body's yaw to less than the sole holds
    # (BUILD_NOTES.md, "The yaw moment about the CoP on a rigid sole").
    return StanceParams(outside_fallback="nearest_to_icp", double_support_edge_exit=True,
                        single_support_yaw_friction=SOLE_YAW_FRICTION, single_support_arrival=True,
                        single_support_yaw_arm=1.0, sole_yaw_capacity="rigid", sole_cop_error=SOLE_COP_ERROR,
                        yaw_limit_about_cop=True)


def _walking_region() -> CaptureRegionParams:
    # The walking step's yaw is chosen at swing start and never adjusted (Sec. 4.3.2), so its
    # region is C_P grown by the sole at that yaw, not Algorithm 1's r_max disk: across the
    # step the disk reaches 0.123 m and the shrunk sole 0.040 m, and the disk's region kept
    # steps that landed with the ICP up to 8 cm outside their sole; outward pushes of 8 and
    # 12 N s at mid swing fell (BUILD_NOTES.md, "The capture region of a step whose yaw is set").
    return CaptureRegionParams(foot_offset="sole")


@dataclass
class WalkingController:
    """The walking task's controller type (YAML tag `!WalkingController`, Sec. 4.1-4.5, 5.2):
    the command schedule and the parameters of every block; each defaults to its block's."""

    commands: WalkSchedule = field(default_factory=WalkSchedule)
    walking: WalkingTaskParams = field(default_factory=WalkingTaskParams)
    footstep: WalkingStepParams = field(default_factory=WalkingStepParams)
    stance: StanceParams = field(default_factory=_walking_stance)
    swing: SwingParams = field(default_factory=_walking_swing)
    capture_region: CaptureRegionParams = field(default_factory=_walking_region)

    def validate(self, where: str = "controller") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        self.commands.validate(f"{where}.commands")
        self.walking.validate(f"{where}.walking")
        self.footstep.validate(f"{where}.footstep")
        self.stance.validate(f"{where}.stance")
        self.swing.validate(f"{where}.swing")
        self.capture_region.validate(f"{where}.capture_region")


def build_walking_controller(plant: MultibodyPlant, period: float, posture: Posture = Posture(),
                             params: WalkingController = WalkingController(),
                             command_input: bool = False, terrain=None) -> Diagram:
    """The walking controller Diagram on the controller's own `plant`; `posture` sets the
    desired pelvis height and (unless given) the 3D-LIPM's z0.

    Inputs: `estimated_state`, `com` (3), `com_velocity` (3); with `command_input`, also
    `walking_command` (2: speed [m/s], heading [rad]) in place of `params.commands`'s
    schedule (e.g. `m2v2 interactive`'s sliders).
    Outputs: those of m2v2.control.capture_point_controller.finish (`desired_torque`,
    `legs_in_stance`, ...), and `walking_command` (2: speed [m/s], heading [rad]) and
    `planned_step` (3: the initial step's contact reference point and yaw).
    terrain: the scenario's m2v2.terrain object (None: flat ground); on stepping stones the
    capture region's allowable CoP regions are the stone tops and the footstep calculator
    keeps the step in the capture region cut to the footholds, the stones shrunk by the foot
    (m2v2.control.stones).
    """
    stones = (None if terrain is None or isinstance(terrain, FlatGround)
              else StoneRegions(terrain, params.walking.stone_margin))
    blocks = add_capture_point_blocks(
        DiagramBuilder(), plant, period, posture,
        WalkingStateMachine(period, params.walking, swing_acceleration=recovery_acceleration(params), stones=stones,
                            touchdown_distance=touchdown_distance(params.swing)),
        WalkingFootstepCalculator(period, params.footstep, params.walking.min_step_width,
                                  omega0_of(with_model_z0(params.capture_region, plant, posture).z0),
                                  stones=stones, swing_acceleration=recovery_acceleration(params),
                                  cop_inset=params.stance.polygon_shrink),
        params.stance, params.swing,
        params.capture_region)
    b, machine, footstep = blocks.builder, blocks.machine, blocks.footstep
    if stones is not None:
        b.Connect(machine.GetOutputPort("foothold_regions"), footstep.GetInputPort("foothold_regions"))
    if command_input:
        b.ExportInput(machine.GetInputPort("walking_command"), "walking_command")
        b.ConnectInput("walking_command", footstep.GetInputPort("walking_command"))
        command = b.AddNamedSystem("walking_command_passthrough", PassThrough(2))
        b.ConnectInput("walking_command", command.get_input_port())
    else:
        command = b.AddNamedSystem("walking_command", TrajectorySource(params.commands.trajectory()))
        for system in (machine, footstep):
            b.Connect(command.get_output_port(), system.GetInputPort("walking_command"))
    # The desired ICP leads toward the planned step, the body turns with it (Sec. 4.5.2-3).
    b.Connect(footstep.GetOutputPort("step_target"), machine.GetInputPort("step_target"))
    b.Connect(footstep.GetOutputPort("guide_point"), machine.GetInputPort("guide_point"))
    # A step the capture region has moved is swung faster (the region assumes it lands soon).
    b.Connect(footstep.GetOutputPort("swing_speed_scale"), blocks.swing.GetInputPort("speed_scale"))
    b.Connect(blocks.capture.GetOutputPort("icp"), footstep.GetInputPort("icp"))
    b.Connect(machine.GetOutputPort("time_to_step"), footstep.GetInputPort("time_to_step"))
    b.Connect(footstep.GetOutputPort("step_moved"), machine.GetInputPort("step_moved"))
    # After a recovery step the unloaded rear foot may be held flat (StanceParams.flat_foot_*)
    # and the next step planned from where the swing foot is too (max_travel_after_recovery).
    b.Connect(machine.GetOutputPort("after_recovery"), blocks.stance.GetInputPort("hold_unloaded_feet"))
    b.Connect(machine.GetOutputPort("after_recovery"), footstep.GetInputPort("after_recovery"))
    b.Connect(machine.GetOutputPort("desired_pelvis_rpy"), blocks.stance.GetInputPort("desired_pelvis_rpy"))
    # Terminal stance: the stance controller sees the stance foot cut to its toe strip, so
    # the CoP goes to the front edge and the heel may rise (Sec. 4.1).
    toe_off = b.AddNamedSystem("toe_off_support", ToeOffSupport(params.walking.toe_off_depth))
    feet = blocks.geometry.GetOutputPort("feet")
    b.Disconnect(feet, blocks.stance.GetInputPort("feet"))
    b.Connect(feet, toe_off.GetInputPort("feet"))
    for name in ("toe_off", "support_side"):
        b.Connect(machine.GetOutputPort(name), toe_off.GetInputPort(name))
    if stones is None:
        b.Connect(toe_off.GetOutputPort("feet"), blocks.stance.GetInputPort("feet"))
    else:
        # On stones the stance controller's support is each sole cut to its stone (Sec. 4.2).
        on_stones = b.AddNamedSystem("stone_support", StoneSupport(stones))
        b.Connect(toe_off.GetOutputPort("feet"), on_stones.GetInputPort("feet"))
        b.Connect(machine.GetOutputPort("legs_in_stance"), on_stones.GetInputPort("legs_in_stance"))
        b.Connect(on_stones.GetOutputPort("feet"), blocks.stance.GetInputPort("feet"))
    b.ExportOutput(command.get_output_port(), "walking_command")
    b.ExportOutput(footstep.GetOutputPort("planned_step"), "planned_step")
    b.ExportOutput(footstep.GetOutputPort("step_moved"), "step_moved")
    return finish(blocks, "walking_controller")
