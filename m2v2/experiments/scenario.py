"""Scenario configuration: one dataclass tree, loaded from YAML with yaml_load_typed.

As in Drake's hardware_sim: a scenario file, then YAML text on top of it (`data`, e.g.
`m2v2 simulate FILE --set 'duration: 2'`) with the same merge semantics, the controller chosen
by YAML tag (`controller: !BalanceController {...}`), and every run stores the scenario it ran
(`dump_scenario`). A wrong key, type, tag or value is a ScenarioError of one line naming the
file and the key's YAML path, before any simulation starts.
"""

import math
import pathlib
from collections.abc import Sequence
from dataclasses import dataclass, field

import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from m2v2 import params as check
from m2v2.analysis.meshcat_overlay import OverlayParams
from m2v2.control.controllers import CONTROLLERS, ControllerParams
from m2v2.control.joint_pd import JointPd
from m2v2.estimation.estimator import EstimatorParams
from m2v2.model import Posture, resolve_model
from m2v2.robot.plant import FOOT_CONTACT_CHOICES
from m2v2.robot.push_disturbance import Push
from m2v2.robot.station import SimulatedRobot
from m2v2.terrain import FlatGround, Terrain

_LOG_PERIOD_MAX = 0.1


class ScenarioError(ValueError):
    """A scenario file or value is wrong; the message names the file and the culprit."""


@dataclass
class InitialCondition:
    """Start at rest in double support: posture, pelvis x-y [m] and yaw [rad] in world."""

    posture: Posture = field(default_factory=Posture)
    pelvis_xy: list[float] = field(default_factory=lambda: [0.0, 0.0])
    yaw: float = 0.0

    def validate(self, where: str = "initial") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        check.number(f"{where}.posture", "knee_bend", self.posture.knee_bend, lo=0.05, hi=2.0)
        check.number(f"{where}.posture", "hip_roll", self.posture.hip_roll, lo=-0.5, hi=0.5)
        check.vector(where, "pelvis_xy", self.pelvis_xy, 2)
        check.number(where, "yaw", self.yaw)


@dataclass
class FallParams:
    """The experimenter's fall detector (reads ground truth; the controller never does):
    fallen when the pelvis is below `pelvis_height_min` [m] or tilted more than `tilt_max` [rad]."""

    pelvis_height_min: float = 0.9
    tilt_max: float = 0.7

    def validate(self, where: str = "fall") -> None:
        """Raises ValueError naming the bad field by its YAML path."""
        check.number(where, "pelvis_height_min", self.pelvis_height_min)
        check.number(where, "tilt_max", self.tilt_max, lo=0.0, lo_open=True, hi=math.pi)


