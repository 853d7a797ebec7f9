"""Builds a scenario's Diagram (simulated robot, estimator, the chosen controller, logs) and
runs it, reporting what happened as a roboticist would."""

from __future__ import annotations

import enum
import math
import pathlib
import re
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.geometry import Meshcat, MeshcatParams, MeshcatVisualizer, MeshcatVisualizerParams
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder, EventStatus, PortDataType, System
from pydrake.systems.primitives import ConstantVectorSource

from m2v2.analysis.signal_logs import SignalLogger, SignalLogs
from m2v2.control.controllers import ControllerSetup, build_controller
from m2v2.control.gait import ControllerState
from m2v2.control.support_geometry import controller_plant
from m2v2.estimation.estimator import build_estimator
from m2v2.experiments.scenario import Scenario, dump_scenario
from m2v2.model import PELVIS, standing_state
from m2v2.robot.station import SENSOR_OUTPUTS, Station, make_simulated_robot

#: A diverging simulation: a joint or the floating base faster than this [rad/s, m/s].
_DIVERGED_SPEED = 1.0e3


@dataclass
class ScenarioDiagram:
    """A built scenario: the Diagram and handles to the parts a user inspects."""

    diagram: Diagram
    station: Station
    estimator: Diagram
    controller: System
    logger: SignalLogger
    initial_state: np.ndarray
    scenario: Scenario
    meshcat: Meshcat | None = None
    overlay: System | None = None


def _vector_outputs(system: System):
    return [system.get_output_port(i) for i in range(system.num_output_ports())
            if system.get_output_port(i).get_data_type() == PortDataType.kVectorValued]


def build_scenario_diagram(scenario: Scenario, meshcat: Meshcat | None = None,
                           controls=None) -> ScenarioDiagram:
    """Wires the scenario's Diagram: the simulated robot (m2v2.robot.station), the estimator
    and the scenario's controller (Fig. 2 of the paper around the simulated robot).

    The controller sees only the sensors through the estimator, unless
    `scenario.estimator.use_ground_truth_state` is set. Logged, every `log_period` s: every
    vector output of the controller under its port name, every vector output of the station
    under its name (ground truth: `plant_state`, `com_true`, ...), and the estimator's outputs
    as `estimated_state`, `com_estimated`, `com_velocity_estimated`, ... (name + '_estimated').

    `controls(builder)`, if given, adds command sources (m2v2.experiments.interactive) and
    returns their output ports by name: `push_force_command` feeds the station's push input,
    `walking_command` the controller's (which then takes commands from that input).
    """
    scenario.validate()
    period = scenario.control_period
    builder = DiagramBuilder()
    station = make_simulated_robot(scenario.robot, scenario.pushes, period, terrain=scenario.terrain)
    builder.AddSystem(station.diagram)
    plant = station.plant
    x0 = standing_state(plant, station.instance, scenario.initial.posture,
                        scenario.initial.pelvis_xy, scenario.initial.yaw)

    ctrl_plant = controller_plant(scenario.robot.model)
    estimator = builder.AddSystem(build_estimator(ctrl_plant, period, x0, scenario.estimator,
                                                     terrain=scenario.terrain))
    for name in SENSOR_OUTPUTS:
        builder.Connect(station.diagram.GetOutputPort(name), estimator.GetInputPort(name))
    commands = controls(builder) if controls is not None else {}
    controller = builder.AddSystem(build_controller(scenario.controller, ControllerSetup(
        ctrl_plant, period, scenario.initial.posture, command_inputs="walking_command" in commands,
        terrain=scenario.terrain)))
    if "push_force_command" in commands:
        builder.Connect(commands["push_force_command"], station.diagram.GetInputPort("push_force_command"))

    if scenario.estimator.use_ground_truth_state:
        state_source = {"estimated_state": station.diagram.GetOutputPort("plant_state"),
                        "com": station.diagram.GetOutputPort("com_true"),
                        "com_velocity": station.diagram.GetOutputPort("com_velocity_true")}
    else:
        state_source = {n: estimator.GetOutputPort(n) for n in ("estimated_state", "com", "com_velocity")}
    for i in range(controller.num_input_ports()):
        port = controller.get_input_port(i)
        name = port.get_name()
        if name in state_source:
            builder.Connect(state_source[name], port)
        elif name in SENSOR_OUTPUTS:
            builder.Connect(station.diagram.GetOutputPort(name), port)
        elif name in commands:
            builder.Connect(commands[name], port)
        else:
            raise ValueError(f"controller input '{name}' is none of the signals a controller is given: "
                             f"{', '.join([*state_source, *SENSOR_OUTPUTS])}")
    builder.Connect(controller.GetOutputPort("desired_torque"), station.diagram.GetInputPort("desired_torque"))
    if controller.HasOutputPort("legs_in_stance"):
        builder.Connect(controller.GetOutputPort("legs_in_stance"), estimator.GetInputPort("feet_in_contact"))
    else:
        feet = builder.AddNamedSystem("both_feet_in_contact", ConstantVectorSource(np.ones(2)))
        builder.Connect(feet.get_output_port(), estimator.GetInputPort("feet_in_contact"))

    logger = SignalLogger(builder, scenario.log_period)
    for port in _vector_outputs(station.diagram):
        logger.log(port.get_name(), port)
    for port in _vector_outputs(estimator):
        name = port.get_name()
        logger.log(name if "estimated" in name else f"{name}_estimated", port)
    for port in _vector_outputs(controller):
        logger.log(port.get_name(), port)
    logger.finish()

    overlay = None
    if meshcat is not None:
        MeshcatVisualizer.AddToBuilder(builder, station.diagram.GetOutputPort("query_object"), meshcat,
                                       MeshcatVisualizerParams(publish_period=1 / 32))
        if scenario.visualization.enabled:
            from m2v2.analysis.meshcat_overlay import add_meshcat_overlay
            sources = {**state_source, **{p.get_name(): p for p in _vector_outputs(controller)},
                       **{n: station.diagram.GetOutputPort(n) for n in ("measured_cop", "push_force")}}
            overlay = add_meshcat_overlay(builder, meshcat, ctrl_plant, scenario.visualization, sources)
    diagram = builder.Build()
    diagram.set_name(f"m2v2_{scenario.name}")
    return ScenarioDiagram(diagram, station, estimator, controller, logger, x0, scenario, meshcat, overlay)


