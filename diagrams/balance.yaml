# Weight transfer and one-leg balance (Sec. 4.5.3, Sec. 5.1 before the push): the desired
# ICP moves to the centroid of the support foot, the other foot lifts and is held up by
# the swing sub-controller's hold, and the robot balances on one leg.
name: balance
description: >
  Stand, transfer the weight to the left foot from 0.5 s, lift the right foot, balance.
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
controller: !BalanceController
  balance:
    balance_side: left
    balance_start: 0.5
