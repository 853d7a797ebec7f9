"""The estimator as one sub-Diagram: IMU orientation filter, then leg-kinematics state and CoM
(Sec. 4, Sec. 6.4). It sees what the real robot senses and nothing else."""

from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder

from m2v2.estimation.imu_estimator import ImuEstimator, ImuEstimatorParams
from m2v2.estimation.state_estimator import StateEstimator, StateEstimatorParams
from m2v2.model import PELVIS


@dataclass
class EstimatorParams:
    """The estimator's two blocks. use_ground_truth_state: the debug switch that feeds the
    controller the plant's true state instead of this estimate (the estimate is still run and
    logged)."""

    imu: ImuEstimatorParams = field(default_factory=ImuEstimatorParams)
    state: StateEstimatorParams = field(default_factory=StateEstimatorParams)
    use_ground_truth_state: bool = False


def build_estimator(plant: MultibodyPlant, period: float, initial_state: np.ndarray,
                    params: EstimatorParams = EstimatorParams()) -> Diagram:
    """The estimator Diagram on the controller's own `plant`, ticking every `period` s.

    `initial_state` ([q; v]): the known start, which defines the world frame.
    Inputs: `gyro` (3) [rad/s], `accel` (3) [m/s^2] (pelvis frame), `joint_state` (24),
      `feet_in_contact` (2: left, right; > 0.5 in contact, from the controller's state machine).
    Outputs: `estimated_state` ([q; v] of the plant layout), `com` (3) [m], `com_velocity`
      (3) [m/s] in world, `estimate_valid` (1: 0 once the estimate is not to be believed),
      `pelvis_orientation` (4, quaternion [w, x, y, z]) and
      `pelvis_angular_velocity` (3) [rad/s, world] of the IMU filter.
    """
    instance = plant.GetModelInstanceByName("m2v2")
    quaternion = plant.GetBodyByName(PELVIS, instance).floating_positions_start()
    b = DiagramBuilder()
    imu = b.AddNamedSystem("imu_estimator", ImuEstimator(
        period, params.imu, initial_orientation=initial_state[quaternion:quaternion + 4]))
    state = b.AddNamedSystem("state_estimator", StateEstimator(plant, instance, period,
                                                               initial_state, params.state))
    for name in ("pelvis_orientation", "pelvis_angular_velocity"):
        b.Connect(imu.GetOutputPort(name), state.GetInputPort(name))
        b.ExportOutput(imu.GetOutputPort(name), name)
    b.ExportInput(imu.GetInputPort("gyro"), "gyro")
    b.ExportInput(imu.GetInputPort("accel"), "accel")
    b.ExportInput(state.GetInputPort("joint_state"), "joint_state")
    b.ExportInput(state.GetInputPort("feet_in_contact"), "feet_in_contact")
    for name in ("estimated_state", "com", "com_velocity", "estimate_valid"):
        b.ExportOutput(state.GetOutputPort(name), name)
    diagram = b.Build()
    diagram.set_name("estimator")
    return diagram