class Outcome(enum.Enum):
    """How a run ended, with the CLI's exit code for it."""

    STOOD = 0             # stayed up (recovered from every push) for the whole run
    FELL = 3              # the fall detector fired
    DIVERGED = 4          # the simulation blew up (non-finite or runaway plant state)
    ESTIMATOR_FAILED = 5  # the estimate became non-finite: the controller had no answer
    TIMED_OUT = 7         # stopped at its wall-clock budget (run_scenario's wall_time_limit)

    @property
    def exit_code(self) -> int:
        """The process exit code `m2v2 simulate` returns for this outcome."""
        return self.value


@dataclass
class ScenarioResult:
    """What happened in one run."""

    scenario: str
    outcome: Outcome
    end_time: float | None
    sim_time: float
    wall_time: float
    logs: SignalLogs
    impulses: list[float] = field(default_factory=list)
    out_dir: pathlib.Path | None = None
    files: list[pathlib.Path] = field(default_factory=list)
    detail: str = ""

    @property
    def fell(self) -> bool:
        """Whether the robot fell."""
        return self.outcome == Outcome.FELL

    @property
    def fall_time(self) -> float | None:
        """When the robot fell [s], or None."""
        return self.end_time if self.fell else None

    @property
    def diverged(self) -> bool:
        """Whether the simulation diverged."""
        return self.outcome == Outcome.DIVERGED

    @property
    def stood(self) -> bool:
        """Whether the robot stayed up for the whole run."""
        return self.outcome == Outcome.STOOD

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.sim_time / self.wall_time if self.wall_time > 0 else math.inf

    @property
    def steps_taken(self) -> int | None:
        """Steps the controller counted, if it counts them."""
        if "steps_taken" not in self.logs.data or len(self.logs["steps_taken"]) == 0:
            return None
        return int(self.logs["steps_taken"][-1, 0])

    def summary(self) -> str:
        """A few lines a roboticist reads: outcome, pushes, steps, timing."""
        lines = [f"scenario '{self.scenario}':"]
        if self.outcome == Outcome.DIVERGED:
            lines.append(f"  DIVERGED at t = {self.end_time:.3f} s: {self.detail} "
                         f"(see the logs; try a smaller time step)")
        elif self.outcome == Outcome.ESTIMATOR_FAILED:
            lines.append(f"  ESTIMATOR FAILED at t = {self.end_time:.3f} s: {self.detail}; "
                         f"the run was stopped (logs kept)")
        elif self.outcome == Outcome.FELL:
            lines.append(f"  FELL at t = {self.end_time:.3f} s")
        elif self.outcome == Outcome.TIMED_OUT:
            lines.append(f"  TIMED OUT at t = {self.end_time:.3f} s: {self.detail} (logs kept)")
        elif self.impulses:
            lines.append(f"  RECOVERED: still up at the end ({self.sim_time:.2f} s)")
        else:
            lines.append(f"  stayed up for the whole {self.sim_time:.2f} s")
        for i, j in enumerate(self.impulses):
            lines.append(f"  push {i + 1}: impulse {j:.1f} N s")
        if self.steps_taken is not None:
            state = ControllerState(int(self.logs["controller_state"][-1, 0]))
            lines.append(f"  steps taken: {self.steps_taken}; final state: "
                         f"{state.name.lower().replace('_', ' ')}")
        lines.append(f"  simulated {self.sim_time:.2f} s in {self.wall_time:.2f} s wall time "
                     f"(real-time factor {self.realtime_factor:.2f})")
        if self.out_dir is not None:
            lines.append(f"  logs and plots in {self.out_dir}/")
            lines += [f"    {f.name}" for f in self.files]
        return "\n".join(lines)