@dataclass
class Scenario:
    """Everything one simulation run needs. Times in s, lengths in m, SI throughout.

    robot: the simulated M2V2 (Drake's MultibodyPlantConfig, SEAs, sensors, ground);
    simulator: Drake's SimulatorConfig (integrator for a continuous plant); control_period:
    the controller's and estimator's tick, also the sensors' sample period; log_period: how
    often every signal is logged; seed: the sensor noise's random seed; estimator: the IMU
    and state estimators (and the ground-truth debug switch); controller: one controller type,
    chosen by YAML tag (m2v2.control.controllers); pushes: at the hip midpoint (Sec. 5);
    visualization: the Meshcat overlays (ICP, CoP, regions, steps, push) on or off, and their
    rate, for runs with a Meshcat; terrain: what the robot stands on, by YAML tag
    (`!FlatGround {}`, the default, or `!SteppingStones {...}`: m2v2.terrain), built into the
    simulated world and told to the controller from the same object.
    """

    name: str = "stand"
    description: str = ""
    duration: float = 10.0
    control_period: float = 0.001
    log_period: float = 0.002
    seed: int = 0
    robot: SimulatedRobot = field(default_factory=SimulatedRobot)
    simulator: SimulatorConfig = field(default_factory=SimulatorConfig)
    initial: InitialCondition = field(default_factory=InitialCondition)
    estimator: EstimatorParams = field(default_factory=EstimatorParams)
    controller: ControllerParams = field(default_factory=JointPd)
    pushes: list[Push] = field(default_factory=list)
    fall: FallParams = field(default_factory=FallParams)
    visualization: OverlayParams = field(default_factory=OverlayParams)
    terrain: Terrain = field(default_factory=FlatGround)

    def validate(self) -> None:
        """Raises ScenarioError naming the first bad value by its YAML path."""
        try:
            self._validate()
        except ValueError as e:
            raise ScenarioError(f"scenario '{self.name}': {e}") from None

    def _validate(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"name: expected a non-empty string, got {self.name!r}")
        for name in ("duration", "control_period", "log_period"):
            check.positive("", name, getattr(self, name))
        # Logs sample whole controller ticks, at 10 Hz at least: the figures of merit and plots
        # resolve the ICP's 0.31 s falling time constant.
        ticks = self.log_period / self.control_period
        if ticks < 1 - 1e-9 or abs(ticks - round(ticks)) > 1e-6 or self.log_period > _LOG_PERIOD_MAX:
            raise ValueError(f"log_period: expected a whole multiple of control_period "
                             f"({self.control_period:g} s) up to {_LOG_PERIOD_MAX:g} s, got {self.log_period:g}")
        check.integer("", "seed", self.seed, lo=0)
        if self.seed > 2**32 - 1:
            raise ValueError(f"seed: expected an integer < 2^32, got {self.seed}")
        self._validate_robot()
        self._validate_simulator()
        self.initial.validate("initial")
        self.estimator.imu.validate("estimator.imu")
        self.estimator.state.validate("estimator.state")
        self.controller.validate("controller")
        for i, p in enumerate(self.pushes):
            p.validate(f"pushes[{i}]")
        self.fall.validate("fall")
        self.visualization.validate("visualization")
        self.terrain.validate("terrain")

    def _validate_robot(self) -> None:
        r = self.robot
        try:
            resolve_model(r.model)
        except ValueError as e:
            raise ValueError(f"robot.model: {e}") from None
        check.number("robot.plant", "time_step", r.plant.time_step, lo=0.0)
        check.choice("robot", "foot_contact", r.foot_contact, FOOT_CONTACT_CHOICES)
        r.ground.validate("robot.ground")
        r.actuators.validate("robot.actuators")
        r.sensors.validate("robot.sensors")
        r.model_error.validate("robot.model_error")
        try:
            # Drake checks its own config's names (contact_model, discrete approximation, ...)
            # when it builds a plant; an empty one costs a millisecond.
            AddMultibodyPlant(r.plant, DiagramBuilder())
        except RuntimeError as e:
            raise ValueError(f"robot.plant: {_one_line(e)}") from None

    def _validate_simulator(self) -> None:
        s = self.simulator
        check.positive("simulator", "max_step_size", s.max_step_size)
        check.positive("simulator", "accuracy", s.accuracy)
        check.nonnegative("simulator", "target_realtime_rate", s.target_realtime_rate)
        try:
            ApplySimulatorConfig(s, Simulator(ConstantVectorSource([0.0])))
        except (RuntimeError, ValueError) as e:
            raise ValueError(f"simulator: {_one_line(e)}") from None
        if self.robot.plant.time_step == 0 and s.max_step_size > self.control_period:
            raise ValueError(f"simulator.max_step_size: must not exceed control_period "
                             f"({self.control_period:g} s) for a continuous plant, got {s.max_step_size:g}")


def _one_line(e: BaseException) -> str:
    return " ".join(str(e).split())


def load_scenario(filename: str | pathlib.Path | None = None,
                  data: str | Sequence[str] | None = None) -> Scenario:
    """Reads a scenario: the YAML file `filename` (keys as in Scenario; missing keys keep
    their defaults), then each YAML text in `data` on top of it, in order (hardware_sim's
    semantics: a text's keys replace or merge into what came before; a `controller:` text
    must carry its tag, e.g. `controller: !BalanceController {balance: {balance_side: right}}`).

    Raises ScenarioError of one line naming the file (or the override) and the key's path for
    a missing file, a YAML syntax error, an unknown key, tag or type, or a bad value.
    """
    scenario = Scenario()
    if filename is not None:
        path = pathlib.Path(filename)
        if not path.is_file():
            raise ScenarioError(f"scenario file not found: '{filename}'")
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as e:
            raise ScenarioError(f"{path}: cannot read it as text ({_one_line(e)})") from None
        scenario = _load_text(text, scenario, str(path))
    if isinstance(data, str):
        data = [data]
    for i, text in enumerate(data or ()):
        scenario = _load_text(text, scenario, f"override {text.strip()!r}" if len(data) == 1
                              else f"override {i + 1} {text.strip()!r}")
    where = str(filename) if filename is not None else "scenario"
    if data:
        where += " with its overrides" if filename is not None else " from overrides"
    try:
        scenario.validate()
    except ScenarioError as e:
        raise ScenarioError(f"{where}: {e}") from None
    return scenario


