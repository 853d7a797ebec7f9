"""Builds a scenario's Diagram (plant, SEAs, sensors, estimator, controller, pushes, logs)
and runs it, reporting what happened as a roboticist would."""

from __future__ import annotations

import math
import pathlib
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder, EventStatus
from pydrake.systems.primitives import ConstantVectorSource

from m2v2.balance_controller import build_balance_controller
from m2v2.contact_observer import CenterOfPressureObserver
from m2v2.imu_estimator import ImuEstimator
from m2v2.joint_pd import JointPdController
from m2v2.model import HIP_MIDPOINT_IN_PELVIS, PELVIS, standing_state
from m2v2.plant_diagram import PlantHandles, add_plant
from m2v2.push_disturbance import PushDisturbance
from m2v2.scenario import Scenario
from m2v2.sea_actuators import SeaActuators
from m2v2.sensors import add_sensors
from m2v2.signal_logs import SignalLogger, SignalLogs
from m2v2.state_estimator import GroundTruthObserver, StateEstimator
from m2v2.state_machine import ControllerState
from m2v2.support_geometry import controller_plant


@dataclass
class ScenarioDiagram:
    """A built scenario: the Diagram and handles to the parts a user inspects."""

    diagram: Diagram
    plant: PlantHandles
    logger: SignalLogger
    initial_state: np.ndarray
    scenario: Scenario
    meshcat: Meshcat | None = None


