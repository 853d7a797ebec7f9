# Walking with a 90 degree change of walking direction (Sec. 4.3.2: footstep yaw = desired walking
# direction; Sec. 4.5.2: the body's yaw follows). The heading ramps over 5 s; each step turns by
# at most the footstep calculator's max_turn, so the turn takes several steps.
name: walk_turn
description: >
  Start at 1 s, walk at 0.3 m/s, turn left by 90 degrees between 6 and 11 s, stop at 18 s.
duration: 22.0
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
  commands:
    keyframes:
      - {time: 0.0, speed: 0.0, heading: 0.0}
      - {time: 1.0, speed: 0.0, heading: 0.0}
      - {time: 1.01, speed: 0.3, heading: 0.0}
      - {time: 6.0, speed: 0.3, heading: 0.0}
      - {time: 11.0, speed: 0.3, heading: 1.5708}
      - {time: 18.0, speed: 0.3, heading: 1.5708}
      - {time: 18.01, speed: 0.0, heading: 1.5708}