def _load_text(text: str, defaults: Scenario, where: str) -> Scenario:
    if "\0" in text:
        raise ScenarioError(f"{where}: contains NUL bytes, not a YAML text file")
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise ScenarioError(f"{where}: YAML syntax error{at}: {getattr(e, 'problem', None) or _one_line(e)}") from None
    if node is None:
        return defaults
    if not isinstance(node, yaml.MappingNode):
        raise ScenarioError(f"{where}: expected a mapping of scenario keys, got {_kind(node)}")
    for k, v in node.value:
        if k.value == "controller" and not isinstance(v, yaml.MappingNode):
            raise ScenarioError(f"{where}: controller: expected one of the controller types with its "
                                f"tag ({', '.join(f'!{t.__name__} {{...}}' for t in CONTROLLERS)}), "
                                f"got {_one_line(yaml.serialize(v)).removesuffix(' ...')!r}")
    bad_tag = _python_tag(node)
    if bad_tag:
        raise ScenarioError(f"{where}: the tag '{bad_tag}' is not allowed in a scenario")
    try:
        return yaml_load_typed(schema=Scenario, data=text, defaults=defaults)
    except Exception as e:  # noqa: BLE001 -- Drake's yaml raises RuntimeError, ValueError, TypeError, ...
        key = _culprit(node, defaults)
        detail = _one_line(e)
        if key and key.split(".")[0].split("[")[0] == "controller" and not _tagged(node, "controller"):
            detail += (" (a controller needs its type's tag, e.g. 'controller: !BalanceController "
                       "{...}'; the types are " + ", ".join(f"!{t.__name__}" for t in CONTROLLERS) + ")")
        raise ScenarioError(f"{where}: {key + ': ' if key else ''}{detail}") from None


def _tagged(root: yaml.MappingNode, key: str) -> bool:
    """Whether `key`'s value in the document carries an explicit tag."""
    for k, v in root.value:
        if k.value == key:
            return not v.tag.startswith("tag:yaml.org,2002:")
    return False


def _kind(node) -> str:
    return {yaml.ScalarNode: "a single value", yaml.SequenceNode: "a list"}.get(type(node), "something else")


def _python_tag(node) -> str | None:
    """The first `!!python/...` tag in the document, if any (never constructed, just refused)."""
    if node.tag.startswith("tag:yaml.org,2002:python/"):
        return "!!" + node.tag[len("tag:yaml.org,2002:"):]
    children = []
    if isinstance(node, yaml.MappingNode):
        children = [n for kv in node.value for n in kv]
    elif isinstance(node, yaml.SequenceNode):
        children = node.value
    for child in children:
        found = _python_tag(child)
        if found:
            return found
    return None


def _culprit(root: yaml.MappingNode, defaults: Scenario) -> str | None:
    """The YAML path (e.g. 'controller.swing.kp') of the deepest key whose value, loaded on
    its own, fails: Drake's messages name the value, this names the key."""

    def fails(doc: yaml.Node) -> bool:
        try:
            yaml_load_typed(schema=Scenario, data=yaml.serialize(doc), defaults=defaults)
        except Exception:  # noqa: BLE001
            return True
        return False

    def search(node, wrap, path):
        # `wrap(child)` rebuilds the document down to `node` with only `child` inside it.
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                sub = (lambda child, k=k, node=node: wrap(yaml.MappingNode(node.tag, [(k, child)])))
                if fails(sub(v)):
                    key = f"{path}.{k.value}" if path else str(k.value)
                    return search(v, sub, key) or key
        elif isinstance(node, yaml.SequenceNode):
            for i, v in enumerate(node.value):
                sub = (lambda child, node=node: wrap(yaml.SequenceNode(node.tag, [child])))
                if fails(sub(v)):
                    return search(v, sub, f"{path}[{i}]") or f"{path}[{i}]"
        return None

    return search(root, lambda child: child, "")


def dump_scenario(scenario: Scenario) -> str:
    """The whole resolved scenario as YAML (every field, defaults included): given back to
    load_scenario it reproduces the run."""
    return yaml_dump_typed(scenario)

