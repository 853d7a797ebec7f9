# The standing scenario on a continuous plant, integrated the way the paper did (Sec. 5):
# fixed-step Runge-Kutta at 0.1 ms on compliant (spring-damper) point contact. Drake has no
# RK4; runge_kutta3 with error control off is the nearest fixed-step explicit scheme.
name: stand_pd_continuous
duration: 10.0
control_period: 0.001
robot:
  plant:
    time_step: 0.0
    contact_model: point
    stiction_tolerance: 0.001
  foot_contact: points
simulator:
  integration_scheme: runge_kutta3
  max_step_size: 0.0001
  use_error_control: false
controller: !JointPd {}
