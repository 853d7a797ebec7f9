# Monte Carlo of the balancing task (issue: sweeps and robustness, item 4): random pushes while
# balancing on the left leg -- random direction within the measured envelope's span, impulse
# up to 90 % of that direction's measured envelope, random start from the weight transfer on
# (balance_start 0.5 s) to 3.5 s -- with sensor noise (a random seed per case), every link's
# mass and inertia off by up to +-10 % (a random robot per case) and friction 0.6-1.0.
# The envelope is the 0.1 s pulse column of BUILD_NOTES.md's balancing envelope as re-measured
# on 2026-12-14 (push_recovery.py; until then this file had the 2026-12-13 figures, 30 N s at
# -60 deg where 25.0 is measured, so some draws pushed beyond the envelope itself);
# benchmarks/monte_carlo.py replaces it with a freshly measured one (--envelope).
name: monte_carlo_balance
base: ../diagrams/balance_push.yaml
overrides:
  - "robot: {model_error: {mass_error: 0.1, inertia_error: 0.1}}"
settle: 2.0
envelope:
  direction_deg: [0.0, -30.0, -60.0, -90.0]
  impulse: [27.5, 31.2, 25.0, 30.0]
random:
  cases: 200
  seed: 2026
  draws:
    push.direction_deg: {uniform: [-90.0, 0.0]}
    push.envelope_fraction: {uniform: [0.0, 0.9]}
    push.start: {uniform: [0.5, 3.5]}
    seed: {integers: [0, 1000000]}
    robot.model_error.seed: {integers: [0, 1000000]}
    robot.ground.friction: {uniform: [0.6, 1.0]}
