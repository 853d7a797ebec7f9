# Walking over stepping stones (Sec. 5.2, Fig. 21): 21 stones in seven groups of three on a
# seeded random course over a pit 0.5 m deep, from a start pad to an end pad, stop on the end
# pad. The controller knows the stones exactly (the same terrain object builds the simulated
# stones and its allowable CoP regions: the stones shrunk by the foot). SEA model, sensor
# noise and the estimator in the loop (BUILD_NOTES.md, "Stepping stones (Sec. 5.2, Fig. 21)").
name: stepping_stones
description: >
  Stand on the start pad, start walking at 1 s at 0.35 m/s (the paper's gait), cross 21
  stepping stones in groups of three, stop on the end pad.
duration: 30.0
control_period: 0.001
robot:
  plant:
    time_step: 0.001
    contact_model: point
    discrete_contact_approximation: lagged
  foot_contact: points
estimator:
  # new_foot_slip: the landing foot slides 5-6 mm as its heel comes down under load; the
  # estimate takes that slide from the older foot instead of drifting 4 mm a step behind
  # stones it knows in the world frame. (The footprint is also kept on its known stone:
  # anchor_on_stones, on by default wherever there are stones.)
  # heading_kp, heading_ki: the estimated yaw held to the single-support stance foot's (it
  # holds its yaw to 0.3 mrad a single support; the gyro's z bias drifted the yaw 7-10 mrad
  # by 20 s and the steps went sideways off their stones); the integral learns the bias.
  state: {rolling_contact: 0.0002, feet_on_ground: true, new_foot_slip: 0.002,
          heading_kp: 10.0, heading_ki: 2.0}
terrain: !SteppingStones
  floor_depth: 0.5
  generator:
    seed: 1
    groups: 7
    stone_length: [0.28, 0.32]
    stone_width: [0.22, 0.28]
    gap: [0.0, 0.06]
    group_gap: [0.03, 0.08]
    lateral_offset: [-0.05, 0.05]
    yaw: [-0.1, 0.1]
    end_pad: [3.0, 0.6]
controller: !WalkingController
  footstep: {step_time_gain: 1.0}   # 0.35 m steps at 0.35 m/s: the paper's gait
  # The desired ICP moves to the guide point over the swing's first 0.2 s: its jump at
  # lift-off put the CoP on the stance heel's corner and the foot spun about it.
  walking: {swing_icp_ramp: 0.2}
  commands:
    keyframes:
      - {time: 0.0, speed: 0.0, heading: 0.0}
      - {time: 1.0, speed: 0.0, heading: 0.0}
      - {time: 1.01, speed: 0.35, heading: 0.0}
      - {time: 25.0, speed: 0.35, heading: 0.0}
      - {time: 25.01, speed: 0.0, heading: 0.0}
