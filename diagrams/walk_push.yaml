# Push recovery while walking (Sec. 5.2, Figs. 17-20): the paper's run. M2V2 walks at the
# paper's gait from a stop and is pushed to the left three times while its left foot swings,
# 300 N for 0.05 s (15 N s) at the midpoint between the hips; each push is taken up by one
# adjusted step into the 1-step capture region, and it is still walking at the end. SEA model,
# sensor noise and the estimator in the loop. The push times fall early in a left swing of
# the undisturbed walk (its left swings start at 3.49, 8.52 and 13.59 s); the run after each
# push keeps that rhythm closely enough that every push meets a left swing (checked in
# tests/control/walking/test_walking_push.py).
name: walk_push
description: >
  Walk at 0.35 m/s from 1 s; 15 N s pushes to the left at the hips at 3.6, 8.6 and 13.7 s,
  each early in a left swing; still walking at 17 s.
duration: 17.0
control_period: 0.001
robot:
  plant:
    time_step: 0.001
    contact_model: point
    discrete_contact_approximation: lagged
  foot_contact: points
pushes:
  - {start: 3.6, duration: 0.05, impulse: 15.0, direction: [0.0, 1.0, 0.0]}
  - {start: 8.6, duration: 0.05, impulse: 15.0, direction: [0.0, 1.0, 0.0]}
  - {start: 13.7, duration: 0.05, impulse: 15.0, direction: [0.0, 1.0, 0.0]}
controller: !WalkingController
  commands:
    keyframes:
      - {time: 0.0, speed: 0.0, heading: 0.0}
      - {time: 1.0, speed: 0.0, heading: 0.0}
      - {time: 1.01, speed: 0.35, heading: 0.0}