def build_scenario_diagram(scenario: Scenario, meshcat: Meshcat | None = None) -> ScenarioDiagram:
    """Wires the scenario's Diagram (Fig. 2 of the paper around the simulated robot).

    The controller sees only the sensors (IMU, encoders) through the estimator, unless
    `scenario.use_ground_truth_state` is set.
    """
    scenario.validate()
    builder = DiagramBuilder()
    handles = add_plant(builder, scenario.plant, scenario.model, scenario.foot_contact,
                        scenario.ground)
    plant = handles.plant
    period = scenario.control_period
    logger = SignalLogger(builder, scenario.log_period)

    sea = builder.AddNamedSystem("sea_actuators", SeaActuators(scenario.actuators))
    builder.Connect(sea.get_output_port(), plant.get_actuation_input_port())
    sensors = add_sensors(builder, handles, scenario.sensors, period)

    x0 = standing_state(plant, handles.instance, scenario.initial.posture,
                        scenario.initial.pelvis_xy, scenario.initial.yaw)
    ctrl_plant = controller_plant(scenario.model)
    ctrl_instance = ctrl_plant.GetModelInstanceByName("m2v2")
    imu = builder.AddNamedSystem("imu_estimator", ImuEstimator(
        period, scenario.imu_estimator, initial_orientation=x0[:4]))
    builder.Connect(sensors.gyro, imu.GetInputPort("gyro"))
    builder.Connect(sensors.accel, imu.GetInputPort("accel"))
    estimator = builder.AddNamedSystem("state_estimator", StateEstimator(
        ctrl_plant, ctrl_instance, period, x0, scenario.state_estimator))
    builder.Connect(imu.GetOutputPort("pelvis_orientation"), estimator.GetInputPort("pelvis_orientation"))
    builder.Connect(imu.GetOutputPort("pelvis_angular_velocity"),
                    estimator.GetInputPort("pelvis_angular_velocity"))
    builder.Connect(sensors.joint_state, estimator.GetInputPort("joint_state"))

    truth = builder.AddNamedSystem("ground_truth", GroundTruthObserver(plant))
    builder.Connect(plant.get_state_output_port(), truth.get_input_port())
    state_source = truth if scenario.use_ground_truth_state else estimator

    if scenario.controller == "joint_pd":
        controller = builder.AddNamedSystem("controller", JointPdController(
            scenario.initial.posture.joint_positions(), period, scenario.joint_pd))
        feet = builder.AddNamedSystem("feet_in_contact", ConstantVectorSource(np.ones(2)))
        builder.Connect(feet.get_output_port(), estimator.GetInputPort("feet_in_contact"))
        builder.Connect(sensors.joint_state, controller.GetInputPort("joint_state"))
    else:
        controller = builder.AddNamedSystem("controller", build_balance_controller(
            ctrl_plant, period, scenario.initial.posture, scenario.balance_controller))
        for name in ("estimated_state", "com", "com_velocity"):
            builder.Connect(state_source.GetOutputPort(name), controller.GetInputPort(name))
        builder.Connect(controller.GetOutputPort("legs_in_stance"), estimator.GetInputPort("feet_in_contact"))
    builder.Connect(controller.GetOutputPort("desired_torque"), sea.get_input_port())

    pelvis = plant.GetBodyByName(PELVIS, handles.instance)
    push = builder.AddNamedSystem("push_disturbance", PushDisturbance(
        pelvis.index(), HIP_MIDPOINT_IN_PELVIS, scenario.pushes, period))
    builder.Connect(push.GetOutputPort("spatial_forces"), plant.get_applied_spatial_force_input_port())

    logger.log("desired_torque", controller.GetOutputPort("desired_torque"))
    logger.log("applied_torque", sea.get_output_port())
    logger.log("plant_state", plant.get_state_output_port())
    logger.log("estimated_state", state_source.GetOutputPort("estimated_state"))
    logger.log("com_estimated", state_source.GetOutputPort("com"))
    logger.log("com_velocity_estimated", state_source.GetOutputPort("com_velocity"))
    logger.log("com_true", truth.GetOutputPort("com"))
    logger.log("com_velocity_true", truth.GetOutputPort("com_velocity"))
    logger.log("push_force", push.GetOutputPort("push_force"))
    cop = builder.AddNamedSystem("force_plate", CenterOfPressureObserver())
    builder.Connect(plant.get_contact_results_output_port(), cop.get_input_port())
    logger.log("measured_cop", cop.GetOutputPort("measured_cop"))
    logger.log("normal_force", cop.GetOutputPort("normal_force"))
    if scenario.controller != "joint_pd":
        for name in ("controller_state", "legs_in_stance", "icp", "desired_icp", "desired_cop",
                     "capturability_margin", "capture_region_vertices", "virtual_toe_points",
                     "leg_support_fractions", "fz", "body_torque", "foot_reference_points",
                     "step_target", "swing_foot_desired", "w_comp", "steps_taken"):
            logger.log(name, controller.GetOutputPort(name))

    if meshcat is not None:
        MeshcatVisualizer.AddToBuilder(builder, handles.scene_graph, meshcat,
                                       MeshcatVisualizerParams(publish_period=1 / 32))
    diagram = builder.Build()
    diagram.set_name(f"m2v2_{scenario.name}")
    return ScenarioDiagram(diagram, handles, logger, x0, scenario, meshcat)


