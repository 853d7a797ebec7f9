# The headline 21 N s forward push (balancing on the left leg) under one model error at a time,
# in the simulated robot only (the controller keeps its nominal model): an outside tester's
# check of how robust the headline result is.
name: model_errors_21Ns
base: ../diagrams/balance_push.yaml
settle: 2.0
cases:
  - {}                                                         # nominal
  - {robot.model_error.mass_error: 0.1, robot.model_error.inertia_error: 0.1, robot.model_error.seed: 1}
  - {robot.model_error.mass_error: 0.1, robot.model_error.inertia_error: 0.1, robot.model_error.seed: 2}
  - {robot.model_error.pelvis_com_shift: [0.02, 0.0, 0.0]}      # pelvis CoM 2 cm forward
  - {robot.model_error.pelvis_com_shift: [0.0, -0.02, 0.0]}     # 2 cm toward the lifted leg
  - {robot.sensors.imu.gyro_bias: [0.0025, -0.0025, 0.0015]}    # 5x the calibrated residual
  - {robot.ground.friction: 0.5}
  - {robot.actuators.bandwidth: 20.0}
