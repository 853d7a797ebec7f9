# The paper's walking pushes (Sec. 5.2, Figs. 17-20) on the ZMP-preview baseline: the gait of
# walk_zmp.yaml, pushed to the left at the midpoint between the hips with 300 N for 0.05 s
# (15 N s) three times while the left foot swings, at about 4, 8.5 and 13 s. The plan's left
# swings begin (after the 0.05 s pre-swing) at 4.36, 7.96 and 13.36 s and last 0.7 s; each
# push lands 45 % into one. The baseline keeps its planned footsteps whatever the push does.
# SEA model, sensor noise and the estimator in the loop.
name: walk_zmp_push
description: >
  ZMP-preview baseline walking at 0.35 m/s, three 15 N s pushes to the left during left swing.
duration: 16.0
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
pushes:
  - {start: 4.675, duration: 0.05, force: [0.0, 300.0, 0.0]}
  - {start: 8.275, duration: 0.05, force: [0.0, 300.0, 0.0]}
  - {start: 13.675, duration: 0.05, force: [0.0, 300.0, 0.0]}