def set_initial_context(built: ScenarioDiagram, context) -> None:
    """Puts the scenario's start into `context` (the root context of `built.diagram`): the
    random sources (sensor noise) seeded by `scenario.seed`, the plant at `initial_state`."""
    built.diagram.SetRandomContext(context, RandomGenerator(built.scenario.seed))
    plant = built.station.plant
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(context), built.initial_state)


def make_simulator(built: ScenarioDiagram) -> Simulator:
    """A Simulator of `built.diagram` with the scenario's SimulatorConfig and its start in the
    context (set_initial_context): what every run of a scenario begins from."""
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(built.scenario.simulator, simulator)
    set_initial_context(built, simulator.get_mutable_context())
    return simulator


def safe_name(name: str) -> str:
    """`name` made safe as one file or folder name (no path separators, no leading dots)."""
    cleaned = re.sub(r"[^A-Za-z0-9_.-]+", "_", name).lstrip(".")
    return cleaned or "scenario"


def prepare_out_dir(out_dir: str | pathlib.Path) -> pathlib.Path:
    """Creates `out_dir` and checks it can be written, before a run (not after it is lost).
    Raises OSError with the folder's name."""
    out = pathlib.Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".m2v2_write_test"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise OSError(f"cannot write to the output folder '{out}': {e.strerror or e}") from None
    return out


class _Monitor:
    """Stops the simulation on a fall, a divergence or a non-finite estimate; all three are
    results, read from the state the simulator holds (never from exception text)."""

    def __init__(self, built: ScenarioDiagram, wall_time_limit: float | None = None):
        self.built = built
        self.wall_time_limit = wall_time_limit
        self.deadline = math.inf   # perf_counter() at which the run stops; set by start()
        self.outcome = Outcome.STOOD
        self.time: float | None = None
        self.detail = ""
        plant = built.station.plant
        self._plant = plant
        self._pelvis = plant.GetBodyByName(PELVIS, built.station.instance)
        self._estimate_valid = built.estimator.GetOutputPort("estimate_valid")
        self._valid = (built.controller.GetOutputPort("estimate_valid")
                       if built.controller.HasOutputPort("estimate_valid") else None)
        self._fall = built.scenario.fall
        self._nq = plant.num_positions()
        self._root = None
        self._subcontexts = ()

    def start(self) -> None:
        """Starts the wall-clock budget (call just before AdvanceTo)."""
        if self.wall_time_limit is not None:
            self.deadline = time.perf_counter() + self.wall_time_limit

    def _stop(self, context, outcome: Outcome, detail: str) -> EventStatus:
        self.outcome, self.time, self.detail = outcome, context.get_time(), detail
        return EventStatus.ReachedTermination(self.built.diagram, detail)

    def _contexts(self, root_context):
        """(plant, estimator, controller) contexts of `root_context`, looked up once (a monitor
        serves one simulator, whose root context lives as long as the run)."""
        if self._root is not root_context:
            built = self.built
            self._root = root_context
            self._subcontexts = (self._plant.GetMyContextFromRoot(root_context),
                                 built.estimator.GetMyContextFromRoot(root_context),
                                 built.controller.GetMyContextFromRoot(root_context))
        return self._subcontexts

    def check_state(self, root_context) -> EventStatus:
        plant_context, estimator_context, controller_context = self._contexts(root_context)
        x = self._plant.GetPositionsAndVelocities(plant_context)
        # One sum is finite exactly when every entry is (NaN and inf propagate; finite
        # entries too large to sum are runaway speeds anyway): one reduction per tick.
        if not math.isfinite(x.sum()) and not np.all(np.isfinite(x)):
            return self._stop(root_context, Outcome.DIVERGED, "the plant state is not finite")
        v = x[self._nq:]
        if max(v.max(), -v.min()) > _DIVERGED_SPEED:
            return self._stop(root_context, Outcome.DIVERGED,
                              f"a plant velocity exceeds {_DIVERGED_SPEED:g} (rad or m)/s")
        X = self._plant.EvalBodyPoseInWorld(plant_context, self._pelvis)
        up_z = X.rotation().matrix()[2, 2]   # the pelvis z-axis's world z component
        if X.translation()[2] < self._fall.pelvis_height_min or up_z < math.cos(self._fall.tilt_max):
            return self._stop(root_context, Outcome.FELL, "the robot fell")
        if self._estimate_valid.Eval(estimator_context)[0] < 0.5:
            return self._stop(root_context, Outcome.ESTIMATOR_FAILED,
                              "the state estimator's inputs or estimate became non-finite")
        if self._valid is not None and self._valid.Eval(controller_context)[0] < 0.5:
            return self._stop(root_context, Outcome.ESTIMATOR_FAILED,
                              "the controller flagged a non-finite estimate")
        if time.perf_counter() > self.deadline:
            return self._stop(root_context, Outcome.TIMED_OUT,
                              f"the run took more than its {self.wall_time_limit:g} s of wall time")
        return EventStatus.Succeeded()


