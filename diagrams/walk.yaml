# Walking on flat ground (Sec. 4.1, 4.3.2, 4.5, 5.2; Fig. 16): start from a stop, walk, stop in
# double support. SEA model, sensor noise and the estimator in the loop.
# 26 steps start to stop at the paper's gait (BUILD_NOTES.md, "Walking on flat ground").
name: walk
description: >
  Stand, start walking at 1 s at 0.35 m/s in the paper's gait (0.35 m steps 0.20 m wide),
  stop at 25 s.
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
controller: !WalkingController
  footstep: {step_time_gain: 1.0}   # 0.35 m steps at 0.35 m/s: the paper's gait
  commands:
    keyframes:
      - {time: 0.0, speed: 0.0, heading: 0.0}
      - {time: 1.0, speed: 0.0, heading: 0.0}
      - {time: 1.01, speed: 0.35, heading: 0.0}
      - {time: 25.0, speed: 0.35, heading: 0.0}
      - {time: 25.01, speed: 0.0, heading: 0.0}
