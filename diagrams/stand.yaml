# Standing in double support under the balance controller (Sec. 4): state machine, capture
# region calculator and the virtual-model stance sub-controller, behind the SEA model, with
# the noisy IMU and encoders and the estimator in the loop.
name: stand
description: >
  Double support, desired ICP at the support polygon's centroid; sensor noise on.
duration: 10.0
control_period: 0.001
robot:
  plant:
    time_step: 0.001
    contact_model: point
    discrete_contact_approximation: lagged
  foot_contact: points
# A stance foot more than 5 mm higher than leg kinematics puts it beside the other is off the
# ground (unloaded, it floats on the nominal model's leg gravity compensation) and is no
# anchor for the pelvis (BUILD_NOTES.md, "Sweeps and robustness").
estimator:
  state: {lift_tolerance: 0.005}
controller: !BalanceController {}
