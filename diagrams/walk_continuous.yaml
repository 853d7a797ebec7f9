# walk.yaml on the paper's setting: a continuous plant integrated by fixed-step RK3 at 0.1 ms
# (Drake has no RK4). Start from a stop, walk the paper's gait, stop in double support; SEA
# model, sensor noise and the estimator in the loop. 25 steps start to stop on noise seeds 0,
# 1 and 2 (BUILD_NOTES.md, "Walking on flat ground").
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
# accelerometer (ImuEstimatorParams.acceleration_compensation) and corrects the tilt by what
# is left over g, gated at 0.6 g (linear_tilt_error, accel_gate: the 0.15 g gate and the
# normalized error turned the compensation's residuals into a pitch bias of about 0.01 rad
# from 8 s on), and the sensors are read and the estimate made 0.2 ms before the
# controller's tick (EstimatorParams.lead).
estimator:
  lead: 0.0002
  imu: {acceleration_compensation: 25.0, linear_tilt_error: true, accel_gate: 0.6}
  state: {rolling_contact: 0.0002, feet_on_ground: true}
# The walking controller's settings are walk.yaml's, push recovery included: its triggers
# wait for a disturbance to last (footstep.disturbance_time, walking.pushed_time), so the
# estimate's noise and touchdown transients on this plant do not set it off
# (BUILD_NOTES.md, "Walking on flat ground").
controller: !WalkingController
  footstep: {step_time_gain: 1.0}   # 0.35 m steps at 0.35 m/s: the paper's gait
  commands:
    keyframes:
      - {time: 0.0, speed: 0.0, heading: 0.0}
      - {time: 1.0, speed: 0.0, heading: 0.0}
      - {time: 1.01, speed: 0.35, heading: 0.0}
      - {time: 25.0, speed: 0.35, heading: 0.0}
      - {time: 25.01, speed: 0.0, heading: 0.0}
