# Standing in double support in the nominal posture under a plain joint-space PD, behind the
# SEA model, with the noisy IMU and encoders and the estimator running (issue: foundation).
name: stand_pd
description: >
  Double support, nominal posture, joint-space PD behind the 40 Hz SEA model; sensor noise on.
duration: 10.0
control_period: 0.001
robot:
  plant:
    time_step: 0.001
    contact_model: point
    discrete_contact_approximation: lagged
  foot_contact: points
controller: !JointPd {}