def run_scenario(scenario: Scenario, out_dir: str | pathlib.Path | None = None,
                 meshcat_html: bool = False, plots: bool = True, meshcat: Meshcat | None = None,
                 wall_time_limit: float | None = None) -> ScenarioResult:
    """Builds and simulates `scenario`; stops early on a fall, a divergence or an estimator
    failure (each a result with its logs, not a crash), and, with `wall_time_limit` [s], when
    the simulation has run that long on the wall clock (Outcome.TIMED_OUT: a sweep's case
    budget; the check runs at every simulator step, so a single step is never cut short).

    With `out_dir` (created and checked writable first), writes scenario.yaml (the full
    resolved scenario, which `m2v2 simulate` re-runs as it was), logs.npz, plots and, with
    meshcat_html, a self-contained replay.html.
    """
    out = prepare_out_dir(out_dir) if out_dir is not None else None
    files = []
    if out is not None:
        files.append(out / "scenario.yaml")
        files[-1].write_text(dump_scenario(scenario))
    if meshcat is None and meshcat_html:
        meshcat = Meshcat(MeshcatParams(host="localhost"))
    built = build_scenario_diagram(scenario, meshcat)
    plant = built.station.plant
    simulator = make_simulator(built)
    context = simulator.get_mutable_context()

    monitor = _Monitor(built, wall_time_limit)
    simulator.set_monitor(monitor.check_state)
    if meshcat is not None and meshcat_html:
        meshcat.StartRecording(set_visualizations_while_recording=False)
        if built.overlay is not None:
            built.overlay.set_recording(True)
    simulator.Initialize()
    start = time.perf_counter()
    monitor.start()
    try:
        simulator.AdvanceTo(scenario.duration)
    except RuntimeError as e:
        # An integrator that cannot take a step has diverged if the state says so; anything
        # else is a bug and propagates.
        x = plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(context))
        v = x[plant.num_positions():]
        if np.all(np.isfinite(x)) and np.max(np.abs(v)) < 0.1 * _DIVERGED_SPEED:
            raise
        monitor.outcome, monitor.time = Outcome.DIVERGED, context.get_time()
        monitor.detail = f"the integrator stopped ({' '.join(str(e).split())[:120]})"
    wall = time.perf_counter() - start
    result = ScenarioResult(
        scenario=scenario.name, outcome=monitor.outcome, end_time=monitor.time,
        sim_time=context.get_time(), wall_time=wall, logs=built.logger.read(context),
        impulses=[float(np.linalg.norm(p.impulse_vector())) for p in scenario.pushes],
        detail=monitor.detail)
    if out is not None:
        result.out_dir = out
        files.append(result.logs.save_npz(out / "logs.npz"))
        if plots:
            from m2v2.analysis.plotting import plot_scenario
            files += plot_scenario(result.logs, scenario.name, out)
        if meshcat is not None and meshcat_html:
            meshcat.StopRecording()
            meshcat.PublishRecording()
            html = out / "replay.html"
            html.write_text(meshcat.StaticHtml())
            files.append(html)
        result.files = files
    return result
