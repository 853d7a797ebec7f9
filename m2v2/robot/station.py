"""The simulated M2V2 as one piece: everything the controller does not own.

MultibodyPlant + SceneGraph, the series-elastic actuators, the IMU and encoders with their
noise, the pushes, the experimenter's force plate and ground-truth observer, built into one
sub-Diagram (as manipulation's `MakeHardwareStation` builds a station). A controller talks to
it only through its exported ports, as it would to the real robot.
"""

from dataclasses import dataclass, field

from pydrake.multibody.plant import MultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import Diagram, DiagramBuilder

from m2v2.model import DEFAULT_MODEL_URL, HIP_MIDPOINT_IN_PELVIS, PELVIS
from m2v2.robot.contact_observer import CenterOfPressureObserver
from m2v2.robot.ground_truth import GroundTruthObserver
from m2v2.robot.model_error import ModelErrorParams
from m2v2.robot.plant import GroundParams, JointStopParams, add_plant
from m2v2.robot.push_disturbance import Push, PushDisturbance
from m2v2.robot.sea_actuators import SeaActuators, SeaParams
from m2v2.robot.sensors import SensorParams, add_sensors

#: The names under which the station's sensor outputs are exported (what the robot measures).
SENSOR_OUTPUTS = ("gyro", "accel", "joint_state")


def _default_plant_config() -> MultibodyPlantConfig:
    return MultibodyPlantConfig(time_step=0.001, contact_model="point",
                                discrete_contact_approximation="lagged", stiction_tolerance=1e-4)


@dataclass
class SimulatedRobot:
    """The station's description: the model, the plant, and the hardware around it.

    plant: Drake's own config (time_step 0 makes the plant continuous). foot_contact:
    "points" (sole-corner spheres) or "box" (hydroelastic sole pad). model_error: how the
    simulated robot's masses and inertias differ from the nominal model the controller keeps.
    joint_stops: the joints' mechanical stops on a continuous plant (m2v2.robot.plant).
    """

    model: str = DEFAULT_MODEL_URL
    plant: MultibodyPlantConfig = field(default_factory=_default_plant_config)
    foot_contact: str = "points"
    ground: GroundParams = field(default_factory=GroundParams)
    actuators: SeaParams = field(default_factory=SeaParams)
    sensors: SensorParams = field(default_factory=SensorParams)
    model_error: ModelErrorParams = field(default_factory=ModelErrorParams)
    joint_stops: JointStopParams = field(default_factory=JointStopParams)


@dataclass
class Station:
    """A built station: the sub-Diagram and handles into it for setting the initial state."""

    diagram: Diagram
    plant: MultibodyPlant
    instance: ModelInstanceIndex
    scene_graph: object


def make_simulated_robot(robot: SimulatedRobot, pushes: list[Push], sample_period: float,
                         name: str = "m2v2_station", terrain=None) -> Station:
    """Builds the simulated M2V2 as a Diagram, pushed by `pushes` at the hip midpoint (Sec. 5).

    sample_period [s]: the sensors draw fresh noise, and the pushes are sampled, once per
    period (the controller's tick). terrain: m2v2.terrain's FlatGround (None: the same) or
    SteppingStones, the world the robot stands in (the controller is told of it separately,
    from the same object).

    Input: `desired_torque` (12) [N m], joint order of m2v2.model.JOINT_NAMES, to the SEAs;
    `push_force_command` (3) [N, world; optional]: a push on top of `pushes` (interactive runs).
    Outputs, what the robot measures: `gyro` (3) [rad/s] and `accel` (3) [m/s^2] in the pelvis
      frame, `joint_state` (24: q [rad], v [rad/s] of the encoders);
    and what only the experimenter sees (logged, never wired to a controller unless a
      scenario's ground-truth debug switch says so): `applied_torque` (12) [N m] out of the
      SEAs, `plant_state` ([q; v] of the plant), `estimated_state`/`com`/`com_velocity` of the
      ground-truth observer exported as `true_state`, `com_true` (3) [m] and
      `com_velocity_true` (3) [m/s], `push_force` (3) [N], the force plate's `measured_cop`
      (2) [m] and `normal_force` (1) [N], and `query_object` for visualizers.
    """
    # Scenario.validate does not know this field yet; checked here, before anything is built.
    robot.model_error.validate("robot.model_error")
    builder = DiagramBuilder()
    handles = add_plant(builder, robot.plant, robot.model, robot.foot_contact, robot.ground,
                        model_error=robot.model_error, terrain=terrain, joint_stops=robot.joint_stops)
    plant = handles.plant
    sea = builder.AddNamedSystem("sea_actuators", SeaActuators(robot.actuators))
    builder.Connect(sea.get_output_port(), plant.get_actuation_input_port())
    sensors = add_sensors(builder, handles, robot.sensors, sample_period)

    pelvis = plant.GetBodyByName(PELVIS, handles.instance)
    push = builder.AddNamedSystem("push_disturbance", PushDisturbance(
        pelvis.index(), HIP_MIDPOINT_IN_PELVIS, pushes, sample_period))
    builder.Connect(push.GetOutputPort("spatial_forces"), plant.get_applied_spatial_force_input_port())
    truth = builder.AddNamedSystem("ground_truth", GroundTruthObserver(plant))
    builder.Connect(plant.get_state_output_port(), truth.get_input_port())
    plate = builder.AddNamedSystem("force_plate", CenterOfPressureObserver())
    builder.Connect(plant.get_contact_results_output_port(), plate.get_input_port())

    builder.ExportInput(sea.get_input_port(), "desired_torque")
    builder.ExportInput(push.GetInputPort("commanded_force"), "push_force_command")
    builder.ExportOutput(sensors.gyro, "gyro")
    builder.ExportOutput(sensors.accel, "accel")
    builder.ExportOutput(sensors.joint_state, "joint_state")
    builder.ExportOutput(sea.get_output_port(), "applied_torque")
    builder.ExportOutput(plant.get_state_output_port(), "plant_state")
    builder.ExportOutput(truth.GetOutputPort("estimated_state"), "true_state")
    builder.ExportOutput(truth.GetOutputPort("com"), "com_true")
    builder.ExportOutput(truth.GetOutputPort("com_velocity"), "com_velocity_true")
    builder.ExportOutput(push.GetOutputPort("push_force"), "push_force")
    builder.ExportOutput(plate.GetOutputPort("measured_cop"), "measured_cop")
    builder.ExportOutput(plate.GetOutputPort("normal_force"), "normal_force")
    builder.ExportOutput(handles.scene_graph.get_query_output_port(), "query_object")
    diagram = builder.Build()
    diagram.set_name(name)
    return Station(diagram, plant, handles.instance, handles.scene_graph)
