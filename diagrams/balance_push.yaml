# Balancing push recovery (Sec. 5.1, Figs. 14-15): stand, transfer to the left leg, balance
# on it, get pushed at the hips; the ICP leaves the foot, the robot steps into the 1-step
# capture region with the right leg and ends standing in double support.
name: balance_push
description: >
  One-leg balance on the left foot, a 21 N s forward push at 3.5 s, one recovery step.
duration: 6.0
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
pushes:
  - start: 3.5
    duration: 0.1
    impulse: 21.0
    direction: [1.0, 0.0, 0.0]
