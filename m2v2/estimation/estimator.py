"""The estimator as one sub-Diagram: IMU orientation filter, then leg-kinematics state and CoM
(Sec. 4, Sec. 6.4). It sees what the real robot senses and nothing else."""

from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder

from m2v2.estimation.imu_estimator import ImuEstimator, ImuEstimatorParams
from m2v2.estimation.state_estimator import StateEstimator, StateEstimatorParams
from m2v2.model import PELVIS
from m2v2.terrain import stone_tops


@dataclass
class EstimatorParams:
    """The estimator's two blocks. use_ground_truth_state: the debug switch that feeds the
    controller the plant's true state instead of this estimate (the estimate is still run and
    logged).

    lead [s]: 0 (the default): the estimator samples the sensors at the controller's tick, and
    the controller acts on that estimate at its next tick, one period later. > 0: the sensors
    are read and the estimate made this long before the controller's tick (the IMU filter at
    -lead, the leg kinematics at -lead/2), so the controller acts on sensors lead old, as a
    real robot's loop does (read, estimate, control in one cycle) and as the true-state switch
    does. Less than a period, and a whole multiple of the integrator's step on a continuous
    plant so the events fall on steps. The continuous walking scenario sets it (BUILD_NOTES.md,
    "Walking on flat ground"); the balancing envelopes were measured without it.
    """

    imu: ImuEstimatorParams = field(default_factory=ImuEstimatorParams)
    state: StateEstimatorParams = field(default_factory=StateEstimatorParams)
    use_ground_truth_state: bool = False
    lead: float = 0.0


def build_estimator(plant: MultibodyPlant, period: float, initial_state: np.ndarray,
                    params: EstimatorParams = EstimatorParams(), terrain=None) -> Diagram:
    """The estimator Diagram on the controller's own `plant`, ticking every `period` s.

    `initial_state` ([q; v]): the known start, which defines the world frame. `terrain`
    (m2v2.terrain's FlatGround or SteppingStones; None: flat): on stepping stones the state
    estimator is given the stone tops (StateEstimatorParams.anchor_on_stones), and the
    Diagram has one more output, `terrain_correction` (2) [m]; with the state estimator's
    heading loop on (StateEstimatorParams.heading_kp, heading_ki) another, `heading_correction`
    (2: the yaw correction [rad], the integral of its error [rad s]). The yaw correction is
    the state estimator's: `pelvis_orientation` here stays the IMU filter's, uncorrected.
    Inputs: `gyro` (3) [rad/s], `accel` (3) [m/s^2] (pelvis frame), `joint_state` (24),
      `feet_in_contact` (2: left, right; > 0.5 in contact, from the controller's state machine).
    Outputs: `estimated_state` ([q; v] of the plant layout), `com` (3) [m], `com_velocity`
      (3) [m/s] in world, `estimate_valid` (1: 0 once the estimate is not to be believed),
      `pelvis_orientation` (4, quaternion [w, x, y, z]) and
      `pelvis_angular_velocity` (3) [rad/s, world] of the IMU filter.
    """
    if not 0.0 <= params.lead < period:
        raise ValueError(f"estimator.lead: expected 0 <= lead < the control period ({period:g} s), "
                         f"got {params.lead:g}")
    # Update offsets within the period: the IMU filter first, then the leg kinematics on its
    # fresh orientation, both before the controller's tick at the period's end.
    imu_offset, state_offset = (period - params.lead, period - 0.5 * params.lead) if params.lead > 0 else (0.0, 0.0)
    instance = plant.GetModelInstanceByName("m2v2")
    quaternion = plant.GetBodyByName(PELVIS, instance).floating_positions_start()
    b = DiagramBuilder()
    imu = b.AddNamedSystem("imu_estimator", ImuEstimator(
        period, params.imu, initial_orientation=initial_state[quaternion:quaternion + 4], offset=imu_offset,
        velocity_cutoff=params.state.velocity_cutoff))
    state = b.AddNamedSystem("state_estimator", StateEstimator(plant, instance, period,
                                                               initial_state, params.state, offset=state_offset,
                                                               stone_tops=stone_tops(terrain) if terrain else None))
    for name in ("pelvis_orientation", "pelvis_angular_velocity"):
        b.Connect(imu.GetOutputPort(name), state.GetInputPort(name))
        b.ExportOutput(imu.GetOutputPort(name), name)
    if imu.HasInputPort("pelvis_velocity"):
        # The tilt filter takes the body's own acceleration out of the accelerometer: the
        # rate of the leg-kinematics pelvis velocity (a tick old; the state is its output).
        b.Connect(state.GetOutputPort("pelvis_velocity"), imu.GetInputPort("pelvis_velocity"))
    b.ExportInput(imu.GetInputPort("gyro"), "gyro")
    b.ExportInput(imu.GetInputPort("accel"), "accel")
    b.ExportInput(state.GetInputPort("joint_state"), "joint_state")
    b.ExportInput(state.GetInputPort("feet_in_contact"), "feet_in_contact")
    for name in ("estimated_state", "com", "com_velocity", "estimate_valid"):
        b.ExportOutput(state.GetOutputPort(name), name)
    for name in ("terrain_correction", "heading_correction"):
        if state.HasOutputPort(name):
            b.ExportOutput(state.GetOutputPort(name), name)
    diagram = b.Build()
    diagram.set_name("estimator")
    return diagram
