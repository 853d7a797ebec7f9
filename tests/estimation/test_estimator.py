"""The estimator sub-Diagram: its wiring and when it samples (EstimatorParams.lead)."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from m2v2.control.support_geometry import controller_plant
from m2v2.estimation.estimator import EstimatorParams, build_estimator
from m2v2.estimation.imu_estimator import ImuEstimatorParams
from m2v2.model import Posture, standing_state


def _estimator(params: EstimatorParams):
    plant = controller_plant()
    x0 = standing_state(plant, plant.GetModelInstanceByName("m2v2"), Posture(), [0.0, 0.0], 0.0)
    diagram = build_estimator(plant, 0.001, x0, params)
    context = diagram.CreateDefaultContext()
    diagram.GetInputPort("gyro").FixValue(context, [0.0, 0.0, 1.0])     # turning at 1 rad/s
    diagram.GetInputPort("accel").FixValue(context, [0.0, 0.0, 9.81])
    joints = np.zeros(24)
    joints[:12] = x0[7:19]
    diagram.GetInputPort("joint_state").FixValue(context, joints)
    diagram.GetInputPort("feet_in_contact").FixValue(context, [1.0, 1.0])
    return diagram, context


def _yaw_rate_at(params: EstimatorParams, t: float) -> float:
    diagram, context = _estimator(params)
    simulator = Simulator(diagram, context)
    simulator.AdvanceTo(t)
    return float(diagram.GetOutputPort("pelvis_angular_velocity").Eval(simulator.get_context())[2])


def test_with_a_lead_the_estimate_is_made_before_the_controllers_tick():
    # Without a lead the first update is at the tick t = 0 (seen from then on); with 0.2 ms the
    # IMU filter first updates at 0.8 ms, before the controller's tick at 1 ms.
    assert _yaw_rate_at(EstimatorParams(), 0.0) == pytest.approx(1.0)
    lead = EstimatorParams(lead=0.0002)
    assert _yaw_rate_at(lead, 0.00079) == 0.0
    assert _yaw_rate_at(lead, 0.00081) == pytest.approx(1.0)


def test_a_lead_of_a_period_or_more_is_refused_by_name():
    with pytest.raises(ValueError, match="estimator.lead"):
        _estimator(EstimatorParams(lead=0.001))


def test_compensation_is_wired_to_the_state_estimators_velocity():
    diagram, _ = _estimator(EstimatorParams(imu=ImuEstimatorParams(acceleration_compensation=25.0)))
    assert not diagram.HasAnyDirectFeedthrough()
    imu = diagram.GetSubsystemByName("imu_estimator")
    assert imu.HasInputPort("pelvis_velocity")


def test_the_heading_correction_is_exported_only_with_the_heading_loop_on():
    from m2v2.estimation.state_estimator import StateEstimatorParams
    off, _ = _estimator(EstimatorParams())
    assert not off.HasOutputPort("heading_correction")
    on, context = _estimator(EstimatorParams(state=StateEstimatorParams(heading_kp=10.0, heading_ki=2.0)))
    assert on.GetOutputPort("heading_correction").Eval(context) == pytest.approx([0.0, 0.0])
    with pytest.raises(ValueError, match="heading_turn"):
        StateEstimatorParams(heading_turn=0.0).validate()
