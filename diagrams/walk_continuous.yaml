# walk.yaml on the paper's setting: a continuous plant integrated by fixed-step RK3 at 0.1 ms
# (Drake has no RK4). Start from a stop, walk the paper's gait, stop in double support; SEA
# model, sensor noise and the estimator in the loop (BUILD_NOTES.md, "Walking on flat ground").
name: walk_continuous
description: >
  walk.yaml on the continuous plant (RK3, 0.1 ms): stand, start walking at 1 s at 0.35 m/s in
  the paper's gait (0.35 m steps 0.20 m wide), stop at 25 s.
duration: 30.0
control_period: 0.001
robot:
  # stiction_tolerance: the regularized friction's slope must suit the explicit 0.1 ms step
  # (BUILD_NOTES.md, "Plant and integrator settings that stand"). The joints' mechanical
  # stops (robot.joint_stops) are on by default on a continuous plant.
  plant: {time_step: 0.0, stiction_tolerance: 0.001}
  foot_contact: points
simulator: {integration_scheme: runge_kutta3, max_step_size: 0.0001, use_error_control: false}
# walk.yaml's estimator; the tilt filter takes the body's own acceleration out of the
# accelerometer (ImuEstimatorParams.acceleration_compensation), and the sensors are read and
# the estimate made 0.2 ms before the controller's tick (EstimatorParams.lead).
estimator:
  lead: 0.0002
  imu: {acceleration_compensation: 25.0}
  state: {rolling_contact: 0.0002, feet_on_ground: true}
# Two of the walking push-recovery mechanisms are off here (this walk is not pushed; on the
# continuous plant both act in undisturbed walking and cost the walk, BUILD_NOTES.md "Walking
# on flat ground"): recovery_speed_scale 1, no faster swing for a step the capture region has
# moved (the region moves about one step in four by 3-4 cm here, and at 2x that step landed
# 4.5 cm off its target, at 1x within 1.1 cm); and the paper's Eq. 4 fallback (the foot vertex
# nearest the control line) instead of the foot point nearest the ICP, with which the walk
# fell at 7.65 s after 7 steps (heading 23 deg off). Even so, on this code the walk falls at
# 11.05 s after 12 steps; before the push-recovery work it walked 22 steps start to stop
# (stop at 21 s) and fell at 22.34 s on this schedule.
controller: !WalkingController
  footstep: {step_time_gain: 1.0, recovery_speed_scale: 1.0}   # 0.35 m steps at 0.35 m/s: the paper's gait
  stance: {outside_fallback: line_vertex, double_support_edge_exit: true}
  commands:
    keyframes:
      - {time: 0.0, speed: 0.0, heading: 0.0}
      - {time: 1.0, speed: 0.0, heading: 0.0}
      - {time: 1.01, speed: 0.35, heading: 0.0}
      - {time: 25.0, speed: 0.35, heading: 0.0}
      - {time: 25.01, speed: 0.0, heading: 0.0}
