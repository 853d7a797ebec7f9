"""Scenario configuration: one dataclass tree, loaded from YAML with yaml_load_typed.

A wrong key or type in the YAML is an error naming the key; values are then checked by
`Scenario.validate()` so that a bad number fails before any simulation starts.
"""


import math
import pathlib
from dataclasses import dataclass, field

from pydrake.common.yaml import yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig

from m2v2.balance_controller import BalanceControllerParams
from m2v2.imu_estimator import ImuEstimatorParams
from m2v2.joint_pd import JointPdParams
from m2v2.model import DEFAULT_MODEL_URL, Posture, resolve_model
from m2v2.plant_diagram import FOOT_CONTACT_CHOICES, GroundParams
from m2v2.push_disturbance import Push
from m2v2.sea_actuators import SeaParams
from m2v2.sensors import SensorParams
from m2v2.state_estimator import StateEstimatorParams

CONTROLLERS = ("joint_pd", "balance")


class ScenarioError(ValueError):
    """A scenario file or value is wrong; the message names the file and the culprit."""


@dataclass
class InitialCondition:
    """Start at rest in double support: posture, pelvis x-y [m] and yaw [rad] in world."""

    posture: Posture = field(default_factory=Posture)
    pelvis_xy: list[float] = field(default_factory=lambda: [0.0, 0.0])
    yaw: float = 0.0


@dataclass
class FallParams:
    """The experimenter's fall detector (reads ground truth; the controller never does):
    fallen when the pelvis is below `pelvis_height_min` [m] or tilted more than `tilt_max` [rad]."""

    pelvis_height_min: float = 0.9
    tilt_max: float = 0.7


def _default_plant_config() -> MultibodyPlantConfig:
    return MultibodyPlantConfig(time_step=0.001, contact_model="point",
                                discrete_contact_approximation="lagged", stiction_tolerance=1e-4)


@dataclass
class Scenario:
    """Everything one simulation run needs. Times in s, lengths in m, SI throughout.

    plant / simulator: Drake's own configs (time_step 0 makes the plant continuous, integrated
    by `simulator.integration_scheme`). control_period: the controller's tick.
    use_ground_truth_state: debug switch that feeds the controller the plant's true state
    instead of the estimator's.
    """

    name: str = "stand"
    description: str = ""
    model: str = DEFAULT_MODEL_URL
    duration: float = 10.0
    plant: MultibodyPlantConfig = field(default_factory=_default_plant_config)
    simulator: SimulatorConfig = field(default_factory=SimulatorConfig)
    foot_contact: str = "points"
    ground: GroundParams = field(default_factory=GroundParams)
    control_period: float = 0.001
    log_period: float = 0.002
    seed: int = 0
    initial: InitialCondition = field(default_factory=InitialCondition)
    actuators: SeaParams = field(default_factory=SeaParams)
    sensors: SensorParams = field(default_factory=SensorParams)
    imu_estimator: ImuEstimatorParams = field(default_factory=ImuEstimatorParams)
    state_estimator: StateEstimatorParams = field(default_factory=StateEstimatorParams)
    use_ground_truth_state: bool = False
    controller: str = "joint_pd"  # or "balance" (Sec. 4: state machine + stance controller)
    joint_pd: JointPdParams = field(default_factory=JointPdParams)
    balance_controller: BalanceControllerParams = field(default_factory=BalanceControllerParams)
    pushes: list[Push] = field(default_factory=list)
    fall: FallParams = field(default_factory=FallParams)

    def validate(self) -> None:
        """Raises ScenarioError naming the first bad value."""
        try:
            self._validate()
        except ValueError as e:
            raise ScenarioError(f"scenario '{self.name}': {e}") from None

    def _validate(self) -> None:
        resolve_model(self.model)
        positive = {"duration": self.duration, "control_period": self.control_period,
                    "log_period": self.log_period}
        for name, value in positive.items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value}")
        if not (math.isfinite(self.plant.time_step) and self.plant.time_step >= 0):
            raise ValueError(f"plant.time_step must be >= 0 (0: continuous), got {self.plant.time_step}")
        if self.plant.time_step == 0 and self.simulator.max_step_size > self.control_period:
            raise ValueError(f"simulator.max_step_size ({self.simulator.max_step_size}) must not "
                             f"exceed control_period ({self.control_period}) for a continuous plant")
        if self.foot_contact not in FOOT_CONTACT_CHOICES:
            raise ValueError(f"foot_contact must be one of {FOOT_CONTACT_CHOICES}, got '{self.foot_contact}'")
        if self.controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {CONTROLLERS}, got '{self.controller}'")
        if len(self.initial.pelvis_xy) != 2:
            raise ValueError(f"initial.pelvis_xy must be 2 numbers, got {self.initial.pelvis_xy}")
        if not math.isfinite(self.ground.friction) or self.ground.friction <= 0:
            raise ValueError(f"ground.friction must be > 0, got {self.ground.friction}")
        self.actuators.validate()
        self.sensors.validate()
        self.joint_pd.validate()
        self.balance_controller.balance.validate()
        for i, p in enumerate(self.pushes):
            p.validate(f"pushes[{i}]")


def load_scenario(filename: str | pathlib.Path) -> Scenario:
    """Reads a scenario YAML file (keys as in Scenario; missing keys keep their defaults).

    Raises ScenarioError naming the file and the unknown key, wrong type or bad value.
    """
    path = pathlib.Path(filename)
    if not path.is_file():
        raise ScenarioError(f"scenario file not found: '{filename}'")
    try:
        scenario = yaml_load_typed(schema=Scenario, filename=str(path), defaults=Scenario())
    except (RuntimeError, ValueError, TypeError) as e:
        raise ScenarioError(f"{path}: {e}") from None
    try:
        scenario.validate()
    except ScenarioError as e:
        raise ScenarioError(f"{path}: {e}") from None
    return scenario
