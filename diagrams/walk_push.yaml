# Push recovery while walking (Sec. 5.2, Figs. 17-20): the paper's run. M2V2 walks at the
# paper's gait from a stop and is pushed to the left three times, 300 N for 0.05 s (15 N s) at
# the midpoint between the hips; each push is to be taken up by one adjusted step into the
# 1-step capture region, and it is to be still walking at the end. SEA model, sensor noise
# and the estimator in the loop. The push times were chosen 20 % into a left swing of the
# undisturbed walk on the code before the recovery work; on today's gait they land just after
# a right touchdown (in loading), so the left step that takes each push is a recovery step
# from double support. On the true state (`--set 'estimator: {use_ground_truth_state: true}'`)
# it recovers all three pushes, each with one faster, moved left step, and walks on (19 steps
# in 17 s). With the estimator in the loop the gait runs some 40 ms ahead and the first push
# lands just after the left swing starts; on this noise seed it recovers all three, each with
# one moved step (2026-12-22). Over noise seeds 0-19 (`m2v2 sweep sweeps/walk_push_seeds.yaml`) 9 of 20
# recover all three, and every fall but one comes after the third (BUILD_NOTES.md, "The
# touchdown before the profile's end").
name: walk_push
description: >
  Walk at 0.35 m/s from 1 s; 15 N s pushes to the left at the hips at 3.75, 8.73 and 13.71 s,
  each early in a left swing; the goal: still walking at 17 s.
duration: 17.0
control_period: 0.001
robot:
  plant:
    time_step: 0.001
    contact_model: point
    discrete_contact_approximation: lagged
  foot_contact: points
pushes:
  - {start: 3.75, duration: 0.05, impulse: 15.0, direction: [0.0, 1.0, 0.0]}
  - {start: 8.73, duration: 0.05, impulse: 15.0, direction: [0.0, 1.0, 0.0]}
  - {start: 13.71, duration: 0.05, impulse: 15.0, direction: [0.0, 1.0, 0.0]}
# The walking estimator: each stance foot on the sole point it rolls on, on the ground
# (StateEstimatorParams; BUILD_NOTES.md "Estimation and the swing leg while walking").
# lift_tolerance, max_anchor_roll: a stance foot that leaves the ground or rolls onto its edge
# (the rear foot after a wide recovery step) does not place the pelvis.
estimator:
  state: {rolling_contact: 0.0002, feet_on_ground: true, lift_tolerance: 0.01, max_anchor_roll: 0.1}
# The recovery triggers act at once here (footstep.disturbance_time, walking.pushed_time 0; the
# walking default waits 30 ms, which the continuous plant's estimate transients need): with
# the 30 ms wait this run on the true state falls at 9.98 s, at the second push (either wait
# alone: 10.1 / 10.9 s; 15 ms: 15.18 s, at the third). One rule that serves both is not found
# yet (BUILD_NOTES.md, "Push recovery while walking").
controller: !WalkingController
  footstep: {step_time_gain: 1.0, disturbance_time: 0.0}   # 0.35 m steps at 0.35 m/s: the paper's gait
  # pushed_wait_between: after a step that landed ahead of the ICP, the rear foot stays down
  # while the ICP is between the feet (lifted at once, the estimator run fell at 8.05 s).
  walking: {pushed_time: 0.0, pushed_wait_between: 0.03}
  commands:
    keyframes:
      - {time: 0.0, speed: 0.0, heading: 0.0}
      - {time: 1.0, speed: 0.0, heading: 0.0}
      - {time: 1.01, speed: 0.35, heading: 0.0}