@dataclass
class ScenarioResult:
    """What happened in one run."""

    scenario: str
    fell: bool
    fall_time: float | None
    diverged: bool
    sim_time: float
    wall_time: float
    logs: SignalLogs
    impulses: list[float] = field(default_factory=list)
    out_dir: pathlib.Path | None = None
    files: list[pathlib.Path] = field(default_factory=list)

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.sim_time / self.wall_time if self.wall_time > 0 else math.inf

    @property
    def outcome(self) -> str:
        """'diverged', 'fell' or 'stood' (the robot stayed up for the whole run)."""
        return "diverged" if self.diverged else ("fell" if self.fell else "stood")

    def summary(self) -> str:
        """A few lines a roboticist reads: outcome, pushes, timing."""
        lines = [f"scenario '{self.scenario}':"]
        if self.diverged:
            lines.append(f"  DIVERGED: the plant state became NaN at t = {self.sim_time:.3f} s "
                         f"(see the logs; try a smaller time step)")
        elif self.fell:
            lines.append(f"  FELL at t = {self.fall_time:.3f} s")
        elif self.impulses:
            lines.append(f"  RECOVERED: still up at the end ({self.sim_time:.2f} s)")
        else:
            lines.append(f"  stayed up for the whole {self.sim_time:.2f} s")
        for i, j in enumerate(self.impulses):
            lines.append(f"  push {i + 1}: impulse {j:.1f} N s")
        if "steps_taken" in self.logs.data:
            steps = int(self.logs["steps_taken"][-1, 0])
            state = ControllerState(int(self.logs["controller_state"][-1, 0]))
            lines.append(f"  steps taken: {steps}; final state: {state.name.lower().replace('_', ' ')}")
        lines.append(f"  simulated {self.sim_time:.2f} s in {self.wall_time:.2f} s wall time "
                     f"(real-time factor {self.realtime_factor:.2f})")
        if self.out_dir is not None:
            lines.append(f"  logs and plots in {self.out_dir}/")
            lines += [f"    {f.name}" for f in self.files]
        return "\n".join(lines)


def _pelvis_fallen(q: np.ndarray, fall) -> bool:
    w, x, y, z = q[:4]
    up_z = 1.0 - 2.0 * (x * x + y * y)  # z-component of the pelvis z-axis in world
    return q[6] < fall.pelvis_height_min or up_z < math.cos(fall.tilt_max)


def run_scenario(scenario: Scenario, out_dir: str | pathlib.Path | None = None,
                 meshcat_html: bool = False, plots: bool = True) -> ScenarioResult:
    """Builds and simulates `scenario`; stops early on a fall or NaN (a result, not a crash).

    With `out_dir`, writes logs.npz, plots and (meshcat_html) a self-contained replay.html.
    """
    meshcat = Meshcat() if meshcat_html else None
    built = build_scenario_diagram(scenario, meshcat)
    plant = built.plant.plant
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(scenario.simulator, simulator)
    context = simulator.get_mutable_context()
    built.diagram.SetRandomContext(context, RandomGenerator(scenario.seed))
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositionsAndVelocities(plant_context, built.initial_state)

    status = {"fell": None, "nan": False}

    def monitor(root_context):
        q = plant.GetPositions(plant.GetMyContextFromRoot(root_context))
        if not np.all(np.isfinite(q)):
            status["nan"] = True
            return EventStatus.ReachedTermination(built.diagram, "plant state is NaN")
        if _pelvis_fallen(q, scenario.fall):
            status["fell"] = root_context.get_time()
            return EventStatus.ReachedTermination(built.diagram, "robot fell")
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    if meshcat is not None:
        meshcat.StartRecording(set_visualizations_while_recording=False)
    simulator.Initialize()
    start = time.perf_counter()
    try:
        simulator.AdvanceTo(scenario.duration)
    except RuntimeError as e:
        # A diverging continuous integration shows up as an integrator failure, not a NaN.
        if "step size" not in str(e) and "NaN" not in str(e) and "nan" not in str(e):
            raise
        status["nan"] = True
    wall = time.perf_counter() - start
    result = ScenarioResult(
        scenario=scenario.name, fell=status["fell"] is not None, fall_time=status["fell"],
        diverged=status["nan"], sim_time=context.get_time(), wall_time=wall,
        logs=built.logger.read(context),
        impulses=[float(np.linalg.norm(p.impulse_vector())) for p in scenario.pushes])
    if out_dir is not None:
        out = pathlib.Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        result.out_dir = out
        result.files.append(result.logs.save_npz(out / "logs.npz"))
        if plots:
            from m2v2.plotting import plot_scenario
            result.files += plot_scenario(result.logs, built, out)
        if meshcat is not None:
            meshcat.StopRecording()
            meshcat.PublishRecording()
            html = out / "replay.html"
            html.write_text(meshcat.StaticHtml())
            result.files.append(html)
    return result
