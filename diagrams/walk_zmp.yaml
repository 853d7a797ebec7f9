# The ZMP-preview walking baseline (Kajita et al. 2003; Tedrake et al. 2015) on the paper's
# gait of diagrams/walk.yaml: footsteps planned once from the command (0.30 m steps 0.20 m
# wide, 0.9 s a step), Drake's ZmpPlanner for the CoM, the same stance and swing
# sub-controllers, no step adjustment. SEA model, sensor noise and the estimator in the loop
# (the measured figures in BUILD_NOTES.md say whether they used the ground-truth switch,
# --set 'estimator: {use_ground_truth_state: true}').
name: walk_zmp
description: >
  ZMP-preview baseline: stand, start walking at 1 s at 0.35 m/s, stop at 25 s.
duration: 30.0
control_period: 0.001
robot:
  plant:
    time_step: 0.001
    contact_model: point
    discrete_contact_approximation: lagged
  foot_contact: points
# The walking estimator: each stance foot on the sole point it rolls on, on the ground
# (StateEstimatorParams; BUILD_NOTES.md "Estimation and the swing leg while walking").
estimator:
  state: {rolling_contact: 0.0002, feet_on_ground: true}
controller: !ZmpPreviewController
  commands:
    keyframes:
      - {time: 0.0, speed: 0.0, heading: 0.0}
      - {time: 1.0, speed: 0.0, heading: 0.0}
      - {time: 1.01, speed: 0.35, heading: 0.0}
      - {time: 25.0, speed: 0.35, heading: 0.0}
      - {time: 25.01, speed: 0.0, heading: 0.0}
